"""Turns bus messages into Rerun entities; holds the recording stream.

This is the only module that writes Rerun data. A ``Recorder`` subscribes to every
key (``attach``), logs each message at timelines ``step`` and ``sim_time``, and
``close()`` flushes and finalises the file (called on SIGTERM/SIGINT and on stop, so
the .rrd always gets its footer).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from shared import messages as m
from shared.config import RunConfig
from services.fusion.layout import SENSOR_NAMES
from services.recorder import entities as E
from services.world.arena import OBSTACLE, load_arena
from services.world.robot import SONAR_ANGLE, SONAR_XY

PATH_EVERY = 25
"""steps between re-logging the whole path strip."""


def blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin="world", name="World"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin=E.LP, name="Learning progress per region"),
                rrb.TimeSeriesView(origin="rewards", name="Rewards"),
                rrb.TimeSeriesView(origin="action", name="Actions"),
                rrb.TextLogView(origin=E.LOG, name="Log"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=False,
    )


class Recorder:
    def __init__(self, cfg: RunConfig, path: Path) -> None:
        self.cfg = cfg
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = rr.RecordingStream("curiobot", recording_id=f"{cfg.scenario.name}-{cfg.condition}-{cfg.seed}")
        self.rec.save(str(path), default_blueprint=blueprint())
        self._path: list[tuple[float, float]] = []
        self._t = -1
        self._goal: tuple[float, float] | None = None
        self._region_count = -1
        self._closed = False
        self.logged = 0
        self._static_world()

    def _static_world(self) -> None:
        arena = load_arena(self.cfg.scenario.world)
        walls = [list(b.corners) + [b.corners[0]] for b in arena.boxes if b.kind != OBSTACLE]
        self.rec.log(E.WALLS, rr.LineStrips2D(walls, colors=[90, 90, 90]), static=True)
        obstacles = [b for b in arena.boxes if b.kind == OBSTACLE]
        self.rec.log(E.OBSTACLES, rr.LineStrips2D([list(b.corners) + [b.corners[0]] for b in obstacles],
                                                  labels=[b.name for b in obstacles], colors=[40, 160, 60]), static=True)
        c = self.cfg
        self.rec.log(E.RUN, rr.TextDocument(f"scenario {c.scenario.name}, condition {c.condition}, seed {c.seed}"),
                     static=True)

    def attach(self, bus) -> None:
        for cls, fn in ((m.Raw, self.on_raw), (m.Percept, self.on_percept), (m.Learning, self.on_learning),
                        (m.Rewards, self.on_rewards), (m.Motor, self.on_motor), (m.TutorReward, self.on_tutor)):
            bus.subscribe(cls, fn)

    def _at(self, t: int) -> None:
        self.logged += 1
        if t == self._t:
            return
        self._t = t
        self.rec.set_time("step", sequence=t)
        self.rec.set_time("sim_time", duration=t * self.cfg.world.dt)

    def on_raw(self, raw: m.Raw) -> None:
        self._at(raw.t)
        x, y, h = raw.pose
        log = self.rec.log
        log(E.ROBOT, rr.Points2D([[x, y]], radii=0.2))
        log(E.HEADING, rr.Arrows2D(origins=[[x, y]], vectors=[[0.3 * math.cos(h), 0.3 * math.sin(h)]]))
        if raw.goal != self._goal:
            self._goal = raw.goal
            log(E.GOAL, rr.Points2D([list(raw.goal)], radii=0.05, colors=[220, 40, 40]))
        c, s = math.cos(h), math.sin(h)
        ox = x + SONAR_XY[:, 0] * c - SONAR_XY[:, 1] * s
        oy = y + SONAR_XY[:, 0] * s + SONAR_XY[:, 1] * c
        r = np.asarray(raw.sonar)
        ex, ey = ox + r * np.cos(SONAR_ANGLE + h), oy + r * np.sin(SONAR_ANGLE + h)
        log(E.SONAR, rr.LineStrips2D(np.stack([np.c_[ox, oy], np.c_[ex, ey]], axis=1)))
        if raw.fiducials:
            f = raw.fiducials[0]
            log(E.FIDUCIAL, rr.Points2D([[x + f.x * c - f.y * s, y + f.x * s + f.y * c]], radii=0.08))
        self._path.append((x, y))
        if raw.t % PATH_EVERY == 0:
            log(E.PATH, rr.LineStrips2D([self._path], colors=[30, 110, 220]))

    def on_percept(self, p: m.Percept) -> None:
        self._at(p.t)
        self.rec.log(E.SENSORS, rr.Scalars(list(p.s)))
        if p.collision:
            self.rec.log(E.COLLISION, rr.Scalars([1.0]))
        if p.goal_reached:
            self.rec.log(E.LOG, rr.TextLog(f"{E.GOAL_PREFIX} at step {p.t}", level="INFO"))

    def on_learning(self, msg: m.Learning) -> None:
        self._at(msg.t)
        if msg.region_count != self._region_count:
            self._region_count = msg.region_count
            self.rec.log(E.REGION_COUNT, rr.Scalars([float(msg.region_count)]))
        if msg.region < 0:
            return
        self.rec.log(f"{E.LP}/{msg.region}", rr.Scalars([msg.lp]))
        self.rec.log(f"{E.ERROR}/{msg.region}", rr.Scalars([msg.mean_error]))
        if msg.split is not None:
            sp = msg.split
            self.rec.log(E.LOG, rr.TextLog(
                f"{E.SPLIT_PREFIX} region {sp.parent} on {_dim_name(sp.dim)} at {sp.value:.3f} -> {sp.low}, {sp.high}",
                level="INFO"))

    def on_rewards(self, msg: m.Rewards) -> None:
        if not msg.events:
            return
        self._at(msg.t)
        for ev in msg.events:
            self.rec.log(f"{E.REWARD_EVENTS}/{ev.kind}", rr.Scalars([ev.value]))

    def on_motor(self, msg: m.Motor) -> None:
        self._at(msg.t)
        close = 1.0 if msg.gripper == "close" else 0.0
        self.rec.log(E.COMMAND, rr.Scalars([msg.translational, msg.rotational, close, float(msg.region)]))

    def on_tutor(self, msg: m.TutorReward) -> None:
        self._at(max(msg.t, 0))
        self.rec.log(E.TUTOR, rr.Scalars([msg.value if math.isfinite(msg.value) else 0.0]))
        note = f" ({msg.note})" if msg.note else ""
        self.rec.log(E.LOG, rr.TextLog(f"tutor {msg.sender}: {msg.value:+g}{note}", level="INFO"))

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._path:
            self.rec.log(E.PATH, rr.LineStrips2D([self._path], colors=[30, 110, 220]))
        self.rec.flush()
        self.rec.disconnect()


def _dim_name(dim: int) -> str:
    names = SENSOR_NAMES + ("translational", "rotational", "gripper")
    return names[dim] if 0 <= dim < len(names) else str(dim)
