"""How well a run's learnt model predicts the world: the paper's claim is memory-based active
learning of sensorimotor concepts, and R-IAC judges curiosity as active learning of a forward
model, by the error of the learnt model on a test set that neither learner chose.

**The test set** of a scenario (version ``TEST_VERSION``): transitions {SM(t), S(t+1)} in
strata that cover the world, ``PER_STRATUM`` each — the open floor of each room, the doorway
between rooms, a wall (a contact, or a sonar closer than ``NEAR_WALL``), the object seen, the
object between the paddles, and a grip. It is drawn from one seed no run uses
(``TEST_SEED``), by a fixed procedure, so it is the same bytes on every machine:

1. propose a start, in turn: a uniform pose on the floor facing any way; a pose at 0.3-2 m
   from the object, facing it within 30°; the object between the paddles (0.37 m ahead,
   within 5°); a pose within ``DOORWAY`` of an edge where two rooms touch, facing any way;
2. where the world can hold it, place the robot there and drive 0-4 steps with a command of
   the proposal (uniform within what the scenario allows; between the paddles: half the
   time standing still and closing the gripper), so the gripper and speeds are in any state,
   then one step more:
   the transition is that step's S(t), its command M(t) and S(t+1);
3. file it under the first stratum it belongs to (grip, between the paddles, object seen,
   doorway, wall, the open floor of its room), until every stratum holds ``PER_STRATUM``; a
   stratum the world cannot fill in ``MAX_PROPOSALS`` proposals keeps what it got (a world
   of one room has no doorway, a scenario without the gripper no grip).

``curiobot model-set [--scenario S]`` prints each stratum's count and the set's digest;
``tests/test_experiment.py`` pins the digest, so a change of the world or the procedure
shows.

**The model's error** is the mean squared distance between S(t+1) and the learner's
prediction of it (``Learner.predict``: learning nothing), over the set. An experiment reports
it at the end of each run (``model_error``) and at ``MODEL_STEPS`` (``model_error_<step>``): a
run that ended before a step (at the goal) is judged there as it ended; a step beyond the
scenario's step limit is left empty.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import math
from collections.abc import Callable

import numpy as np

from curiobot.commands.flags import deploy_arg
from curiobot.env import command_of
from curiobot.registry import build
from curiobot.services.motivation.learner import Learner
from curiobot.services.world.core import WorldCore
from curiobot.shared import messages as m
from curiobot.shared.bus import LocalBus
from curiobot.shared.config import ConfigError, RunConfig
from curiobot.shared.layout import INDEX, normalise_motor
from curiobot.shared.loading import load_run_config
from curiobot.shared.node import Service
from curiobot.shared.worlds import Arena, floor_bounds, load_arena, placement_error

TEST_VERSION = 2
"""1: 400 uniform poses and commands (until 2026-12-20); 2: the strata above."""
TEST_SEED = 20_251_219
"""the seed of every scenario's test set (no run uses it)."""
PER_STRATUM = 60
MAX_PROPOSALS = 20_000
NEAR_WALL = 0.4
"""m: a sonar this close puts a transition in the wall stratum."""
DOORWAY = 0.4
"""m: a pose this close to the edge between two rooms (on both sides of it) is in the doorway."""
GRIP_DISTANCE = 0.37
"""m from the robot's centre to an object between its paddles (the gripping scenario's start)."""
MODEL_STEPS = (1000, 2500, 5000, 10_000)
"""the steps at which an experiment judges each run's model (``model_error_<step>``)."""

Pose = tuple[float, float, float]
BEAM = INDEX["gripper_beam"]


@dataclasses.dataclass(frozen=True)
class TestSet:
    sm: np.ndarray
    """(n, SM_DIM): the exemplars' SM(t)."""
    s: np.ndarray
    """(n, SENSOR_DIM): the S(t+1) to predict."""
    strata: tuple[str, ...]
    """each row's stratum."""

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for name in self.strata:
            out[name] = out.get(name, 0) + 1
        return out

    def digest(self) -> str:
        """sha256 of the set's bytes (float64, little-endian) and strata."""
        h = hashlib.sha256()
        h.update(self.sm.astype("<f8").tobytes())
        h.update(self.s.astype("<f8").tobytes())
        h.update("\n".join(self.strata).encode())
        return h.hexdigest()


_cache: dict[str, TestSet] = {}


