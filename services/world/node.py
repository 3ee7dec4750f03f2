"""The world's node: the loop's clock, in lock-step or in real time (DESIGN §3).

lockstep: raw(t+1) as soon as motor(t) arrives; if it does not arrive within
``republish`` seconds, raw(t) goes out again, so a restarted service picks the loop up
(every consumer repeats its answer to a repeated input). realtime: a step every dt of
wall time with the latest command; a command older than ``deadman`` steps means stop.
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


class WorldNode:
    def __init__(self, cfg: RunConfig, bus: ZenohBus, mode: str, steps: int | None,
                 run_dir: Path | None = None, republish: float = 0.5, deadman: int = 3) -> None:
        self.cfg, self.bus, self.mode = cfg, bus, mode
        self.core = build("world", cfg).core
        self.steps = steps
        self._checkpoint = run_dir / "world.json" if run_dir is not None else None
        self.republish, self.deadman = republish, deadman
        self.node = Node("world", bus)
        self.goal = False
        self._latest = STOP
        self._last_raw = self.core.reset()
        if self._checkpoint is not None and self._checkpoint.exists():
            self.core.restore(json.loads(self._checkpoint.read_text()))
            self._last_raw = self.core.sense()
            log.info("resumed at step %d from %s", self.core.t, self._checkpoint)
        self._sent_at = 0.0
        self._done = False
        bus.subscribe(m.Motor, self.on_motor)
        bus.subscribe(m.Percept, self.on_percept)
        if mode == "lockstep":
            self.node.every(0.05, self._watchdog)
        else:
            self.node.every(cfg.world.dt, self._realtime_step)
        self.node.every(0.05, self._check_done)

    def run(self) -> int:
        self._publish(self._last_raw)
        return self.node.run()

    def _publish(self, raw: m.Raw) -> None:
        if self._checkpoint is not None and raw is not self._last_raw:
            tmp = self._checkpoint.with_suffix(".tmp")
            tmp.write_text(json.dumps(self.core.snapshot()))
            tmp.replace(self._checkpoint)  # a killed world resumes at this very step
        self._last_raw = raw
        self._sent_at = time.monotonic()
        self.bus.publish(raw)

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
