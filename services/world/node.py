"""The world's node: the world core on a bus, stepped by a clock (``clocks.py``: lock-step or
real time, chosen at the entry point). The world ends the run (a ``control`` stop) after
``steps`` steps or at the goal; it checkpoints its state after every step (``snapshot.py``)
and resumes from the checkpoint when restarted.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

from curiobot.services.world.clocks import WorldClock
from curiobot.services.world.snapshot import Checkpoint
from curiobot.shared import messages as m
from curiobot.shared.bus import Bus
from curiobot.shared.config import RunConfig
from curiobot.shared.events import goal_reached
from curiobot.shared.node import Clock, Node

log = logging.getLogger("curiobot.world")
STOP_AFTER = 1.0
"""s after the last step before the world asks everyone to stop, so that the last step's
messages reach everyone; in lock-step sooner, ``STOP_GRACE`` after the clock has seen the
last step answered (``WorldClock.settled``): a second of every set's end, waited for nothing."""
STOP_GRACE = 0.1
"""s between the last step answered (lock-step) and the stop."""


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
        self._done_at: float | None = None
        self._settled_at: float | None = None
        self._stopping = False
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
        """Once the run is complete, ask everyone to stop when its last step's messages have
        reached them: ``STOP_GRACE`` after the clock says the step is answered, or at most
        ``STOP_AFTER`` after it."""
        if not self.finished() or self._stopping:
            return
        now = self.node.clock()
        if self._done_at is None:
            self._done_at = now
            log.info("run complete at step %d (goal %s)", self.core.t, self.goal)
        if self._settled_at is None and self.clock.settled(self):
            self._settled_at = now
        settled = self._settled_at is not None and now - self._settled_at >= STOP_GRACE
        if settled or now - self._done_at >= STOP_AFTER:
            self._stopping = True
            self.bus.publish(m.Control(t=self.core.t, command="stop", scenario=self.cfg.scenario.name))
            self.node.stop.set()
