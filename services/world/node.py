"""The world's node: the loop's clock, in lock-step or in real time (DESIGN §3).

Two clocks, chosen at the entry point (``Lockstep`` or ``Realtime``):
lockstep: raw(t+1) as soon as motor(t) arrives; if it does not arrive within
``republish`` seconds, raw(t) goes out again, so a restarted service picks the loop up
(every consumer repeats its answer to a repeated input). realtime: a step every control
period (ticks_per_step · dt) of wall time with the latest command; a command older than
``deadman`` steps means stop. The world ends the run (a ``control`` stop) after
``steps`` steps or at the goal; it checkpoints its state after every step and resumes
from the checkpoint when restarted.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path
from typing import Protocol, TextIO

from curiobot.shared import messages as m
from curiobot.shared.bus import Bus
from curiobot.shared.config import RunConfig
from curiobot.shared.events import goal_reached
from curiobot.shared.files import replace_atomically
from curiobot.shared.node import Clock, Node

log = logging.getLogger("curiobot.world")
STOP = m.Motor(t=-1, translational=0.0, rotational=0.0, gripper="none")


class Checkpoint:
    """The world's state after every step, cheaply: two slots written in turn, in place.

    A rename per step costs about a millisecond here; rewriting an open file costs tens
    of microseconds. A kill during a write can spoil at most the slot being written, so
    ``load`` takes the valid slot with the later step. ``path`` itself always holds the
    latest state, as JSON, when the world stops cleanly (tests and tools read it).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self._slots = [path.with_suffix(".a"), path.with_suffix(".b")]
        self._files: list[TextIO | None] = [None, None]
        self._next = 0
        self._last: str | None = None

    def save(self, text: str) -> None:
        """Write the state, as JSON, into the next slot."""
        i = self._next
        f = self._files[i]
        if f is None:
            f = self._files[i] = open(self._slots[i], "w")
        try:
            f.seek(0)
            f.write(text)
            f.truncate()
            f.flush()
        except OSError as exc:  # a full disk spoils this slot only; the other one holds the step before
            exc.filename = exc.filename or str(self._slots[i])
            raise
        self._next = 1 - i
        self._last = text

    def load(self) -> dict | None:
        best = None
        for slot in (*self._slots, self.path):
            try:
                snap = json.loads(slot.read_text())
            except (OSError, ValueError):
                continue
            if best is None or snap["t"] > best["t"]:
                best = snap
        return best

    def close(self) -> None:
        for f in self._files:
            if f is not None:
                f.close()
        if self._last is not None:
            text = self._last
            replace_atomically(self.path, lambda tmp: tmp.write_text(text))  # a full disk keeps the old one


class WorldClock(Protocol):
    """When the world steps: on each motor command, on a timer, or both."""

    def attach(self, world: WorldNode) -> None:
        """Add the clock's ticks to the world's node."""

    def on_motor(self, world: WorldNode, msg: m.Motor) -> None:
        """A motor command arrived."""

    def on_peers(self, world: WorldNode) -> None:
        """A peer the world waits for came or went (``world.missing`` says who is gone)."""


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

    def attach(self, world: WorldNode) -> None:
        world.node.every(0.05, lambda: self._watchdog(world))
        if self.await_recorded:
            world.bus.subscribe(m.Recorded, lambda msg: self.on_recorded(world, msg))

    def on_recorded(self, world: WorldNode, msg: m.Recorded) -> None:
        if world.core.t >= msg.t > self.recorded:
            self.recorded = msg.t
            if self.ready and self.ready[0][0].t == msg.t + 1 and not world.missing:
                self._send(world)

    def on_motor(self, world: WorldNode, msg: m.Motor) -> None:
        if msg.t != world.core.t or world.finished():
            return
        if world.missing:
            self.held = msg
            return
        self.held = None
        self.ready = [world.prepare_step(raw) for raw in world.core.on_motor(msg)]
        if not self.await_recorded or self.recorded >= msg.t:
            self._send(world)

    def _send(self, world: WorldNode) -> None:
        ready, self.ready = self.ready, []
        for raw, snapshot in ready:
            world.publish_step(raw, snapshot)

    def on_peers(self, world: WorldNode) -> None:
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

    def _watchdog(self, world: WorldNode) -> None:
        if not world.finished() and world.node.clock() - world.sent_at > self.republish:
            log.info("no motor(%d) yet: re-publishing raw(%d)", world.core.t, world.core.t)
            world.publish(world.last_raw)


class Realtime:
    """A step every ``period`` s with the latest command; one older than ``deadman`` steps means stop."""

    def __init__(self, period: float, deadman: int = 3) -> None:
        self.period, self.deadman = period, deadman
        self.latest = STOP

    def attach(self, world: WorldNode) -> None:
        world.node.every(self.period, lambda: self._step(world))

    def on_motor(self, world: WorldNode, msg: m.Motor) -> None:
        # motor(t) answers raw(t): one from the world's future is forged or stale-clocked
        if self.latest.t <= msg.t <= world.core.t:
            self.latest = msg

    def on_peers(self, world: WorldNode) -> None:
        """Real time does not wait for anyone: the deadman covers a missing action node."""

    def _step(self, world: WorldNode) -> None:
        if world.finished():
            return
        cmd = self.latest if self.latest.t >= world.core.t - self.deadman else STOP
        world.publish_step(world.core.step(cmd.translational, cmd.rotational, cmd.gripper))


