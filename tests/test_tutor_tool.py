"""The tutor tool as a person uses it: a real terminal (a pty), real zenoh, a real reward hub."""

from __future__ import annotations

import fcntl
import json
import os
import pty
import re
import struct
import subprocess
import termios
import time

import pyte
import pytest

from curiobot.services.tutor.client import TutorInputError, parse_entry
from curiobot.shared import messages as m
from curiobot.shared.layout import SENSOR_DIM
from tests.conftest import CURIOBOT, ROOT, client_bus, run_cli, start_router

ANSI = re.compile(r"\x1b\[[0-9;?]*[ -/]*[@-~]|\x1b[()][0-9A-Za-z]|\x1b[=>]")


class Terminal:
    """A program on a pty of 100 x 30, read as plain text and as the screen a person sees
    (``pyte`` renders the stream: prompt_toolkit redraws only what changed)."""

    def __init__(self, *argv: str) -> None:
        master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 100, 0, 0))
        env = {**os.environ, "TERM": "xterm", "COLUMNS": "100", "LINES": "30"}
        self.proc = subprocess.Popen(
            argv, stdin=slave, stdout=slave, stderr=slave, cwd=ROOT, env=env, start_new_session=True
        )
        os.close(slave)
        self.fd = master
        self.text = ""
        self.screen = pyte.Screen(100, 30)
        self._stream = pyte.ByteStream(self.screen)
        os.set_blocking(master, False)

    def read(self) -> str:
        try:
            while chunk := os.read(self.fd, 65536):
                self.text += ANSI.sub("", chunk.decode(errors="replace"))
                self._stream.feed(chunk)
        except (BlockingIOError, OSError):
            pass
        return self.text + "\n" + self.shown()

    def shown(self) -> str:
        """The screen as it is now."""
        return "\n".join(line.rstrip() for line in self.screen.display)

    def wait_for(self, words: str, timeout: float = 20, pump=None) -> None:
        deadline = time.monotonic() + timeout
        while words not in self.read().replace("\r", ""):
            if pump:
                pump()
            assert time.monotonic() < deadline, f"{words!r} not on screen:\n{self.text[-1500:]}"
            time.sleep(0.05)

    def type(self, keys: str) -> None:
        os.write(self.fd, keys.encode())

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=10)
        os.close(self.fd)


def settle(pump, done, timeout: float = 10.0) -> None:
    """Process our own bus until ``done()`` (the screen may show an ack before we handled ours)."""
    deadline = time.monotonic() + timeout
    while not done() and time.monotonic() < deadline:
        pump()


@pytest.mark.parametrize("text,value,note", [("1", 1.0, ""), ("-0.5 too fast", -0.5, "too fast"), (" 2e-1 ", 0.2, "")])
def test_parse_entry(text, value, note):
    entry = parse_entry(text, 10.0)
    assert (entry.value, entry.note) == (value, note)


@pytest.mark.parametrize("text", ["", "abc", "nan", "inf", "-inf", "11", "1,5"])
def test_parse_entry_refuses(text):
    with pytest.raises(TutorInputError):
        parse_entry(text, 10.0)


@pytest.mark.integration
def hub_step(bus, t: int) -> None:
    """The loop's messages of step t that the hub joins: percept, learning in region 0 and, as
    the default configuration's hub waits for a scripted tutor's verdict, an empty verdict."""
    bus.publish(m.TutorSeen(t, "scripted", 0))
    bus.publish(m.Percept(t=t, s=(0.5,) * SENSOR_DIM))
    bus.publish(m.Learning(t=t, region=0, error=0.1, mean_error=0.1, lp=0.0, region_count=1))


