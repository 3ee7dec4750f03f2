"""The loop's clock, in lock-step or in real time (DESIGN §3): when the world steps.

``Lockstep``: raw(t+1) as soon as motor(t) arrives; if it does not arrive within
``republish`` seconds, raw(t) goes out again, so a restarted service picks the loop up
(every consumer repeats its answer to a repeated input). ``Realtime``: a step every control
period (ticks_per_step · dt) of wall time with the latest command; a command older than
``deadman`` steps means stop. A clock drives the world's node through ``Stepped``, what it
needs of it.
"""

from __future__ import annotations

import logging
from typing import Any, Protocol

from curiobot.shared import messages as m
from curiobot.shared.bus import Bus
from curiobot.shared.node import Node

log = logging.getLogger("curiobot.world")


class Stepped(Protocol):
    """What a clock needs of the world's node (``node.WorldNode``)."""

    core: Any
    """the world core: its step ``t``, ``on_motor`` and ``step``."""
    node: Node
    bus: Bus
    missing: set[str]
    """peers the world waited for at the start whose token is gone now."""
    sent_at: float
    """when raw(t) went out last, on the node's clock."""
    last_raw: m.Raw

    def finished(self) -> bool: ...

    def prepare_step(self, raw: m.Raw) -> tuple[m.Raw, str | None]: ...

    def publish_step(self, raw: m.Raw, snapshot: str | None = None) -> None: ...

    def publish(self, raw: m.Raw, snapshot: str | None = None) -> None: ...


STOP = m.Motor(t=-1, translational=0.0, rotational=0.0, gripper="none")


class WorldClock(Protocol):
    """When the world steps: on each motor command, on a timer, or both."""

    def attach(self, world: Stepped) -> None:
        """Add the clock's ticks to the world's node."""

    def on_motor(self, world: Stepped, msg: m.Motor) -> None:
        """A motor command arrived."""

    def on_peers(self, world: Stepped) -> None:
        """A peer the world waits for came or went (``world.missing`` says who is gone)."""

    def settled(self, world: Stepped) -> bool:
        """Whether everything the last step makes has been answered as this clock waits for
        it (the world may then end the run without waiting out ``STOP_AFTER``)."""
        ...


class Lockstep:
    """raw(t+1) as soon as motor(t) arrives; raw(t) again after ``republish`` s without it.

    While a peer the world waited for at the start is gone (its liveliness token
    vanished: killed, restarting), the world holds motor(t) and steps on only when the
    peer is back, so a restarted service (the recorder above all) misses no step it
    could have seen. Waiting for ``recorded(t)`` as well, the world computes step t+1 (and
    its checkpoint) as soon as motor(t) arrives and only sends it when ``recorded(t)``
    comes: the recorder's leg, the loop's longest, hides the world's own work."""

    def __init__(self, republish: float = 0.5, await_recorded: bool = False) -> None:
        """``await_recorded``: step past t only once the recorder says ``recorded(t)`` too."""
        self.republish = republish
        self.held: m.Motor | None = None
        self.await_recorded = await_recorded
        self.ready: list[tuple[m.Raw, str | None]] = []
        """step t+1, computed, waiting for recorded(t): each raw with its checkpoint."""
        self.recorded = -1
        self.answered = -1
        """the newest step whose motor command came (the last step's too, which moves nothing)."""

    def attach(self, world: Stepped) -> None:
        world.node.every(0.05, lambda: self._watchdog(world))
        if self.await_recorded:
            world.bus.subscribe(m.Recorded, lambda msg: self.on_recorded(world, msg))

    def on_recorded(self, world: Stepped, msg: m.Recorded) -> None:
        if world.core.t >= msg.t > self.recorded:
            self.recorded = msg.t
            if self.ready and self.ready[0][0].t == msg.t + 1 and not world.missing:
                self._send(world)

    def on_motor(self, world: Stepped, msg: m.Motor) -> None:
        if msg.t != world.core.t:
            return
        self.answered = max(self.answered, msg.t)
        if world.finished():
            return
        if world.missing:
            self.held = msg
            return
        self.held = None
        self.ready = [world.prepare_step(raw) for raw in world.core.on_motor(msg)]
        if not self.await_recorded or self.recorded >= msg.t:
            self._send(world)

    def _send(self, world: Stepped) -> None:
        ready, self.ready = self.ready, []
        for raw, snapshot in ready:
            world.publish_step(raw, snapshot)

    def on_peers(self, world: Stepped) -> None:
        if world.missing:
            return
        if self.held is not None or (self.ready and self.recorded < self.ready[0][0].t - 1):
            # raw(t) again rather than the held motor(t) (or the step computed from it): every
            # service repeats its answer for step t, so a restarted one (the recorder above
            # all) gets what it missed of it
            log.info("every peer is back: re-publishing raw(%d)", world.last_raw.t)
            self.held = None
            world.publish(world.last_raw)
        elif self.ready:
            self._send(world)  # recorded(t) came while a peer was gone

    def settled(self, world: Stepped) -> bool:
        """The last step answered: its motor command in and, awaiting the recorder, its
        ``recorded(t)``, which comes once every message of the step has (the scripted tutor's
        reward and verdict among them: the hub's ``rewards(t)`` waits for the verdict)."""
        t = world.core.t
        return world.finished() and self.answered >= t and (not self.await_recorded or self.recorded >= t)

    def _watchdog(self, world: Stepped) -> None:
        if not world.finished() and world.node.clock() - world.sent_at > self.republish:
            log.info("no motor(%d) yet: re-publishing raw(%d)", world.core.t, world.core.t)
            world.publish(world.last_raw)


class Realtime:
    """A step every ``period`` s with the latest command; one older than ``deadman`` steps means stop."""

    def __init__(self, period: float, deadman: int = 3) -> None:
        self.period, self.deadman = period, deadman
        self.latest = STOP

    def attach(self, world: Stepped) -> None:
        world.node.every(self.period, lambda: self._step(world))

    def on_motor(self, world: Stepped, msg: m.Motor) -> None:
        # motor(t) answers raw(t): one from the world's future is forged or stale-clocked
        if self.latest.t <= msg.t <= world.core.t:
            self.latest = msg

    def on_peers(self, world: Stepped) -> None:
        """Real time does not wait for anyone: the deadman covers a missing action node."""

    def settled(self, world: Stepped) -> bool:
        """Never said: a real-time run ends ``STOP_AFTER`` after its last step."""
        return False

    def _step(self, world: Stepped) -> None:
        if world.finished():
            return
        cmd = self.latest if self.latest.t >= world.core.t - self.deadman else STOP
        world.publish_step(world.core.step(cmd.translational, cmd.rotational, cmd.gripper))
