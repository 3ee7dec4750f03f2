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

from curiobot.shared import messages as m
from curiobot.shared.bus import Bus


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


@dataclass
class RunSummary:
    """What the screen says when the run ends: counted from the messages it saw."""

    steps: int = 0
    collisions: int = 0
    grips: int = 0
    goal_step: int | None = None


class TutorClient:
    """Sends rewards and tracks what a person judging the robot needs to see, from the bus."""

    def __init__(self, bus: Bus, sender: str | None = None, reaction_steps: int = 0) -> None:
        self.bus = bus
        self.sender = sender or default_sender()
        self.reaction_steps = reaction_steps
        """steps between what a person saw and their key press (subtracted from the step on screen)."""
        self.sent = 0
        self.acks: dict[int, m.TutorAck] = {}
        self.step = -1
        self.pose = (0.0, 0.0, 0.0)
        self.bumpers: tuple[bool, ...] = (False, False, False)
        self.holding = False
        self.closure = 0.0
        self.command: m.Motor | None = None
        self.object: tuple[float, float] | None = None
        """distance (m) and bearing (rad, left positive) of the object when the fiducial finder sees it."""
        self.region = -1
        self.bin = 0
        self.lp = 0.0
        self.region_count = 0
        self.terms: dict[str, float] = {}
        """the reward terms of the current (region, bin), as the hub last sent them."""
        self.recent: list[str] = []
        self.last_raw_at = 0.0
        self._rate: list[tuple[float, int]] = []
        self.ended: RunSummary | None = None
        self._tally = RunSummary()
        bus.subscribe(m.TutorAck, self._on_ack)
        bus.subscribe(m.Raw, self._on_raw)
        bus.subscribe(m.Percept, self._on_percept)
        bus.subscribe(m.Learning, self._on_learning)
        bus.subscribe(m.Rewards, self._on_rewards)
        bus.subscribe(m.Motor, self._on_motor)
        bus.subscribe(m.Control, self._on_control)

    @property
    def connected(self) -> bool:
        return time.monotonic() - self.last_raw_at < 2.0

    @property
    def steps_per_second(self) -> float | None:
        if len(self._rate) < 2 or self._rate[-1][0] <= self._rate[0][0]:
            return None
        (t0, s0), (t1, s1) = self._rate[0], self._rate[-1]
        return (s1 - s0) / (t1 - t0)

    def _on_ack(self, ack: m.TutorAck) -> None:
        if ack.sender == self.sender:
            self.acks[ack.id] = ack

    def _on_raw(self, raw: m.Raw) -> None:
        now = time.monotonic()
        self.step, self.last_raw_at = raw.t, now
        self.pose, self.bumpers = (raw.pose[0], raw.pose[1], raw.pose[2]), raw.bumpers
        self.holding, self.closure = raw.holding, raw.gripper
        self._rate.append((now, raw.t))
        while self._rate and now - self._rate[0][0] > 3.0:
            del self._rate[0]
        self._tally.steps = raw.t

    def _on_percept(self, p: m.Percept) -> None:
        self.object = (
            (math.hypot(p.fiducial_x, p.fiducial_y), math.atan2(p.fiducial_y, p.fiducial_x))
            if p.fiducial_seen
            else None
        )
        self._tally.collisions += p.collision
        self._tally.grips += p.grip
        if p.goal_reached and self._tally.goal_step is None:
            self._tally.goal_step = p.t

    def _on_learning(self, msg: m.Learning) -> None:
        if msg.region >= 0:
            self.region, self.bin, self.lp = msg.region, msg.bin, msg.lp
        self.region_count = msg.region_count

    def _on_rewards(self, msg: m.Rewards) -> None:
        for ev in msg.events:
            self.recent.append(f"step {msg.t}: {ev.kind} {ev.value:+.3f} -> region {msg.region}, bin {msg.bin}")
        del self.recent[:-8]
        for term in msg.terms:
            if (term.region, term.bin) == (self.region, self.bin):
                self.terms[term.kind] = term.value
        if (msg.region, msg.bin) != (self.region, self.bin):
            self.terms = {}

    def _on_motor(self, msg: m.Motor) -> None:
        self.command = msg

    def _on_control(self, msg: m.Control) -> None:
        if msg.command == "stop":
            self._tally.steps = max(self._tally.steps, msg.t)
            self.ended = self._tally

    def send(self, entry: Entry) -> int:
        """Send a reward about the step on screen (minus the reaction time); its id."""
        self.sent += 1
        about = max(0, self.step - self.reaction_steps) if self.step >= 0 else -1
        self.bus.publish(
            m.TutorReward(
                t=self.step, value=entry.value, note=entry.note, sender=self.sender, id=self.sent, about=about
            )
        )
        return self.sent

    def wait_ack(self, rid: int, timeout: float) -> m.TutorAck | None:
        deadline = time.monotonic() + timeout
        while rid not in self.acks and time.monotonic() < deadline:
            self.bus.process(timeout=0.05)
        return self.acks.get(rid)