def test_a_key_press_reaches_the_reward_hub_and_bad_input_sends_nothing(port):
    endpoint = f"tcp/127.0.0.1:{port}"
    # the deployment's shape: a router process, the hub and the tool as its clients, the test a client too
    router = start_router(endpoint)
    with client_bus(endpoint) as bus:
        rewards, acks = [], []
        bus.subscribe(m.TutorReward, rewards.append)
        bus.subscribe(m.TutorAck, acks.append)
        hub = subprocess.Popen(
            [*CURIOBOT, "service", "rewards", "--connect", endpoint],
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        term = Terminal(*CURIOBOT, "tutor", "--connect", endpoint, "--sender", "pat")
        pump = lambda: bus.process(timeout=0.02)
        try:
            term.wait_for("curiobot tutor", pump=pump)
            deadline = time.monotonic() + 20
            while "rewards" not in bus.alive(timeout=0.3):
                assert time.monotonic() < deadline
            time.sleep(0.5)
            term.type("g")
            # no world here: a reward that names no step is credited to the next step the hub
            # joins, so the test plays the loop's part for one step
            term.wait_for("sent +1 (good)", pump=pump)
            settle(pump, lambda: rewards)
            hub_step(bus, 1)
            term.wait_for("credited to step 1", pump=pump)
            settle(pump, lambda: rewards and acks)
            assert [(r.value, r.sender) for r in rewards] == [(1.0, "pat")]
            assert acks and acks[-1].accepted and acks[-1].sender == "pat"
            term.type("abc\r")
            term.wait_for("is not a number", pump=pump)
            term.type("99\r")
            term.wait_for("outside", pump=pump)
            term.type("-2 nope\r")
            term.wait_for("sent -2 (nope)", pump=pump)
            settle(pump, lambda: len(rewards) >= 2)
            hub_step(bus, 2)
            term.wait_for("reward -2 credited to step 2", pump=pump)
            settle(pump, lambda: len(rewards) >= 2)
            for _ in range(10):
                pump()
            assert [r.value for r in rewards] == [1.0, -2.0]  # the bad input sent nothing
            assert rewards[-1].note == "nope"
            term.type("q")
            assert term.proc.wait(timeout=10) == 0
        finally:
            term.close()
            hub.terminate()
            hub.wait(timeout=10)
    router.terminate()
    router.wait(timeout=10)


def _step_on_screen(text: str) -> int:
    found = re.findall(r"step (\d+)\s+(?:[\d.]+|-) steps/s", text)
    return int(found[-1]) if found else -1


@pytest.mark.integration
def test_the_screen_shows_the_robot_credits_the_step_on_screen_and_shows_the_end_of_the_run(tmp_path):
    from tests.procset import fast_realtime_set

    ps = fast_realtime_set(tmp_path)
    term = None
    try:
        ps.wait_step(3)
        with ps.bus() as bus:
            rewards, acks, terms = [], [], []
            bus.subscribe(m.TutorReward, rewards.append)
            bus.subscribe(m.TutorAck, acks.append)
            bus.subscribe(m.Rewards, lambda r: terms.extend((r.t, x) for x in r.terms if x.kind == "tutor"))
            pump = lambda: bus.process(timeout=0.02)
            # no --connect: the screen finds the set through its run directory
            term = Terminal(
                *CURIOBOT,
                "tutor",
                "--run-dir",
                str(ps.run_dir),
                "--sender",
                "pat",
                "--config",
                str(tmp_path / "fast.toml"),
            )
            term.wait_for("connected", pump=pump)
            term.wait_for("heading", pump=pump)
            term.wait_for("object seen at distance", timeout=30, pump=pump)
            # a real-time world steps whether or not the others have started: under load the
            # first steps go by before motivation and action answer
            term.wait_for("last command (step", timeout=30, pump=pump)
            term.read()
            screen = term.shown()
            assert "pose x" in screen and "heading" in screen and "bumpers" in screen
            # the cell and the command on screen are of one step, and say which
            learnt = re.search(r"learning at step (\d+): region \d+, bin \d+ \(([^)]*)\)", screen)
            commanded = re.search(r"last command \(step (\d+)\) v ", screen)
            assert learnt and commanded and learnt.group(1) == commanded.group(1), screen
            assert learnt.group(2) in ("v-", "v+")  # reach_goal: bins named by v alone (w and the gripper pinned)
            assert re.search(r"object seen at distance [\d.]+ m, bearing [+-]\d+° \(ahead", screen), screen
            time.sleep(0.5)
            term.read()
            shown = _step_on_screen(term.shown())
            term.type("g")
            term.wait_for("credited to step", pump=pump)
            credited = int(re.findall(r"credited to step (\d+)", term.read())[-1])
            settle(pump, lambda: acks and terms)
            reaction = 5  # 0.5 s at 0.1 s a step
            assert shown - reaction - 3 <= credited <= shown - reaction + 1
            assert rewards[-1].about == acks[-1].about == credited
            assert any(x.region == acks[-1].region and x.bin == acks[-1].bin for _, x in terms)
            # the person's own reward is in the recent list, with where it was credited
            term.wait_for(f"step {credited}: your +1 -> region {acks[-1].region}, bin {acks[-1].bin}", pump=pump)
            term.wait_for("the run has ended", timeout=40, pump=pump)
            assert "grips" in term.shown() and "collisions" in term.shown()
            term.type("q")
            assert term.proc.wait(timeout=10) == 0
        assert ps.wait(60) == 0
    finally:
        if term is not None:
            term.close()
        ps.kill()
    # in real time with a key press too, `report` counts what the hub counted
    from tests.test_procset import hub_counts

    report = json.loads(run_cli("report", str(ps.run_dir / "recording.rrd"), "--json").stdout)
    hub = hub_counts(ps.run_dir)
    assert (report["tutor_rewards_received"], report["tutor_rewards_credited"]) == (
        hub["tutor_received"],
        hub["tutor_credited"],
    )
    assert report["tutor_rewards_credited"] >= 1


@pytest.mark.integration
def test_the_screen_says_when_no_reward_hub_answers(port):
    endpoint = f"tcp/127.0.0.1:{port}"
    router = start_router(endpoint)
    client_bus(endpoint).close()  # the router is up: no reward hub, though
    term = Terminal(*CURIOBOT, "tutor", "--connect", endpoint, "--ack-timeout", "1")
    try:
        term.wait_for("curiobot tutor")
        term.type("g")
        term.wait_for("no answer from the reward hub within 1 s")
        term.type("q")
        assert term.proc.wait(timeout=10) == 0
    finally:
        term.close()
        router.terminate()
        router.wait(timeout=10)
