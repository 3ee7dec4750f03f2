"""The benchmarks' own machinery (their figures are printed by ``curiobot bench``, not asserted)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from curiobot.benchmarks.zenoh import relay_ring
from curiobot.commands import tracing


@pytest.mark.integration
@pytest.mark.parametrize(
    ("messages", "peers"), [(False, False), (True, False), (False, True)], ids=["bytes", "percepts", "peers"]
)
def test_the_relay_ring_passes_a_message_round_its_processes_and_leaves_none_behind(messages, peers):
    laps = 200
    ring = relay_ring(3, laps=laps, messages=messages, peers=peers)
    assert ring.laps_per_second > 0
    # every timed lap and every warm-up lap went through both other relays, nothing was lost
    # or duplicated beyond the start-up's strays, and the last relay took all three keys
    assert all(laps + laps // 10 + 1 <= n <= laps + laps // 10 + 100 for n in ring.forwarded)
    assert 3 * (laps + laps // 10 + 1) <= ring.seen <= 3 * (laps + laps // 10 + 100)
    # the CPU of the timed laps, by process: every relay's (and the router's) counted
    assert set(ring.cpu_us_per_lap) == {"relay0", "relay1", "relay2"} | (set() if peers else {"router"})
    assert all(us >= 0 for us in ring.cpu_us_per_lap.values()) and ring.cpu_us_per_lap["relay0"] > 0
    relay_us, router_us = ring.hop_cpu_us()
    assert relay_us == ring.cpu_us_per_lap["relay1"]  # relay 1 neither starts the ring nor takes every key
    assert router_us is None if peers else router_us == ring.cpu_us_per_lap["router"] / 3
    left = subprocess.run(["pgrep", "-f", "curiobot.benchmarks.command import relay"], capture_output=True, text=True)
    assert left.stdout == ""


def test_the_recording_figure_is_the_recorders_own_work_on_the_loops_messages(monkeypatch):
    """``recording_cpu_ms``: every message the loop published from the steady state on is
    decoded and handled by a real Recorder, whose recording is written to its end."""
    from curiobot.benchmarks import zenoh as bench
    from curiobot.services.recorder.recorder import Recorder

    handled: list[str] = []
    closed: list[bool] = []
    original_flush, original_close = Recorder.flush, Recorder.close
    monkeypatch.setattr(Recorder, "flush", lambda self: (handled.append("flush"), original_flush(self))[1])
    monkeypatch.setattr(Recorder, "close", lambda self: (closed.append(True), original_close(self))[1])
    ms = bench.recording_cpu_ms(200)
    assert ms > 0 and closed == [True] and handled  # buffered rows were sent, the file closed


def test_the_codec_bench_times_every_step_message_both_ways():
    from tests.conftest import run_cli

    done = run_cli("bench", "codec", "--steps", "200", "--json")
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout)
    for name in ("Raw", "Percept", "Learning", "Rewards", "Motor"):
        decode, checker = figures[f"decode_us_{name}"], figures[f"checker_us_{name}"]
        assert decode > 0 and checker > 0 and figures[f"encode_us_{name}"] > 0 and figures[f"bytes_{name}"] > 10
        assert abs(figures[f"decode_share_{name}"] - decode / checker) < 0.01  # of the unrounded times


def test_the_checkpoint_bench_measures_every_checkpointed_core():
    from curiobot import registry
    from tests.conftest import run_cli

    done = run_cli("bench", "checkpoint", "--steps", "300", "--json")
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout)
    for name in [s.name for s in registry.SPECS if s.checkpoints] + ["motivation"]:
        assert figures[f"{name}_bytes"] > 0 and figures[f"{name}_ms"] >= 0, name
    assert 0 < figures["largest_share_of_period"] < 1


def test_the_step_breakdown_splits_each_stage_into_parts_that_add_up(tmp_path: Path):
    """A synthetic trace: each stage's parts are where its times say, and they add up to the step."""
    events: dict[str, list[list]] = {name: [] for name, *_ in tracing.CHAIN}
    clock = 0

    def at(us: int) -> int:  # the clock after ``us`` microseconds more (traces are in ns)
        nonlocal clock
        clock += 1000 * us
        return clock

    for t in range(20):
        for service, (*_, cin), cout, after in tracing.CHAIN:
            arrive = [at(300), at(20)]  # 300 µs of transport, a 20 µs callback
            if service == "recorder":  # it answers from its callback
                a = arrive[0]
                events[service].append(["publish", cout, t, a + 5000, a + 7000, a + 10_000])
                events[service].append(["deliver", cin, t, at(50), at(5)])
                events[service].append(["arrive", cin, t, *arrive])
                clock = a + 10_000
                continue
            events[service].append(["arrive", cin, t, *arrive])
            deliver = [at(40), at(100)]  # 40 µs in the queue, handled for 100 µs
            events[service].append(["deliver", cin, t, *deliver])
            events[service].append(["publish", cout, t + after, at(0), at(3), at(7)])
        if t == 0:
            events["world"].insert(0, ["publish", "Raw", 0, 0, 0, 0])
        events["world"].append(["arrive", "Motor", t, clock - 500_000, clock - 480_000])  # before recorded(t)
    for service, rows in events.items():
        (tmp_path / f"{service}-1.trace").write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    out = tracing.breakdown(tracing.load(tmp_path), skip=0.0)
    # the transport from the producer's put starting: 7 µs of put, then 300 µs
    assert out["stages"]["fusion"] == {
        "transport": 0.307,
        "callback": 0.02,
        "queue": 0.04,
        "handle": 0.1,
        "encode": 0.003,
    }
    # the recorder answers from its callback, 5 µs in; the world steps on recorded(t), not motor(t)
    recorder = {"transport": 0.307, "callback": 0.005, "queue": 0.0, "handle": 0.0, "encode": 0.002}
    assert out["stages"]["recorder"] == recorder
    assert out["stages"]["world"] == out["stages"]["fusion"] | {"transport": 0.303}  # recorded's put: 3 µs
    assert out["steps"] == 20
    assert abs(sum(out["parts"].values()) - out["step_ms_mean"]) < 1e-9


