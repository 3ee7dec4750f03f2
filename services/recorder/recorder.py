"""Turns bus messages into Rerun entities; holds the recording stream.

This is the only module that writes Rerun data. A ``Recorder`` subscribes to every
key (``attach``) and files each message under timelines ``step`` and ``sim_time``.
Per-step data is buffered and sent in columns (``send_columns``) every
``FLUSH_EVERY`` steps: one ``rr.log`` per value costs ~100 µs of Python here, which
would make the recorder the busiest process on a 2-core machine. ``close()`` flushes
and finalises the file (called on SIGTERM/SIGINT and on stop, so the .rrd always gets
its footer).
"""

from __future__ import annotations

import logging
import math
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from curiobot.services.recorder import entities as E
from curiobot.shared import messages as m
from curiobot.shared import reward_kinds
from curiobot.shared.bins import motor_bins
from curiobot.shared.config import RunConfig
from curiobot.shared.layout import (
    FRONT_X,
    GRIPPER_TIP_X,
    HALF_W,
    PADDLE_GAP,
    REAR_X,
    SENSOR_NAMES,
    SONAR_ANGLE,
    SONAR_XY,
)
from curiobot.shared.lazy import lazy_import
from curiobot.shared.worlds import OBSTACLE, load_arena

log = logging.getLogger("curiobot.recorder")

rr = lazy_import("rerun")  # heavy (~0.3 s): loaded when a recorder starts
if TYPE_CHECKING:
    import rerun

PATH_CHUNK = 250
"""steps of path a path entity holds at least (``world/path/<k>``; a chunk ends at the first
send beyond them): each flush re-logs only the newest chunk, so the recorder's work and the
recording grow with the steps, not with their square (re-logging the whole path took a
third of its loop after 7,000 steps)."""
FLUSH_EVERY = 100
"""steps of per-step data buffered before it is sent as columns (and at least every 0.5 s:
the node's timer, ``send_pending``). Each send costs a call per entity, so in lock-step 100
steps a batch ran the set ~10% faster than 25 (``bench zenoh``, docs/benchmarks.md)."""


class ColumnBuffer:
    """Rows of (step, payload) per (entity, kind), sent as Rerun columns on flush."""

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self.rows: dict[tuple[str, str], list] = {}

    def add(self, entity: str, kind: str, t: int, payload: Any) -> None:
        self.rows.setdefault((entity, kind), []).append((t, payload))

    def extend(self, entity: str, kind: str, steps: Any, payloads: Any) -> None:
        """Rows of many steps at once (``payloads[i]`` at ``steps[i]``)."""
        self.rows.setdefault((entity, kind), []).extend(zip(steps, payloads, strict=True))

    def flush(self, rec: rerun.RecordingStream) -> None:
        timelines: dict[tuple[int, ...], list] = {}  # most entities of a batch share its steps: one pair each
        for (entity, kind), rows in self.rows.items():
            key = tuple(t for t, _ in rows)
            indexes = timelines.get(key)
            if indexes is None:
                steps = np.array(key, dtype=np.int64)
                indexes = [rr.TimeColumn("step", sequence=steps), rr.TimeColumn("sim_time", duration=steps * self.dt)]
                timelines[key] = indexes
            payloads = [p for _, p in rows]
            n = len(rows)
            if kind == "scalars":
                lengths = [len(p) for p in payloads]
                cols = rr.Scalars.columns(scalars=np.concatenate(payloads)).partition(lengths)
            elif kind == "points":
                cols = rr.Points2D.columns(positions=np.array(payloads)).partition([1] * n)
            elif kind == "labelled":  # payload (x, y, text)
                cols = rr.Points2D.columns(
                    positions=np.array([p[:2] for p in payloads]), labels=[p[2] for p in payloads]
                ).partition([1] * n)
            elif kind == "arrows":
                arr = np.array(payloads)
                cols = rr.Arrows2D.columns(origins=arr[:, 0], vectors=arr[:, 1]).partition([1] * n)
            else:  # strips: each payload an (k, 2, 2) array of segments (one array: rerun's fast path, ~30x)
                cols = rr.LineStrips2D.columns(strips=np.concatenate(payloads)).partition([len(p) for p in payloads])
            rec.send_columns(entity, indexes=indexes, columns=cols)
        self.rows.clear()


