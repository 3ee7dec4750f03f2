"""What ``curiobot up`` tells the person while the set runs: a progress line, then a summary.

A client session of the set's router listens to the loop's messages and counts them
with the in-process runner's ``Tally``, so the summary at the end has the same words
as ``curiobot run``'s. A line every ``every`` seconds: step, steps/s, regions,
collisions, grips, goal. If the router cannot be reached yet, the watch tries again at
the next poll; the run does not depend on it. A step's message is counted once: a service
that comes back after a kill publishes its newest step again (the world re-sends raw(t)
when recorded(t) never came, the others answer it, the scripted tutor with the same reward),
and a second copy is not a second event.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from curiobot.runner import Tally
from curiobot.shared import messages as m
from curiobot.shared.bus import ZenohBus, open_zenoh_bus
from curiobot.shared.config import ConfigError

WATCH_WINDOW = 10_000
"""steps a message (a raw reading too) may be ahead of the newest raw reading the watch has
taken. Wider than the services' ``STEP_WINDOW``: the watch polls every 0.3 s and drains its
keys one after another (in order within a key, not across keys), so in lock-step one key's
messages may run a few hundred steps ahead of another's; a far-future forgery (a million
steps, 2^40) is still refused, and unlike the services' window no run of them is followed."""


RATE_SPAN = 1.0
"""seconds of marks the progress line's steps/s needs at least."""


class RunWatch:
    def __init__(
        self,
        endpoint: str,
        robot: str,
        every: float = 5.0,
        out=print,  # noqa: ANN001
        secure: str | None = None,
        ahead: int | None = None,
        label: str = "",
    ) -> None:
        """``ahead`` (default ``WATCH_WINDOW``): a message further ahead of the world's newest
        step the watch has taken is refused, so a forged far-future step cannot make the
        progress line or the summary say what did not happen. ``label``: what its progress
        line starts with (a fleet's robot id)."""
        self.endpoint, self.robot, self.every, self.out = endpoint, robot, every, out
        self.label = label
        self.secure, self.ahead = secure, WATCH_WINDOW if ahead is None else ahead
        self.bus: ZenohBus | None = None
        self.tally = Tally()
        self._marks: list[tuple[float, int]] = []
        self.refused = 0
        """messages too far ahead of the world's newest step, left uncounted."""
        self._newest: dict[type, int] = {}
        """the newest step counted of each message type."""
        self._rewards: set[tuple[int, str, str, int]] = set()
        """the tutor rewards counted, as (t, user, sender, id)."""
        self._next = time.monotonic() + every

    def _open(self) -> None:
        try:
            self.bus = open_zenoh_bus(self.robot, connect=[self.endpoint], inbox=100_000, secure=self.secure)
        except ConfigError:
            return  # the router is not up yet: try at the next poll
        t = self.tally
        # polled, not called back: four messages a step woke this process four times, which
        # cost the lock-step set ~8% of its speed on two cores (bench zenoh's trace)
        self.bus.subscribe_polled(m.Raw, self.once(m.Raw, self._on_raw))
        self.bus.subscribe_polled(m.Percept, self.once(m.Percept, t.on_percept))
        self.bus.subscribe_polled(m.Learning, self.once(m.Learning, t.on_learning))
        self.bus.subscribe_polled(m.Motor, self.once(m.Motor, t.on_motor))
        self.bus.subscribe_polled(m.TutorReward, self._on_tutor)

    def once(self, kind: type, handler: Callable[[Any], None]) -> Callable[[Any], None]:
        """``handler`` for the messages of ``kind`` newer than the newest counted (the loop's
        steps only go forward; a re-published step is dropped)."""

        def counted(msg: Any) -> None:
            if msg.t <= self._newest.get(kind, -1):
                return
            world = self._newest.get(m.Raw, -1)
            if world >= 0 and msg.t > world + self.ahead:  # no resync rule: only the world moves it
                self.refused += 1
                return
            self._newest[kind] = msg.t
            handler(msg)

        return counted

    def _on_tutor(self, msg: m.TutorReward) -> None:
        """Each reward once, as the recorder counts them: a person may reward one step twice
        (two ids), while a tutor answering a re-published raw(t) sends the same reward again."""
        key = (msg.t, msg.user, msg.sender, msg.id)
        if key not in self._rewards:
            self._rewards.add(key)
            self.tally.on_tutor(msg)

    def _on_raw(self, raw: m.Raw) -> None:
        self.tally.on_raw(raw)
        self.tally.steps = max(self.tally.steps, raw.t)
        now = time.monotonic()
        self._marks.append((now, raw.t))
        while self._marks and now - self._marks[0][0] > 5.0:
            del self._marks[0]

    @property
    def rate(self) -> float | None:
        """Steps/s over the last 5 s; None over less than ``RATE_SPAN`` (a watch that has just
        joined takes a backlog of steps in one poll: 38 steps in a millisecond is no rate)."""
        if len(self._marks) < 2 or self._marks[-1][0] - self._marks[0][0] < RATE_SPAN:
            return None
        (t0, s0), (t1, s1) = self._marks[0], self._marks[-1]
        return (s1 - s0) / (t1 - t0)

    def poll(self) -> None:
        """Handle what arrived; print the progress line when it is due."""
        if self.bus is None:
            self._open()
        if self.bus is not None:
            self.bus.process(timeout=0)
        if time.monotonic() >= self._next:
            self._next += self.every
            self.out(self.line(), flush=True)

    def line(self) -> str:
        t, rate = self.tally, self.rate
        goal = f"goal at step {t.goal_step}" if t.goal_step is not None else "goal not yet"
        speed = f"{rate:.1f} steps/s" if rate is not None else "- steps/s"
        who = f"{self.label}  " if self.label else ""
        return (
            f"curiobot up: {who}step {t.steps}  {speed}  regions {t.regions}  collisions {t.collisions}  "
            f"grips {t.grips}  {goal}"
        )

    def summary(self) -> dict[str, object]:
        """The run as ``curiobot run`` reports it (the fields a watcher can count)."""
        counts = self.tally.counts()
        counts.pop("goal_room_step")  # the watcher has no world file to know the rooms
        return counts

    def close(self) -> None:
        if self.bus is not None:
            self.bus.process(timeout=0)  # what came before the services stopped (they have)
            self.bus.close()
            self.bus = None
