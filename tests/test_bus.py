"""The Bus: LocalBus order; ZenohBus between two real sessions and two real processes."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace

import pytest

from curiobot.shared import codec
from curiobot.shared import messages as m
from curiobot.shared.bus import LocalBus, ZenohBus
from curiobot.shared.keys import Keys
from curiobot.shared.session import zenoh_config
from tests.conftest import ROOT
from tests.examples import EXAMPLES


def test_local_bus_delivers_in_fifo_order_including_what_handlers_publish():
    bus = LocalBus()
    seen = []

    def on_motor(msg):
        seen.append(("motor", msg.t))
        if msg.t < 3:
            bus.publish(m.Control(t=msg.t, command="pause"))
            bus.publish(m.Motor(t=msg.t + 1, translational=0.0, rotational=0.0))

    bus.subscribe(m.Motor, on_motor)
    bus.subscribe(m.Control, lambda c: seen.append(("control", c.t)))
    bus.subscribe(m.Motor, lambda msg: seen.append(("second", msg.t)))
    bus.publish(m.Motor(t=0, translational=0.0, rotational=0.0))
    assert bus.process() == 7
    assert seen == [
        ("motor", 0),
        ("second", 0),
        ("control", 0),
        ("motor", 1),
        ("second", 1),
        ("control", 1),
        ("motor", 2),
        ("second", 2),
        ("control", 2),
        ("motor", 3),
        ("second", 3),
    ]


def test_local_bus_through_codec_round_trips_every_message():
    bus = LocalBus(through_codec=True)
    got = []
    for cls in {type(e) for e in EXAMPLES}:
        bus.subscribe(cls, got.append)
    for e in EXAMPLES[:3]:
        bus.publish(e)
    bus.process()
    assert got == EXAMPLES[:3]


def _per_key(msgs: list) -> dict[str, list[bytes]]:
    """Messages grouped by type, in arrival order, as bytes (zenoh orders within a key only)."""
    out: dict[str, list[bytes]] = {}
    for msg in msgs:
        out.setdefault(type(msg).__name__, []).append(codec.encode(msg))
    return out


def as_received(sent: list, user: str) -> list:
    """What a bus hands over of ``sent`` from a session of ``user``: a tutor reward as that
    user's (the key it came on), whatever it said."""
    return [replace(e, user=user) if isinstance(e, m.TutorReward) else e for e in sent]


@contextmanager
def two_sessions(port: int, robot: str, ahead: int | None = None) -> Iterator[tuple[ZenohBus, ZenohBus]]:
    """A receiving bus (with the step window ``ahead``) and a sending bus of robot ``robot``,
    peers on loopback ``port``."""
    endpoint = f"tcp/127.0.0.1:{port}"
    with (
        ZenohBus(Keys(robot), zenoh_config(mode="peer", listen=[endpoint], connect=[]), ahead=ahead) as rx,
        ZenohBus(Keys(robot), zenoh_config(mode="peer", listen=[], connect=[endpoint])) as tx,
    ):
        yield rx, tx