def strata_of(arena: Arena, gripper: bool = True) -> tuple[str, ...]:
    """The strata of a world's set, in the order a transition is filed (a grip only where the
    scenario lets the robot use its gripper, a doorway only between rooms)."""
    rooms = tuple(f"open {r.name}" for r in arena.rooms) or ("open",)
    doorway = ("doorway",) if len(arena.rooms) > 1 else ()
    grip = ("grip",) if gripper else ()
    return (*grip, "between the paddles", "object seen", *doorway, "wall", *rooms)


def _stratum(arena: Arena, pose: Pose, before: m.Percept, after: m.Percept, raw: m.Raw) -> str:
    if after.grip:
        return "grip"
    if before.s[BEAM] >= 0.5:  # a gripper beam broken: the object between the paddles
        return "between the paddles"
    if before.fiducial_seen:
        return "object seen"
    x, y = pose[0], pose[1]
    for dx, dy in ((DOORWAY, 0.0), (0.0, DOORWAY)):
        a, b = arena.room_of(x - dx, y - dy), arena.room_of(x + dx, y + dy)
        if a is not None and b is not None and a != b:
            return "doorway"
    if after.collision or min(raw.sonar) < NEAR_WALL:
        return "wall"
    room = arena.room_of(x, y)
    return f"open {room.name}" if room is not None else "open"


def _proposals(rng: np.random.Generator, arena: Arena, goal: tuple[float, float]) -> Callable[[int], tuple[Pose, bool]]:
    """The i-th proposal: a start pose and whether its commands close the gripper half the time."""
    lo, hi = floor_bounds(arena)
    gx, gy = goal
    edges = _shared_edges(arena)

    def propose(i: int) -> tuple[Pose, bool]:
        kind = i % 4 if edges else i % 3
        if kind == 3:  # across an edge between two rooms (a doorway, where the wall lets one through)
            (x0, y0), (x1, y1) = edges[int(rng.integers(len(edges)))]
            u, off = float(rng.random()), float(rng.uniform(-DOORWAY, DOORWAY))
            x, y = x0 + u * (x1 - x0), y0 + u * (y1 - y0)
            x, y = (x + off, y) if x0 == x1 else (x, y + off)
            return (x, y, float(rng.uniform(-180, 180))), False
        if kind == 0:  # anywhere on the floor, facing any way
            return (
                float(rng.uniform(lo[0], hi[0])),
                float(rng.uniform(lo[1], hi[1])),
                float(rng.uniform(-180, 180)),
            ), False
        if kind == 1:  # near the object, facing it within 30°
            d, a = float(rng.uniform(0.3, 2.0)), float(rng.uniform(-math.pi, math.pi))
            x, y = gx + d * math.cos(a), gy + d * math.sin(a)
            return (x, y, math.degrees(a + math.pi) + float(rng.uniform(-30, 30))), False
        a = float(rng.uniform(-math.pi, math.pi))  # the object between the paddles
        x, y = gx + GRIP_DISTANCE * math.cos(a), gy + GRIP_DISTANCE * math.sin(a)
        return (x, y, math.degrees(a + math.pi) + float(rng.uniform(-5, 5))), True

    return propose


def _shared_edges(arena: Arena) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The segments where two rooms' boxes touch (vertical or horizontal), ends in order."""
    out = []
    rooms = arena.rooms
    for i, a in enumerate(rooms):
        for b in rooms[i + 1 :]:
            for (ax, bx), (lo_y, hi_y) in (
                ((a.max[0], b.min[0]), (max(a.min[1], b.min[1]), min(a.max[1], b.max[1]))),
                ((a.min[0], b.max[0]), (max(a.min[1], b.min[1]), min(a.max[1], b.max[1]))),
            ):
                if ax == bx and lo_y < hi_y:
                    out.append(((ax, lo_y), (ax, hi_y)))
            for (ay, by), (lo_x, hi_x) in (
                ((a.max[1], b.min[1]), (max(a.min[0], b.min[0]), min(a.max[0], b.max[0]))),
                ((a.min[1], b.max[1]), (max(a.min[0], b.min[0]), min(a.max[0], b.max[0]))),
            ):
                if ay == by and lo_x < hi_x:
                    out.append(((lo_x, ay), (hi_x, ay)))
    return out


