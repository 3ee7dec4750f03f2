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
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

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


SIDES = ("ahead", "ahead-left", "left", "behind-left", "behind", "behind-right", "right", "ahead-right")
"""where something is around the robot, in eighths of a turn from straight ahead (left positive)."""
ENDED_AFTER = 3.0
"""seconds without the world (its liveliness token gone, no raw reading) after which the run
has ended: a world killed and restarted by the supervisor is back well within them."""


def side(bearing: float) -> str:
    """A person's word for a bearing in radians (left positive): 'ahead', 'behind-left', ..."""
    eighth = round(math.degrees(bearing) / 45.0) % 8
    return SIDES[eighth]


@dataclass(frozen=True)
class StepView:
    """What the robot did at one step: the cell it learnt in and the command it chose then."""

    t: int
    region: int
    bin: int
    lp: float
    command: m.Motor


class TutorClient:
    """Sends rewards and tracks what a person judging the robot needs to see, from the bus.

    The tutor watches the world, not only the robot's sensors: where the object is relative
    to the robot comes from the world's true pose and object position even when the robot
    does not see it."""

    def __init__(
        self,
        bus: Bus,
        sender: str | None = None,
        reaction_steps: int = 0,
        clock: Callable[[], float] = time.monotonic,
        world: str | None = None,
    ) -> None:
        """``world``: the service whose liveliness says the world runs (the registry's clock);
        with it, the client sees the run end when the world has gone for good."""
        self.bus = bus
        self.world = world
        self.clock = clock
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
        self.truth: tuple[float, float] | None = None
        """distance (m) and bearing (rad, left positive) of the object from the robot, as the world has it."""
        self.beams: tuple[bool, ...] = (False, False)
        """the gripper's break beams (inner, outer): the object is between the paddles."""
        self.own: list[m.TutorAck] = []
        """the hub's answers to this tutor's rewards, in order."""
        self._learnt: dict[int, m.Learning] = {}
        self._commands: dict[int, m.Motor] = {}
        self._world_gone_at: float | None = None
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
        if world is not None:
            bus.watch_alive(self._on_alive)

    @property
    def connected(self) -> bool:
        return self.clock() - self.last_raw_at < 2.0

    @property
    def steps_per_second(self) -> float | None:
        if len(self._rate) < 2 or self._rate[-1][0] <= self._rate[0][0]:
            return None
        (t0, s0), (t1, s1) = self._rate[0], self._rate[-1]
        return (s1 - s0) / (t1 - t0)

    def _on_ack(self, ack: m.TutorAck) -> None:
        if ack.sender == self.sender and ack.id not in self.acks:
            self.acks[ack.id] = ack
            self.own.append(ack)

    def _on_alive(self, service: str, present: bool) -> None:
        if service == self.world:
            self._world_gone_at = None if present else self.clock()

    def _on_raw(self, raw: m.Raw) -> None:
        now = self.clock()
        self.step, self.last_raw_at = raw.t, now
        self.pose, self.bumpers = (raw.pose[0], raw.pose[1], raw.pose[2]), raw.bumpers
        self.holding, self.closure, self.beams = raw.holding, raw.gripper, raw.beams
        dx, dy = raw.goal[0] - raw.pose[0], raw.goal[1] - raw.pose[1]
        bearing = math.atan2(dy, dx) - raw.pose[2]
        self.truth = (math.hypot(dx, dy), math.atan2(math.sin(bearing), math.cos(bearing)))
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
            self._learnt[msg.t] = msg
            _keep_last(self._learnt)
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
        self._commands[msg.t] = msg
        _keep_last(self._commands)

    @property
    def newest_step(self) -> StepView | None:
        """The newest step whose cell and command have both arrived (the two lines of the
        screen then belong to one step)."""
        both = set(self._learnt) & set(self._commands)
        if not both:
            return None
        t = max(both)
        learnt = self._learnt[t]
        return StepView(t, learnt.region, learnt.bin, learnt.lp, self._commands[t])

    @property
    def has_ended(self) -> bool:
        """The run has ended: the world said so, or it has been gone for ``ENDED_AFTER`` s."""
        gone = self._world_gone_at
        if self.ended is None and gone is not None and self.clock() - max(gone, self.last_raw_at) > ENDED_AFTER:
            self._tally.steps = max(self._tally.steps, self.step)
            self.ended = self._tally
        return self.ended is not None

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


def _keep_last(by_step: dict[int, Any], keep: int = 32) -> None:
    if len(by_step) > keep:
        for t in sorted(by_step)[:-keep]:
            del by_step[t]