def test_a_message_that_arrives_before_its_put_returned_leaves_no_part_negative(tmp_path: Path):
    """On a busy machine a consumer's callback may start before the producer's put has
    returned (the CI run of 2026-12-24 saw it, under load): every part stays >= 0 and the
    parts still add up to the step."""
    events: dict[str, list[list]] = {name: [] for name, *_ in tracing.CHAIN}
    clock = 0
    for t in range(10):
        for service, (*_, cin), cout, after in tracing.CHAIN:
            # arrives 2 µs after the producer's put started, its put returning 8 µs later
            events[service] += [
                ["arrive", cin, t, clock + 2000, clock + 4000],
                ["deliver", cin, t, clock + 5000, clock + 6000],
            ]
            start = clock + 20_000
            events[service].append(["publish", cout, t + after, start, start + 1000, start + 10_000])
            clock = start + 1000  # the next stage's input: this put's start
        if t == 0:
            events["world"].insert(0, ["publish", "Raw", 0, -1000, 0, 9000])
    for service, rows in events.items():
        (tmp_path / f"{service}-1.trace").write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    out = tracing.breakdown(tracing.load(tmp_path), skip=0.0)
    assert all(part >= 0 for stage in out["stages"].values() for part in stage.values()), out["stages"]
    assert abs(sum(out["parts"].values()) - out["step_ms_mean"]) < 1e-9


