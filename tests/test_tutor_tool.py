"""The tutor tool as a person uses it: a real terminal (a pty), real zenoh, a real reward hub."""

from __future__ import annotations

import fcntl
import os
import pty
import re
import struct
import subprocess
import termios
import time

import pytest

from services.tutor.client import TutorInputError, parse_entry
from shared import messages as m
from tests.conftest import CURIOBOT, ROOT, client_bus

ANSI = re.compile(r"\x1b\[[0-9;?]*[ -/]*[@-~]|\x1b[()][0-9A-Za-z]|\x1b[=>]")


class Terminal:
    """A program on a pty of 100 x 30, read as plain text."""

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
        os.set_blocking(master, False)

    def read(self) -> str:
        try:
            while chunk := os.read(self.fd, 65536):
                self.text += ANSI.sub("", chunk.decode(errors="replace"))
        except (BlockingIOError, OSError):
            pass
        return self.text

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
def test_a_key_press_reaches_the_reward_hub_and_bad_input_sends_nothing(port):
    endpoint = f"tcp/127.0.0.1:{port}"
    # the deployment's shape: a router process, the hub and the tool as its clients, the test a client too
    router = subprocess.Popen(
        [*CURIOBOT, "service", "router", "--listen", endpoint],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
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
            term.wait_for("received by the hub", pump=pump)
            settle(pump, lambda: rewards and acks)
            assert [(r.value, r.sender) for r in rewards] == [(1.0, "pat")]
            assert acks and acks[-1].accepted and acks[-1].sender == "pat"
            term.type("abc\r")
            term.wait_for("is not a number", pump=pump)
            term.type("99\r")
            term.wait_for("outside", pump=pump)
            term.type("-2 nope\r")
            term.wait_for("reward -2 received", pump=pump)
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