def test_set(cfg: RunConfig) -> TestSet:
    """The scenario's test set (see the module; cached per world and scenario)."""
    key = repr((cfg.world, cfg.scenario))
    if key in _cache:
        return _cache[key]
    rng = np.random.default_rng(TEST_SEED)
    arena = load_arena(cfg.scenario.world)
    lo, hi = floor_bounds(arena)
    if not all(math.isfinite(v) for v in (*lo, *hi)):
        raise ConfigError(f"world {arena.name} has no walls or rooms: no floor to spread a test set over")
    sc, w = cfg.scenario, cfg.world
    names = strata_of(arena, sc.gripper)
    rows: dict[str, list[tuple[tuple[float, ...], tuple[float, ...]]]] = {name: [] for name in names}
    propose = _proposals(rng, arena, sc.goal)

    def command(grip: bool) -> tuple[float, float, str]:
        u = rng.random(3)
        if grip and rng.random() < 0.5:
            u[:] = 0.5, 0.5, 1.0  # still, closing the gripper
        return command_of(u, sc, w)

    for i in range(MAX_PROPOSALS):
        if all(len(r) >= PER_STRATUM for r in rows.values()):
            break
        pose, grip = propose(i)
        warmup = int(rng.integers(0, 5))
        if placement_error(arena, pose, sc.goal) is not None:
            continue
        world = WorldCore(w, dataclasses.replace(sc, robot=pose), int(rng.integers(2**31)), arena=arena)
        fusion = build("fusion", cfg).core
        [before] = fusion.on_raw(world.sense())
        for _ in range(warmup):
            [before] = fusion.on_raw(world.step(*command(grip)))
        x, y = world.x, world.y
        v, rot, gripper = command(grip)
        raw = world.step(v, rot, gripper)
        [after] = fusion.on_raw(raw)
        stratum = _stratum(arena, (x, y, 0.0), before, after, raw)
        if len(rows[stratum]) < PER_STRATUM:
            sm = (*before.s, *normalise_motor(v, rot, gripper, w.max_translational, w.max_rotational))
            rows[stratum].append((sm, after.s))
    kept = [(name, sm, s) for name in names for sm, s in rows[name]]
    out = TestSet(np.array([k[1] for k in kept]), np.array([k[2] for k in kept]), tuple(k[0] for k in kept))
    _cache[key] = out
    return out


def model_error(learner: Learner, cfg: RunConfig) -> float:
    """The mean squared prediction error of ``learner`` over the scenario's test set."""
    ts = test_set(cfg)
    errors = [float(np.sum((learner.predict(sm) - s) ** 2)) for sm, s in zip(ts.sm, ts.s)]
    mean = sum(errors) / len(errors)
    return round(mean, 8) if math.isfinite(mean) else mean


class ModelProbe:
    """Judges a run's learner on the test set as the run reaches each of ``MODEL_STEPS``
    (``runner.run``'s probes: it reads the motivation core's learner)."""

    def __init__(self, cfg: RunConfig) -> None:
        self.cfg = cfg
        self.errors: dict[int, float] = {}
        self._learner: Learner | None = None

    def attach(self, bus: LocalBus, services: dict[str, Service]) -> None:
        core = next((s.core for s in services.values() if isinstance(getattr(s.core, "learner", None), Learner)), None)
        if core is None:
            return  # no learner in this run (none to judge)
        self._learner = core.learner
        bus.subscribe(m.Learning, self._on_learning)

    def _on_learning(self, msg: m.Learning) -> None:
        if msg.t in MODEL_STEPS and self._learner is not None:
            self.errors[msg.t] = model_error(self._learner, self.cfg)

    def columns(self, final: float | None) -> dict[str, float | None]:
        """``model_error_<step>`` of every step in ``MODEL_STEPS``: as measured, else (the run
        ended first) ``final``, empty beyond the scenario's step limit."""
        limit = self.cfg.scenario.step_limit
        return {f"model_error_{k}": self.errors.get(k, final) if k <= limit else None for k in MODEL_STEPS}


def cmd_model_set(args: argparse.Namespace) -> int:
    cfg = load_run_config(scenario=args.scenario)
    ts = test_set(cfg)
    print(f"test set v{TEST_VERSION} of {args.scenario}: {len(ts.strata)} transitions, sha256 {ts.digest()}")
    for name, n in ts.counts().items():
        print(f"  {name:<22} {n}")
    if args.out:
        np.savez(args.out, sm=ts.sm, s=ts.s, strata=np.array(ts.strata))
        print(f"wrote {args.out}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("model-set", help="the test set a run's learnt model is judged on: its strata and digest")
    p.add_argument("--scenario", type=deploy_arg("scenarios"), default="full", help="whose set: a scenario (full)")
    p.add_argument("--out", default=None, metavar="FILE.npz", help="also write it (sm, s, strata)")
    p.set_defaults(func=cmd_model_set)
