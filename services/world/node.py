"""The world's node: the loop's clock, in lock-step or in real time (DESIGN §3).

lockstep: raw(t+1) as soon as motor(t) arrives; if it does not arrive within
``republish`` seconds, raw(t) goes out again, so a restarted service picks the loop up
(every consumer repeats its answer to a repeated input). realtime: a step every control
period (ticks_per_step · dt) of wall time with the latest command; a command older than ``deadman`` steps means stop.
The world ends the run (a ``control`` stop) after ``steps`` steps or at the goal.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

from shared import messages as m
from shared.bus import ZenohBus
from shared.config import RunConfig
from shared.node import Node
from shared.wiring import build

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
        self._files = [None, None]
        self._next = 0
        self._last: dict | None = None

    def save(self, snap: dict) -> None:
        i = self._next
        f = self._files[i]
        if f is None:
            f = self._files[i] = open(self._slots[i], "w")
        f.seek(0)
        f.write(json.dumps(snap))
        f.truncate()
        f.flush()
        self._next = 1 - i
        self._last = snap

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
            self.path.write_text(json.dumps(self._last))


class WorldNode:
    def __init__(self, cfg: RunConfig, bus: ZenohBus, mode: str, steps: int | None,
                 run_dir: Path | None = None, republish: float = 0.5, deadman: int = 3) -> None:
        self.cfg, self.bus, self.mode = cfg, bus, mode
        self.core = build("world", cfg).core
        self.steps = steps
        self._checkpoint = Checkpoint(run_dir / "world.json") if run_dir is not None else None
        self.republish, self.deadman = republish, deadman
        self.node = Node("world", bus)
        self.goal = False
        self._latest = STOP
        self._last_raw = self.core.reset()
        snap = self._checkpoint.load() if self._checkpoint is not None else None
        if snap is not None:
            self.core.restore(snap)
            self._last_raw = self.core.sense()
            log.info("resumed at step %d from %s", self.core.t, self._checkpoint.path)
        self._sent_at = 0.0
        self._done = False
        bus.subscribe(m.Motor, self.on_motor)
        bus.subscribe(m.Percept, self.on_percept)
        if mode == "lockstep":
            self.node.every(0.05, self._watchdog)
        else:
            self.node.every(cfg.world.dt * cfg.world.ticks_per_step, self._realtime_step)
        self.node.every(0.05, self._check_done)

    def run(self, wait_for: tuple[str, ...] = (), timeout: float = 30.0) -> int:
        """Start the loop once the ``wait_for`` services are alive (so nothing misses step 0)."""
        if self._checkpoint is not None:
            self.node.on_exit.append(self._checkpoint.close)
        self._await(wait_for, timeout)
        self._publish(self._last_raw)
        return self.node.run()

    def _await(self, services: tuple[str, ...], timeout: float) -> None:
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

    def _publish(self, raw: m.Raw) -> None:
        fresh = raw is not self._last_raw
        self._last_raw = raw
        self._sent_at = time.monotonic()
        self.bus.publish(raw)
        if self._checkpoint is not None and fresh:
            # After the publish, while the rest of the loop works on raw(t): a killed world
            # resumes at this very step (its motor(t) has not been applied before this).
            self._checkpoint.save(self.core.snapshot())

    def _finished(self) -> bool:
        return (self.steps is not None and self.core.t >= self.steps) or (self.goal and self.cfg.scenario.end_at_goal)

    def on_percept(self, msg: m.Percept) -> None:
        if msg.goal_reached and not self.goal:
            log.info("goal reached at step %d", msg.t)
            self.goal = True

    def on_motor(self, msg: m.Motor) -> None:
        if self.mode == "lockstep":
            if msg.t == self.core.t and not self._finished():
                for raw in self.core.on_motor(msg):
                    self._publish(raw)
        elif msg.t >= self._latest.t:
            self._latest = msg

    def _watchdog(self) -> None:
        if not self._finished() and time.monotonic() - self._sent_at > self.republish:
            log.info("no motor(%d) yet: re-publishing raw(%d)", self.core.t, self.core.t)
            self._publish(self._last_raw)

    def _realtime_step(self) -> None:
        if self._finished():
            return
        cmd = self._latest if self._latest.t >= self.core.t - self.deadman else STOP
        self._publish(self.core.step(cmd.translational, cmd.rotational, cmd.gripper))

    def _check_done(self) -> None:
        if self._finished() and not self._done:
            self._done = True
            log.info("run complete at step %d (goal %s)", self.core.t, self.goal)
            # Let the last step's messages reach everyone before asking them to stop.
            self.node.every(1.0, self._send_stop)

    def _send_stop(self) -> None:
        self.bus.publish(m.Control(t=self.core.t, command="stop", scenario=self.cfg.scenario.name))
        self.node.stop.set()