class WorldNode:
    """The world core on a bus, driven by a clock; ends the run and checkpoints every step."""

    def __init__(
        self,
        core,
        cfg: RunConfig,
        bus: Bus,
        clock: WorldClock,
        steps: int | None,
        run_dir: Path | None = None,
        wall_clock: Clock = time.monotonic,
    ) -> None:
        self.core, self.cfg, self.bus, self.clock = core, cfg, bus, clock
        self.steps = steps
        self._checkpoint = Checkpoint(run_dir / "world.json") if run_dir is not None else None
        self.node = Node("world", bus, clock=wall_clock)
        self.goal = False
        self.last_raw = self.core.reset()
        snap = self._checkpoint.load() if self._checkpoint is not None else None
        if snap is not None:
            self.core.restore(snap)
            self.goal = bool(snap.get("goal_reached", False))  # a run that ends at the goal stays ended
            self.last_raw = self.core.sense()
            log.info("resumed at step %d from %s", self.core.t, run_dir)
        self.sent_at = 0.0
        self._done = False
        self.peers: tuple[str, ...] = ()
        self.missing: set[str] = set()
        """peers the world waited for at the start whose token is gone now."""
        bus.subscribe(m.Motor, lambda msg: clock.on_motor(self, msg))
        clock.attach(self)
        self.node.every(0.05, self._check_done)

    def run(self, wait_for: tuple[str, ...] = (), timeout: float = 30.0) -> int:
        """Start the loop once the ``wait_for`` services are alive (so nothing misses step 0)."""
        self.start(wait_for, timeout)
        return self.node.run()

    def start(self, wait_for: tuple[str, ...] = (), timeout: float = 30.0) -> None:
        """Wait for the peers, then publish the first raw reading."""
        if self._checkpoint is not None:
            self.node.on_exit.append(self._checkpoint.close)
        self._await(wait_for, timeout)
        self.peers = wait_for
        if wait_for:
            self.bus.watch_alive(self._on_alive)
        self.publish(self.last_raw)

    def _on_alive(self, service: str, present: bool) -> None:
        if service not in self.peers:
            return
        if present:
            self.missing.discard(service)
        else:
            log.warning("%s is gone: holding the loop until it is back", service)
            self.missing.add(service)
        self.clock.on_peers(self)

    def _await(self, services: tuple[str, ...], timeout: float) -> None:
        if not services:
            return
        deadline = time.monotonic() + timeout
        missing = list(services)
        while missing and time.monotonic() < deadline and not self.node.stop.is_set():
            alive = self.bus.alive(timeout=0.5)
            missing = [s for s in services if s not in alive]
            if missing:
                time.sleep(0.1)
        if missing:
            log.warning("starting without %s (not alive after %.0f s)", ", ".join(missing), timeout)
        else:
            time.sleep(0.2)  # their subscriptions travel with their tokens; let them land

    def publish(self, raw: m.Raw, snapshot: str | None = None) -> None:
        """Send ``raw``, a new one checkpointed first (``snapshot``: the checkpoint made when
        it was computed; else the core's state now)."""
        fresh = raw is not self.last_raw
        self.last_raw = raw
        if self._checkpoint is not None and fresh:
            # Before the publish: a world killed after publishing raw(t) but before saving it
            # would resume at t-1, while every peer, already at t, ignores raw(t-1) for good.
            # Saved first, a killed world resumes at t and publishes raw(t) again (harmless).
            self._checkpoint.save(snapshot if snapshot is not None else self._snapshot(self.goal))
        self.sent_at = self.node.clock()
        self.bus.publish(raw)

    def _snapshot(self, goal: bool) -> str:
        return json.dumps({**self.core.snapshot(), "goal_reached": goal})

    def prepare_step(self, raw: m.Raw) -> tuple[m.Raw, str | None]:
        """A new step's raw reading with its checkpoint, made now (the core has just
        computed it), for ``publish_step`` to send later."""
        if self._checkpoint is None:
            return raw, None
        return raw, self._snapshot(self.goal or goal_reached(raw, self.cfg.scenario.goal_event))

    def finished(self) -> bool:
        return (self.steps is not None and self.core.t >= self.steps) or (self.goal and self.cfg.scenario.end_at_goal)

    def publish_step(self, raw: m.Raw, snapshot: str | None = None) -> None:
        """Publish a new step's raw reading; the goal is decided here, on the world's own state
        (the rule fusion reports it by), never by a message anyone could publish."""
        if not self.goal and goal_reached(raw, self.cfg.scenario.goal_event):
            log.info("goal reached at step %d", raw.t)
            self.goal = True
        self.publish(raw, snapshot)

    def _check_done(self) -> None:
        if self.finished() and not self._done:
            self._done = True
            log.info("run complete at step %d (goal %s)", self.core.t, self.goal)
            # Let the last step's messages reach everyone before asking them to stop.
            self.node.every(1.0, self._send_stop)

    def _send_stop(self) -> None:
        self.bus.publish(m.Control(t=self.core.t, command="stop", scenario=self.cfg.scenario.name))
        self.node.stop.set()
