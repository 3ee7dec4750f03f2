"""The tutor's side of the wire: parse what a person types, send it, await the hub's ack.

Used by ``curiobot tutor send`` and the interactive screen. Input that is not a finite
number within the bound is refused here, before anything is sent; the reward hub
checks again and answers every reward with an ack.
"""

from __future__ import annotations

import getpass
import math
import os
import time
from dataclasses import dataclass

from shared import messages as m
from shared.bus import ZenohBus


class TutorInputError(ValueError):
    """What the person typed is not a reward the hub would take."""


@dataclass(frozen=True)
class Entry:
    value: float
    note: str


def parse_entry(text: str, bound: float) -> Entry:
    """``"0.5 nice turn"`` -> Entry(0.5, "nice turn"); raises TutorInputError with the reason."""
    parts = text.strip().split(maxsplit=1)
    if not parts:
        raise TutorInputError("type a number, e.g. 1 or -0.5, optionally followed by a note")
    try:
        value = float(parts[0])
    except ValueError:
        raise TutorInputError(f"{parts[0]!r} is not a number") from None
    if not math.isfinite(value):
        raise TutorInputError(f"{parts[0]!r} is not a finite number")
    if abs(value) > bound:
        raise TutorInputError(f"{value:g} is outside [-{bound:g}, {bound:g}]")
    return Entry(value, parts[1] if len(parts) > 1 else "")


def default_sender() -> str:
    try:
        user = getpass.getuser()
    except Exception:  # no user database entry in some containers
        user = "tutor"
    return f"{user}@{os.getpid()}"


class TutorClient:
    """Sends rewards and tracks the robot's live state from the bus."""

    def __init__(self, bus: ZenohBus, sender: str | None = None) -> None:
        self.bus = bus
        self.sender = sender or default_sender()
        self.sent = 0
        self.acks: dict[int, m.TutorAck] = {}
        self.step = -1
        self.region = -1
        self.lp = 0.0
        self.region_count = 0
        self.recent: list[str] = []
        self.last_raw_at = 0.0
        bus.subscribe(m.TutorAck, self._on_ack)
        bus.subscribe(m.Raw, self._on_raw)
        bus.subscribe(m.Learning, self._on_learning)
        bus.subscribe(m.Rewards, self._on_rewards)

    @property
    def connected(self) -> bool:
        return time.monotonic() - self.last_raw_at < 2.0

    def _on_ack(self, ack: m.TutorAck) -> None:
        if ack.sender == self.sender:
            self.acks[ack.id] = ack

    def _on_raw(self, raw: m.Raw) -> None:
        self.step, self.last_raw_at = raw.t, time.monotonic()

    def _on_learning(self, msg: m.Learning) -> None:
        if msg.region >= 0:
            self.region, self.lp = msg.region, msg.lp
        self.region_count = msg.region_count

    def _on_rewards(self, msg: m.Rewards) -> None:
        for ev in msg.events:
            self.recent.append(f"step {msg.t}: {ev.kind} {ev.value:+.3f} -> region {msg.region}")
        del self.recent[:-8]

    def send(self, entry: Entry) -> int:
        self.sent += 1
        self.bus.publish(
            m.TutorReward(t=self.step, value=entry.value, note=entry.note, sender=self.sender, id=self.sent)
        )
        return self.sent

    def wait_ack(self, rid: int, timeout: float) -> m.TutorAck | None:
        deadline = time.monotonic() + timeout
        while rid not in self.acks and time.monotonic() < deadline:
            self.bus.process(timeout=0.05)
        return self.acks.get(rid)