def _collect(bus, expected: int, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while bus.stats["received"] < expected and time.monotonic() < deadline:
        bus.process(timeout=0.1)


@pytest.mark.integration
def test_zenoh_bus_carries_every_message_type_between_two_sessions(port):
    with two_sessions(port, "t1") as (rx, tx):
        got = []
        for cls in {type(e) for e in EXAMPLES}:
            rx.subscribe(cls, got.append)
        time.sleep(0.5)
        for e in EXAMPLES:
            tx.publish(e)
        _collect(rx, len(EXAMPLES))
        # a tutor reward arrives as its sender's user's (the key it came on), whatever it said
        assert tx.user == "observer" and any(isinstance(e, m.TutorReward) and e.user != tx.user for e in EXAMPLES)
        assert _per_key(got) == _per_key(as_received(EXAMPLES, tx.user))


@pytest.mark.integration
def test_zenoh_bus_drops_and_counts_garbage_and_keeps_running(port):
    with two_sessions(port, "t2") as (rx, tx):
        got = []
        rx.subscribe(m.Motor, got.append)
        time.sleep(0.5)
        tx.publish_raw(m.Motor, b"\x00garbage")
        tx.publish_raw(m.Motor, b"")
        tx.publish(m.Motor(t=1, translational=0.1, rotational=0.0))
        _collect(rx, 1)
        assert rx.stats["dropped_malformed"] == 2
        assert got == [m.Motor(t=1, translational=0.1, rotational=0.0)]


@pytest.mark.integration
def test_a_full_inbox_drops_and_counts_what_arrives_and_delivers_what_it_holds_in_order(port):
    endpoint = f"tcp/127.0.0.1:{port}"
    with (
        ZenohBus(Keys("t9"), zenoh_config(mode="peer", listen=[endpoint], connect=[]), inbox=3) as rx,
        ZenohBus(Keys("t9"), zenoh_config(mode="peer", listen=[], connect=[endpoint])) as tx,
    ):
        got = []
        rx.subscribe(m.Motor, got.append)
        time.sleep(0.5)
        for t in range(10):  # nobody processes meanwhile: the inbox holds three
            tx.publish(m.Motor(t=t, translational=0.1, rotational=0.0))
        deadline = time.monotonic() + 10
        while rx.stats["dropped_overflow"] < 7 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert rx.process() == 3
        assert [g.t for g in got] == [0, 1, 2] and rx.stats["dropped_overflow"] == 7
        tx.publish(m.Motor(t=10, translational=0.1, rotational=0.0))  # room again
        _collect(rx, 4)
        assert [g.t for g in got] == [0, 1, 2, 10]


@pytest.mark.integration
def test_a_step_far_ahead_of_the_newest_is_refused_and_counted_and_the_bus_goes_on(port):
    with two_sessions(port, "t3", ahead=2) as (rx, tx):
        got = []
        rx.subscribe(m.Motor, got.append)
        time.sleep(0.5)
        for t in (5, 10**6, 7, 8, 11, 9):  # 10**6 and 11 are more than 2 ahead of the newest
            tx.publish(m.Motor(t=t, translational=0.1, rotational=0.0))
        deadline = time.monotonic() + 10
        while rx.stats["received"] + rx.stats["refused_step_ahead"] < 6 and time.monotonic() < deadline:
            rx.process(timeout=0.1)
        assert [g.t for g in got] == [5, 7, 8, 9]
        assert rx.stats["refused_step_ahead"] == 2


@pytest.mark.integration
def test_a_step_long_handled_is_refused_and_only_the_loops_clock_moves_the_window(port):
    from curiobot.shared.window import RESYNC

    def raw(t: int) -> m.Raw:
        return m.Raw(t, 0.0, (5.0,) * 16, (False,) * 3, (False,) * 2, pose=(0.0, 0.0, 0.0), goal=(0.0, 0.0))

    with two_sessions(port, "t4", ahead=2) as (rx, tx):
        got: list = []
        for cls in (m.Motor, m.Learning, m.Raw, m.Control):
            rx.subscribe(cls, got.append)
        time.sleep(0.5)

        def send(msgs: list, until: dict[str, int]) -> None:
            # zenoh keeps order within a key, not across keys: each phase waits for its answer
            for msg in msgs:
                tx.publish(msg)
            deadline = time.monotonic() + 10
            while any(rx.stats[k] < n for k, n in until.items()) and time.monotonic() < deadline:
                rx.process(timeout=0.1)

        send([m.Motor(t=t, translational=0.1, rotational=0.0) for t in (5, 6, 7)], {"received": 3})
        stale = [m.Control(t=0, command="stop"), m.Motor(t=4, translational=0.1, rotational=0.0)]
        late = [m.Motor(t=6, translational=0.1, rotational=0.0)]  # within the window: taken
        send(stale + late, {"received": 4, "refused_step_stale": 2})
        learning = [
            m.Learning(t=100 + i, region=0, error=0.1, mean_error=0.1, lp=0.0, region_count=1) for i in range(9)
        ]
        send(learning, {"refused_step_ahead": 9})  # a run of another key is no clock
        send([raw(200)] * (RESYNC + 1), {"refused_step_ahead": 9 + RESYNC + 1})  # one step repeated: no stream
        send([raw(300 + i) for i in range(RESYNC)], {"received": 5})  # the world's steps, one after another
        assert [(type(g).__name__, g.t) for g in got] == [
            ("Motor", 5),
            ("Motor", 6),
            ("Motor", 7),
            ("Motor", 6),
            ("Raw", 307),
        ]
        assert rx.stats["refused_step_stale"] == 2 and rx.stats["refused_step_ahead"] == 9 + RESYNC + 1 + RESYNC - 1
        assert rx.newest == 307


@pytest.mark.integration
def test_a_flood_is_dropped_as_it_arrives_and_only_the_loops_message_waits_in_the_inbox(port):
    """Bytes that are no message, steps far ahead and steps long past are counted and
    dropped on zenoh's thread, before the inbox: the loop's next message is the only one
    waiting (a flood once queued ahead of it and froze a lock-step set)."""
    from curiobot.shared.window import SHED_AHEAD

    def motor(t: int) -> m.Motor:
        return m.Motor(t=t, translational=0.1, rotational=0.0)

    with two_sessions(port, "t6", ahead=2) as (rx, tx):
        got: list[int] = []
        rx.subscribe(m.Motor, lambda msg: got.append(msg.t))
        time.sleep(0.5)
        tx.publish(motor(50))
        _collect(rx, 1)
        for n in range(300):
            tx.publish_raw(m.Motor, b"\x00flood" + n.to_bytes(4, "big"))
            tx.publish(motor(50 + SHED_AHEAD + 1 + n))
            tx.publish(motor(n % 40))
        tx.publish(motor(51))
        deadline = time.monotonic() + 10
        while rx.stats["refused_step_stale"] < 300 and time.monotonic() < deadline:
            time.sleep(0.05)  # counted as they arrive: nothing here takes them from the inbox
        assert rx.stats["dropped_malformed"] == 300 and rx.stats["refused_step_ahead"] == 300
        assert rx.stats["refused_step_stale"] == 300
        assert rx.process(timeout=1.0) == 1 and got == [50, 51]


@pytest.mark.integration
def test_a_command_of_another_run_is_refused_and_a_bus_signs_its_own(port):
    with two_sessions(port, "t5") as (rx, tx):
        rx.run = "cafe0001"
        got: list = []
        rx.subscribe(m.Control, got.append)
        time.sleep(0.5)
        tx.publish(m.Control(t=3, command="stop"))  # names no run
        tx.publish(m.Control(t=3, command="stop", run="0ld0run0"))  # an earlier run's
        tx.run = "cafe0001"
        tx.publish(m.Control(t=4, command="stop", run="0ld0run0"))  # the sender's bus writes its own
        deadline = time.monotonic() + 10
        while rx.stats["received"] + rx.stats["refused_other_run"] < 3 and time.monotonic() < deadline:
            rx.process(timeout=0.1)
        assert [(c.t, c.run) for c in got] == [(4, "cafe0001")]
        assert rx.stats["refused_other_run"] == 2


@pytest.mark.integration
def test_zenoh_bus_between_two_processes(port):
    endpoint = f"tcp/127.0.0.1:{port}"
    keys = Keys("t3")
    with ZenohBus(keys, zenoh_config(mode="peer", listen=[endpoint], connect=[])) as rx:
        got = []
        for cls in {type(e) for e in EXAMPLES}:
            rx.subscribe(cls, got.append)
        rx.declare_alive("test")
        peer = subprocess.Popen([sys.executable, "-m", "tests.zenoh_peer", endpoint, "t3"], cwd=ROOT)
        try:
            _collect(rx, len(EXAMPLES), timeout=30)
        finally:
            assert peer.wait(timeout=30) == 0
        assert _per_key(got) == _per_key(as_received(EXAMPLES, "observer"))


@pytest.mark.integration
def test_the_motivation_node_drops_counts_and_logs_garbage_and_keeps_learning(tmp_path, port):
    from tests.conftest import CURIOBOT, client_bus, start_router

    endpoint = f"tcp/127.0.0.1:{port}"
    router = start_router(endpoint)
    log = open(tmp_path / "motivation.log", "w")
    node = subprocess.Popen(
        [*CURIOBOT, "service", "motivation", "--connect", endpoint], cwd=ROOT, stdout=log, stderr=subprocess.STDOUT
    )
    try:
        with client_bus(endpoint) as bus:
            learned = []
            bus.subscribe(m.Learning, learned.append)
            deadline = time.monotonic() + 30
            while "motivation" not in bus.alive(timeout=0.3):
                assert time.monotonic() < deadline and node.poll() is None
            time.sleep(0.3)
            for junk in (b"\x00\x01garbage", b"", codec.encode(m.Motor(t=0, translational=0.0, rotational=0.0))):
                bus.publish_raw(m.Percept, junk)  # the last one: a valid message of the wrong type
                bus.publish_raw(m.Motor, junk[:3])
                time.sleep(0.01)  # a lock-step router takes one message a ms a key from a session (keys.STEP_LIMIT)
            s = tuple([0.5] * 25)
            bus.publish(m.Percept(t=0, s=s))
            bus.publish(m.Motor(t=0, translational=0.1, rotational=0.0, gripper="none"))
            time.sleep(0.2)
            bus.publish(m.Percept(t=1, s=s))
            deadline = time.monotonic() + 10
            while len(learned) < 2 and time.monotonic() < deadline:
                bus.process(timeout=0.1)
        assert [x.t for x in learned] == [0, 1] and learned[1].region == 0  # it learnt after the garbage
        assert node.poll() is None  # still running
    finally:
        node.terminate()
        node.wait(timeout=10)
        router.terminate()
        router.wait(timeout=10)
        log.close()
    text = (tmp_path / "motivation.log").read_text()
    assert "dropped malformed message" in text and "(6 so far)" in text


@pytest.mark.integration
def test_arrival_hooks_run_before_process_and_after_the_journal(tmp_path, port):
    """``on_arrival`` is how the recorder acknowledges a step once it is journalled, without
    waiting for its loop: on LocalBus at publication, on ZenohBus on zenoh's thread."""
    local = LocalBus()
    arrived, handled = [], []
    local.on_arrival(m.Recorded, lambda msg: arrived.append(msg.t))
    local.subscribe(m.Recorded, lambda msg: handled.append(msg.t))
    local.publish(m.Recorded(3))
    assert (arrived, handled) == ([3], [])
    local.process()
    assert handled == [3]

    from curiobot.shared.journal import Journal

    with two_sessions(port, "arr") as (rx, tx):
        rx.keep_journal(Journal(tmp_path / "j.bin"), on_arrival=True)
        journalled = []
        rx.on_arrival(m.Recorded, lambda msg: journalled.append((msg.t, rx.journal.written)))
        time.sleep(0.5)
        for t in range(5):
            tx.publish(m.Recorded(t))
        deadline = time.monotonic() + 5
        while len(journalled) < 5 and time.monotonic() < deadline:
            time.sleep(0.01)
        # each hook saw its own message already in the journal, and nothing was processed yet
        assert journalled == [(t, t + 1) for t in range(5)]
        # so a checkpoint now holds none of them, and a new generation keeps all five
        assert rx.handled_upto == 0 and rx.journal.handled(rx.handled_upto) == 0
        assert rx.process(0.5) == 5
        assert rx.handled_upto == 5 and rx.journal.handled(rx.handled_upto) == 5


@pytest.mark.integration
def test_a_polled_subscription_waits_in_zenoh_until_process_and_drops_garbage(port):
    with two_sessions(port, "poll") as (rx, tx):
        motors, recorded = [], []
        rx.subscribe_polled(m.Motor, lambda msg: motors.append(msg.t))
        rx.subscribe_polled(m.Recorded, lambda msg: recorded.append(msg.t))
        time.sleep(0.5)
        for t in range(50):
            tx.publish(m.Motor(t=t, translational=0.1, rotational=0.0))
            tx.publish(m.Recorded(t))
        tx.publish_raw(m.Motor, b"\x00garbage")
        time.sleep(0.5)
        assert motors == [] and recorded == []  # nothing is handed over before process
        assert rx.process(timeout=0) == 100
        assert motors == list(range(50)) and recorded == list(range(50))  # in order within each key
        assert rx.stats["dropped_malformed"] == 1 and rx.process(timeout=0) == 0
        with pytest.raises(ValueError, match="polled"):
            rx.subscribe(m.Motor, motors.append)  # each message would come twice


def test_zenoh_runs_in_one_thread_unless_the_environment_names_a_runtime(monkeypatch):
    from curiobot.shared.session import ZENOH_RUNTIME, zenoh_config

    monkeypatch.delenv("ZENOH_RUNTIME", raising=False)
    zenoh_config()
    assert os.environ["ZENOH_RUNTIME"] == ZENOH_RUNTIME and "worker_threads: 1" in ZENOH_RUNTIME
    monkeypatch.setenv("ZENOH_RUNTIME", "()")  # zenoh's defaults, as the README says
    zenoh_config()
    assert os.environ["ZENOH_RUNTIME"] == "()"


@pytest.mark.integration
def test_a_journal_kept_on_arrival_replays_under_the_step_window(port, tmp_path):
    """The recorder journals each message as it arrives, before its window can refuse it: a
    far-future forgery is in its journal. Replayed after a kill, it must be refused again (it
    once moved the restarted recorder's window a million steps on, and every real step after
    it was refused as stale: the recording lost the rest of the run)."""
    from curiobot.shared.journal import Journal

    path = tmp_path / "recorder.bin"
    with two_sessions(port, "rep", ahead=2) as (rx, tx):
        rx.keep_journal(Journal(path), on_arrival=True)
        live: list[int] = []
        rx.subscribe(m.Motor, lambda msg: live.append(msg.t))
        time.sleep(0.5)
        for t in range(5):
            tx.publish(m.Motor(t=t, translational=0.1, rotational=0.0))
        deadline = time.monotonic() + 10
        while len(live) < 5 and time.monotonic() < deadline:  # the window's anchor, step 4, before the rest
            rx.process(timeout=0.1)
        for t in [5000, 10**6, 5, 6, 7, 8, 9]:  # one key: zenoh keeps their order
            tx.publish(m.Motor(t=t, translational=0.1, rotational=0.0))
        while len(live) < 10 and time.monotonic() < deadline:
            rx.process(timeout=0.1)
        assert live == list(range(10)) and rx.stats["refused_step_ahead"] == 2
        # the forgery within SHED_AHEAD too: journalled as it came; the one beyond it was
        # dropped as it arrived, before the journal
        assert rx.journal.written == 11
    with ZenohBus(Keys("rep"), zenoh_config(mode="peer", listen=[], connect=[]), ahead=2) as again:
        again.keep_journal(Journal(path), on_arrival=True)
        replayed: list[int] = []
        again.subscribe(m.Motor, lambda msg: replayed.append(msg.t))
        assert again.replay() == 10 and replayed == list(range(10))
        assert again.newest == 9 and again.stats["refused_replayed_step_ahead"] == 1