def test_cpu_by_process_counts_a_process_tree_by_service_name():
    """A child named as a service is counted under its name, its parent under ``up``, and a
    process outside the tree not at all; once the tree is gone, it is not found."""
    import os
    import signal
    import sys

    from curiobot.commands.proctree import cpu_by_process, process_tree

    burn = "import time\nend = time.process_time() + 0.3\nwhile time.process_time() < end: pass\n"
    burn += "print('burnt', flush=True); time.sleep(60)"
    parent = f"import subprocess, sys; subprocess.run([sys.executable, '-c', {burn!r}, 'service', 'fusion'])"
    outsider = subprocess.Popen([sys.executable, "-c", burn, "service", "motivation"], stdout=subprocess.PIPE)
    root = subprocess.Popen([sys.executable, "-c", parent], stdout=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert root.stdout is not None and root.stdout.readline() == "burnt\n"
        tree = process_tree(root.pid)
        assert sorted(tree.values()) == ["fusion", "up"] and root.pid in tree
        used = cpu_by_process(tree)
        assert 0.29 <= used["fusion"] < 5 and used["up"] < used["fusion"]
    finally:
        os.killpg(root.pid, signal.SIGKILL)
        root.wait()
        outsider.kill()
        outsider.wait()
    assert process_tree(root.pid) == {}


def test_a_stage_beside_the_critical_path_counts_zero():
    """When motor(t) reaches the world after recorded(t), the world's stage starts from the
    action's put: the recorder's stage ran beside the path and must not be added to the step."""
    parts = dict.fromkeys(tracing.PARTS, 1)
    found = [(dict(parts), cin) for _, (*_, cin), _, _ in tracing.CHAIN]
    found[-1] = (dict(parts), "Motor")  # the world released by motor(t), not recorded(t)
    on_path = tracing._critical(found)
    by_stage = {service: sum(p.values()) for (service, *_), p in zip(tracing.CHAIN, on_path, strict=True)}
    assert by_stage["recorder"] == 0
    assert all(v == len(tracing.PARTS) for s, v in by_stage.items() if s != "recorder")
    found[-1] = (dict(parts), "Recorded")  # released by recorded(t): every stage is on the path
    assert all(sum(p.values()) == len(tracing.PARTS) for p in tracing._critical(found))


@pytest.mark.integration
def test_the_recorder_bench_reads_the_recorders_memory_every_so_many_steps():
    from tests.conftest import run_cli

    done = run_cli("bench", "recorder", "--steps", "1200", "--every", "600", "--json")
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout)
    assert figures["steps"] == 1200
    assert 50 < figures["recorder_mb_at_600"] < 2000 and 50 < figures["recorder_mb_at_1200"] < 2000
    ratio = figures["recorder_mb_at_1200"] / figures["recorder_mb_at_600"]
    assert figures["ratio_1200_to_600"] == pytest.approx(ratio, abs=0.002)
    assert not any(key.startswith("recorder_mb_at_") and key[15:] not in ("600", "1200") for key in figures)


def test_the_loops_own_cpu_a_step_is_measured_from_the_sets_steady_state():
    from curiobot.benchmarks.zenoh import inprocess_cpu_ms

    assert 0 < inprocess_cpu_ms(60) < 1000  # 0: the step the steady state starts at was never seen


def test_the_fleet_bench_counts_a_period_met_when_the_answer_came_before_the_next_step():
    from curiobot.benchmarks.fleet import lateness, periods_met

    raws = {0: 0.0, 1: 0.5, 2: 1.0, 3: 1.9}
    motors = {0: 0.1, 1: 0.6, 2: 1.95}  # motor(2) after raw(3): a period missed
    assert periods_met(raws, motors) == [True, True, False]  # raw(3)'s own answer is not yet due
    assert periods_met({0: 0.0, 2: 1.0}, {0: 0.1}) == []  # no next step heard: nothing to judge
    assert lateness(raws, 0.5) == pytest.approx([1.0, 1.0, 1.8])


def test_the_fleet_bench_refuses_a_bad_fleet_size_in_one_line():
    from tests.conftest import run_cli

    out = run_cli("bench", "fleet", "--fleet", "1,0")
    assert out.returncode == 2
    assert out.stderr.strip().splitlines()[-1].endswith("--fleet '1,0': 0 must be at least 1")