BODY_OUTLINE = np.array([(REAR_X, -HALF_W), (FRONT_X, -HALF_W), (FRONT_X, HALF_W), (REAR_X, HALF_W)])
"""the body's corners in the robot frame."""
Y_UP = (1.0, -1.0, 1.0)
"""Rerun's 2D view draws y down (image convention); the world is drawn y up, as in `report`."""
PATH_OLD, PATH_LAST, PATH_NEW = np.array([190, 215, 250]), np.array([105, 140, 220]), np.array([20, 70, 190])
"""the path's colours: older chunks, the chunk before the newest, the newest."""


def blueprint() -> rerun.blueprint.Blueprint:
    return rr.blueprint.Blueprint(
        rr.blueprint.Horizontal(
            # from "/" so that world's own transform (y up) applies; a view ignores its origin's
            rr.blueprint.Spatial2DView(origin="/", contents=[f"{E.WORLD}/**"], name="World (y up)"),
            rr.blueprint.Vertical(
                rr.blueprint.TimeSeriesView(
                    origin="motivation",
                    contents=[f"{E.LP}/**", E.SPLITS],
                    name="Learning progress per (region, bin); splits at 0",
                ),
                rr.blueprint.TimeSeriesView(
                    origin="/",
                    contents=["rewards/**", f"{E.TUTOR}/**", f"{E.TUTOR_CREDITED}/**"],
                    name="Rewards (events) and tutor rewards (sent, credited)",
                ),
                rr.blueprint.TimeSeriesView(origin=E.COMMAND, name="Actions: v, w, gripper"),
                rr.blueprint.TimeSeriesView(origin=E.CHOSEN, name="Chosen region"),
                rr.blueprint.TextLogView(origin=E.LOG, name="Log"),
                row_shares=[3, 2, 2, 1, 2],
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=False,
    )


LIVE_MEMORY = "256MiB"
"""what the live view's gRPC server keeps for viewers that connect late (Rerun's default is
1 GiB): past it the oldest data goes from the server, never from the file."""


class Recorder:
    RECORDED: ClassVar[tuple[type, ...]] = (m.Raw, m.Percept, m.Learning, m.Rewards, m.Motor, m.TutorReward, m.TutorAck)
    """the messages a recorder records (``attach`` subscribes to each, in this order)."""

    def __init__(self, cfg: RunConfig, path: Path, live_port: int | None = None, footer: bool = True) -> None:
        """``live_port``: also serve the stream, live, to viewers on 127.0.0.1:live_port (gRPC);
        the file gets exactly the same data (one stream, two sinks). ``footer``: end the file
        with Rerun's footer, the index of every chunk, which Rerun's writer holds in memory
        until the file closes (~3 KB a step here, the recorder's memory growing without
        bound); a set's segments go without it, and merging them writes one
        (``curiobot.services.recorder.node.finalise``)."""
        self.cfg = cfg
        self.path = path
        self._colours = reward_kinds.colours()
        """each reward kind's colour in the Rewards view (the tutor's credited reward lighter than its sent one)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = rr.RecordingStream("curiobot", recording_id=f"{cfg.scenario.name}-{cfg.condition}-{cfg.seed}")
        if live_port is None:
            self.rec.save(str(path), default_blueprint=blueprint(), write_footer=footer)
        else:
            live = rr.GrpcServerSink("127.0.0.1", live_port, server_memory_limit=LIVE_MEMORY)
            self.rec.set_sinks(rr.FileSink(str(path), write_footer=footer), live, default_blueprint=blueprint())
        self._path: list[tuple[float, float]] = []
        """the newest chunk of the path (from the last point of the chunk before)."""
        self._path_chunk = 0
        self._path_before: list[tuple[float, float]] = []
        """the chunk before the newest (drawn lighter once the newest is done)."""
        self._period = cfg.world.dt * cfg.world.ticks_per_step
        self._buffer = ColumnBuffer(self._period)
        self._raws: list[m.Raw] = []
        """raw readings whose drawing (body, paddles, sonar) waits for the next flush, where it
        is computed for all of them at once (``_draw_raws``): a step's numpy calls one by one
        were most of what the recorder's loop spent."""
        self._flushed_at = 0
        self._last_raw_t = 0
        self._t = -1
        self._goal: tuple[float, float] | None = None
        self._region_count = -1
        self._poses: dict[int, tuple[float, float]] = {}
        self._goal_logged = False
        self._have: dict[int, set[type]] = {}
        self._expected: set[type] = set()
        self._ack_to = None
        self._ack_lock = threading.Lock()
        self._bins = motor_bins(cfg.motivation)
        sc = cfg.scenario
        self._allowed = (sc.translational, sc.rotational, sc.gripper)
        """which motor dimensions the scenario lets the robot use: the cell label names only those."""
        self._bounds = (-1e9, -1e9, 1e9, 1e9)
        """the arena's extent (x0, y0, x1, y1): the cell label stays inside it."""
        self._closed = False
        self._seen: dict[str, set[tuple]] = {}
        self._floor: dict[str, int] = {}
        """per handler: the (step[, sender, id]) keys recorded, and the step at or below which
        everything counts as recorded (``_once``)."""
        self._static_world()

    def _static_world(self) -> None:
        self.rec.log(E.WORLD, rr.Transform3D(scale=Y_UP), static=True)
        arena = load_arena(self.cfg.scenario.world)
        walls = [list(b.corners) + [b.corners[0]] for b in arena.boxes if b.kind != OBSTACLE]
        xs, ys = [x for w in walls for x, _ in w], [y for w in walls for _, y in w]
        if xs:
            self._bounds = (min(xs), min(ys), max(xs), max(ys))
        self.rec.log(E.WALLS, rr.LineStrips2D(walls, colors=[90, 90, 90]), static=True)
        obstacles = [b for b in arena.boxes if b.kind == OBSTACLE]
        self.rec.log(
            E.OBSTACLES,
            rr.LineStrips2D(
                [list(b.corners) + [b.corners[0]] for b in obstacles],
                labels=[b.name for b in obstacles],
                colors=[40, 160, 60],
            ),
            static=True,
        )
        c = self.cfg
        self.rec.log(
            E.RUN, rr.TextDocument(f"scenario {c.scenario.name}, condition {c.condition}, seed {c.seed}"), static=True
        )
        # named series, and sparse events as points rather than lines joining them
        self.rec.log(E.COMMAND, rr.SeriesLines(names=["v (m/s)", "w (rad/s)", "gripper close"]), static=True)
        self.rec.log(E.CHOSEN, rr.SeriesLines(names=["chosen region"]), static=True)
        self.rec.log(
            E.TUTOR,
            rr.SeriesPoints(names=["tutor reward (sent)"], colors=[[230, 150, 30]], marker_sizes=[4.0]),
            static=True,
        )
        self.rec.log(
            E.TUTOR_CREDITED,
            rr.SeriesPoints(
                names=["tutor reward (credited)"], colors=[[250, 190, 60]], markers=["diamond"], marker_sizes=[5.0]
            ),
            static=True,
        )
        self.rec.log(
            E.COLLISION, rr.SeriesPoints(names=["collision"], colors=[[200, 40, 40]], marker_sizes=[3.0]), static=True
        )
        self.rec.log(
            E.SPLITS,
            rr.SeriesPoints(names=["split"], colors=[[120, 120, 120]], markers=["cross"], marker_sizes=[6.0]),
            static=True,
        )
        self.rec.log(E.BODY, rr.LineStrips2D.from_fields(colors=[[230, 150, 30]], radii=[0.02]), static=True)
        self.rec.log(E.PADDLES, rr.LineStrips2D.from_fields(colors=[[200, 60, 60]], radii=[0.025]), static=True)
        self.rec.log(E.CELL, rr.Points2D.from_fields(radii=[0.01], colors=[[230, 150, 30]]), static=True)
        self._styled: set[str] = set()

    def attach(self, bus, acks: frozenset[type] | None = None) -> None:  # noqa: ANN001 (any Bus)
        """``acks``: what every step publishes (the registry's ``step_messages``): publish
        ``recorded(t)`` once each of them is in for step t (a lock-step world waits for it)."""
        handlers = (
            self.on_raw,
            self.on_percept,
            self.on_learning,
            self.on_rewards,
            self.on_motor,
            self.on_tutor,
            self.on_ack,
        )
        for cls, fn in zip(self.RECORDED, handlers, strict=True):
            bus.subscribe(cls, self._once(fn))
        if acks:
            self._ack_to = bus
            self._expected = set(acks)
            for step_cls in self._expected:
                bus.on_arrival(step_cls, self._arrived)

    def _arrived(self, msg) -> None:  # noqa: ANN001 (a step message)
        """Count one of step t's messages as it arrives, journalled (a repeat too: the world
        may be waiting for a lost ``recorded(t)``); once all are in, say so. On zenoh's
        threads: the step is safe once journalled, so the loop need not wait for the
        recording itself (a batch of rerun conversions would stall it)."""
        with self._ack_lock:
            have = self._have.setdefault(msg.t, set())
            have.add(type(msg))
            if self._expected <= have and self._ack_to is not None:
                self._ack_to.publish(m.Recorded(msg.t))
                for old in [k for k in self._have if k < msg.t - 64]:
                    del self._have[old]

    def _once(self, fn):  # noqa: ANN001, ANN202 (a handler)
        """Record one message per (type, step) — per (user, sender, id) for tutor rewards: a repeated
        answer (a re-published step, a journal replayed after a restart, a forged copy of an
        old step) is not recorded twice. Pruned far behind the newest step; part of the
        recorder's checkpoint."""
        name = fn.__name__
        self._seen.setdefault(name, set())
        self._floor.setdefault(name, -(2**63))  # nothing pruned yet (a tutor's reward may carry step -1)

        def handle(msg) -> None:  # noqa: ANN001
            tutor = isinstance(msg, m.TutorReward | m.TutorAck)
            key = (msg.t, msg.user, msg.sender, msg.id) if tutor else (msg.t,)
            seen = self._seen[name]  # looked up each time: a checkpoint's restore replaces it
            if key in seen or msg.t <= self._floor[name]:
                return
            seen.add(key)
            if len(seen) > 512:
                floor = self._floor[name] = sorted(k[0] for k in seen)[-256]
                seen.difference_update([k for k in seen if k[0] <= floor])
            fn(msg)

        return handle

    STATE = (
        "_path",
        "_path_chunk",
        "_path_before",
        "_flushed_at",
        "_last_raw_t",
        "_goal",
        "_region_count",
        "_poses",
        "_goal_logged",
        "_seen",
        "_floor",
    )
    """what a checkpoint of the recorder holds (``checkpoint_state``): what it has recorded so
    far, not the recording (the segment file, flushed first) nor what its config decides."""

    def checkpoint_state(self) -> dict[str, Any]:
        """The recorder's state after sending everything it buffered (``curiobot.shared.checkpoint``)."""
        return {name: getattr(self, name) for name in self.STATE}

    def restore_state(self, state: dict[str, Any]) -> None:
        """Continue from a checkpoint's state, into this recorder's own (new) segment."""
        for name in self.STATE:
            setattr(self, name, state[name])

    def _at(self, t: int) -> None:
        """Set the time for a direct ``rr.log`` (text logs, the path strip)."""
        if t == self._t:
            return
        self._t = t
        self.rec.set_time("step", sequence=t)
        self.rec.set_time("sim_time", duration=t * self._period)

    def _add(self, entity: str, kind: str, t: int, payload) -> None:
        self._buffer.add(entity, kind, t, payload)

    def on_raw(self, raw: m.Raw) -> None:
        t = self._last_raw_t = raw.t
        x, y, _ = raw.pose
        self._poses[t] = (x, y)
        self._poses.pop(t - 64, None)  # the cell label of step t arrives soon after raw(t)
        if raw.goal != self._goal:
            self._goal = (raw.goal[0], raw.goal[1])
            self._at(t)
            self.rec.log(
                E.GOAL, rr.Points2D([self._goal], labels=["goal object"], radii=[0.08], colors=[[220, 40, 40]])
            )
        self._raws.append(raw)
        self._path.append((x, y))
        if t - self._flushed_at >= FLUSH_EVERY:
            self.flush()

    def _draw_raws(self) -> None:
        """The robot of every raw reading since the last flush, at once: its position and
        heading, its body, its paddles (closing towards the axis), its sonar beams, the
        fiducial it sees."""
        raws, self._raws = self._raws, []
        if not raws:
            return
        steps = [r.t for r in raws]
        pose = np.array([r.pose for r in raws])
        x, y, h = (pose[:, i, None] for i in range(3))  # (n, 1) each, against a shape's k points
        c, s = np.cos(h), np.sin(h)

        def placed(lx: np.ndarray, ly: np.ndarray) -> np.ndarray:
            """Points in the robot frame (n, k), in the world frame as (n, k, 2)."""
            return np.stack([x + lx * c - ly * s, y + lx * s + ly * c], axis=-1)

        def segments(start: np.ndarray, end: np.ndarray) -> np.ndarray:
            return np.stack([start, end], axis=2)  # (n, k, 2 ends, 2)

        self._buffer.extend(E.ROBOT, "points", steps, pose[:, :2])
        self._buffer.extend(E.HEADING, "arrows", steps, np.stack([pose[:, :2], 0.3 * np.c_[c, s]], axis=1))
        body = placed(BODY_OUTLINE[None, :, 0], BODY_OUTLINE[None, :, 1])
        self._buffer.extend(E.BODY, "strips", steps, segments(body, np.roll(body, -1, axis=1)))
        gap = PADDLE_GAP * (1.0 - 0.8 * np.array([[r.gripper] for r in raws]))
        front = [placed(np.full_like(gap, tip), np.c_[gap, -gap]) for tip in (FRONT_X, GRIPPER_TIP_X)]
        self._buffer.extend(E.PADDLES, "strips", steps, segments(*front))
        origin = placed(SONAR_XY[None, :, 0], SONAR_XY[None, :, 1])
        reach = np.array([r.sonar for r in raws])
        angle = SONAR_ANGLE + h
        end = origin + np.stack([reach * np.cos(angle), reach * np.sin(angle)], axis=-1)
        self._buffer.extend(E.SONAR, "strips", steps, segments(origin, end))
        seen = [(i, r.fiducials[0]) for i, r in enumerate(raws) if r.fiducials]
        if seen:
            at = np.array([i for i, _ in seen])
            fx, fy = np.array([f.x for _, f in seen]), np.array([f.y for _, f in seen])
            xs, ys, cs, ss = x[at, 0], y[at, 0], c[at, 0], s[at, 0]
            where = np.c_[xs + fx * cs - fy * ss, ys + fx * ss + fy * cs]
            self._buffer.extend(E.FIDUCIAL, "points", [steps[i] for i in at], where)

    def sync(self, timeout: float = 10.0) -> int:
        """Send everything buffered and wait until the segment file holds it (a checkpoint's
        precondition); returns the segment's length in bytes. RuntimeError if rerun's writer
        did not get there within ``timeout`` seconds."""
        self.flush()
        self.rec.flush(timeout_sec=timeout)
        return self.path.stat().st_size

    def send_pending(self) -> None:
        """``flush`` if anything is buffered (the node calls it on a timer, for live viewers)."""
        if (self._buffer.rows or self._raws) and not self._closed:
            self.flush()

    def flush(self) -> None:
        """Send the buffered columns and the newest chunk of the path (at the last step).

        The path is drawn as one strip per ``PATH_CHUNK`` steps, each its own entity, so the
        view at step t shows every chunk logged by then: the newest dark, the one before it
        lighter, older ones lightest (each chunk is drawn again at most twice, when it ages)."""
        self._draw_raws()
        self._buffer.flush(self.rec)
        self._flushed_at = self._last_raw_t
        if len(self._path) > 1 or (self._path and self._path_chunk == 0):
            self._at(self._last_raw_t)
            done = len(self._path) > PATH_CHUNK
            self._draw_chunk(self._path_chunk, self._path, PATH_LAST if done else PATH_NEW)
            if done:  # the next chunk starts where this one ends
                if self._path_before:
                    self._draw_chunk(self._path_chunk - 1, self._path_before, PATH_OLD)
                self._path_before, self._path = self._path, self._path[-1:]
                self._path_chunk += 1

    def _draw_chunk(self, k: int, points: list[tuple[float, float]], colour: np.ndarray) -> None:
        self.rec.log(f"{E.PATH}/{k}", rr.LineStrips2D([points], colors=[colour], radii=[0.015]))

    def on_percept(self, p: m.Percept) -> None:
        self._add(E.SENSORS, "scalars", p.t, p.s)
        if p.collision:
            self._add(E.COLLISION, "scalars", p.t, (1.0,))
        if p.goal_reached and not self._goal_logged:
            self._goal_logged = True
            self._at(p.t)
            self.rec.log(E.LOG, rr.TextLog(f"{E.GOAL_PREFIX} at step {p.t}", level="INFO"))

    def on_learning(self, msg: m.Learning) -> None:
        if msg.region_count != self._region_count:
            self._region_count = msg.region_count
            self._add(E.REGION_COUNT, "scalars", msg.t, (float(msg.region_count),))
        if msg.region < 0:
            return
        self._add(f"{E.LP}/{msg.region}/{msg.bin}", "scalars", msg.t, (msg.lp,))
        self._add(f"{E.ERROR}/{msg.region}/{msg.bin}", "scalars", msg.t, (msg.mean_error,))
        pose = self._poses.get(msg.t)
        if pose is not None and 0 <= msg.bin < self._bins.count:
            label = f"region {msg.region} · {self._bins.name(msg.bin, self._allowed)} · LP {msg.lp:+.3f}"
            self._add(E.CELL, "labelled", msg.t, (*label_at(pose, self._goal, self._bounds, label), label))
        if msg.split is not None:
            sp = msg.split
            self._add(E.SPLITS, "scalars", msg.t, (0.0,))
            self._at(msg.t)
            self.rec.log(
                E.LOG,
                rr.TextLog(
                    f"{E.SPLIT_PREFIX} region {sp.parent} on {_dim_name(sp.dim)} at {sp.value:.3f} -> {sp.low}, {sp.high}",
                    level="INFO",
                ),
            )

    def on_rewards(self, msg: m.Rewards) -> None:
        for ev in msg.events:
            entity = f"{E.REWARD_EVENTS}/{ev.kind}"
            if entity not in self._styled:
                self._styled.add(entity)
                colour = self._colours.get(ev.kind, (150, 150, 150))
                self.rec.log(entity, rr.SeriesPoints(names=[ev.kind], colors=[colour], marker_sizes=[3.0]), static=True)
            self._add(entity, "scalars", msg.t, (ev.value,))

    def on_motor(self, msg: m.Motor) -> None:
        close = 1.0 if msg.gripper == "close" else 0.0
        self._add(E.COMMAND, "scalars", msg.t, (msg.translational, msg.rotational, close))
        self._add(E.CHOSEN, "scalars", msg.t, (float(msg.region),))

    def on_tutor(self, msg: m.TutorReward) -> None:
        t = max(msg.t, 0)
        self._add(E.TUTOR, "scalars", t, (msg.value if math.isfinite(msg.value) else 0.0,))
        note = f" ({msg.note})" if msg.note else ""
        self._at(t)
        self.rec.log(E.LOG, rr.TextLog(f"tutor {_who(msg)}: {msg.value:+g}{note}", level="INFO"))

    def on_ack(self, ack: m.TutorAck) -> None:
        """The hub's word on a tutor reward: credited (a point at the step its credit went to)
        or refused (a log line with the reason). ``curiobot report`` counts these."""
        if ack.accepted:
            self._add(E.TUTOR_CREDITED, "scalars", max(ack.about, 0), (ack.value,))
            return
        self._at(max(ack.t, 0))
        self.rec.log(E.LOG, rr.TextLog(f"{E.REFUSED_PREFIX} {_who(ack)} #{ack.id}: {ack.reason}", level="WARN"))

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.flush()
        try:
            self.rec.flush()
        except RuntimeError as exc:  # rerun's file writer died (a full or read-only disk): what it wrote stays
            log.error("recorder: the recording could not be written to its end: %s", exc)
        self.rec.disconnect()


LABEL_OFFSET = 0.45
"""m between the robot and its cell label."""
LABEL_CHAR = 0.085
"""m of arena a label's character takes in the default view (the arena filling the 2D view):
used to keep the label's text inside the walls."""


def label_at(
    robot: tuple[float, float], goal: tuple[float, float] | None, bounds: tuple[float, float, float, float], text: str
) -> tuple[float, float]:
    """Where the cell label goes: beside the robot, on the side away from the goal object when
    it is near (so the two labels do not cover each other), its text kept inside the arena."""
    x, y = robot
    dy = LABEL_OFFSET
    if goal is not None and math.hypot(goal[0] - x, goal[1] - y) < 3 * LABEL_OFFSET:
        dy = LABEL_OFFSET if y >= goal[1] else -LABEL_OFFSET
    half = 0.5 * LABEL_CHAR * len(text)
    x0, y0, x1, y1 = bounds
    lx = min(max(x, x0 + half), x1 - half) if x1 - x0 > 2 * half else 0.5 * (x0 + x1)
    ly = min(max(y + dy, y0 + 0.2), y1 - 0.2)
    return lx, ly


def _dim_name(dim: int) -> str:
    names = SENSOR_NAMES + ("translational", "rotational", "gripper")
    return names[dim] if 0 <= dim < len(names) else str(dim)


def _who(msg: m.TutorReward | m.TutorAck) -> str:
    """A reward's sender as the log shows it: with the user the router let send it, unless
    that is the scripted tutor's (a person's reward named "scripted" shows as "scripted (person)")."""
    return msg.sender if msg.user == m.TUTOR_USER else f"{msg.sender} ({msg.user})"
