"""How well a run's learnt model predicts the world: the paper's claim is memory-based active
learning of sensorimotor concepts, and R-IAC judges curiosity as active learning of a forward
model, by the error of the learnt model on a test set that neither learner chose.

The test set of a scenario: ``TEST_SIZE`` transitions {SM, S'} spread over the whole floor —
the robot placed uniformly at random where the world can hold it, facing any way, given a
uniform command within what the scenario lets it do, one learning step simulated — drawn
from a fixed seed, so every run of a scenario, of any condition, is judged on the same set.
``model_error`` is the mean squared distance between S' and the learner's prediction of it
at the end of the run (``Learner.predict``: learning nothing).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from curiobot.env import command_of
from curiobot.registry import build
from curiobot.services.motivation.learner import Learner
from curiobot.services.world.core import WorldCore
from curiobot.shared.config import ConfigError, RunConfig
from curiobot.shared.layout import normalise_motor
from curiobot.shared.worlds import floor_bounds, load_arena, placement_error

TEST_SEED = 20_251_219
"""the seed of every scenario's test set (no run uses it)."""
TEST_SIZE = 400
"""transitions in a test set."""

_cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def test_set(cfg: RunConfig) -> tuple[np.ndarray, np.ndarray]:
    """The scenario's test set as (SM, S') arrays, ``TEST_SIZE`` rows each (cached per world
    and scenario)."""
    key = repr((cfg.world, cfg.scenario))
    if key in _cache:
        return _cache[key]
    rng = np.random.default_rng(TEST_SEED)
    arena = load_arena(cfg.scenario.world)
    lo, hi = floor_bounds(arena)
    if not all(math.isfinite(v) for v in (*lo, *hi)):
        raise ConfigError(f"world {arena.name} has no walls or rooms: no floor to spread a test set over")
    sc, w = cfg.scenario, cfg.world
    sms: list[tuple[float, ...]] = []
    targets: list[tuple[float, ...]] = []
    while len(sms) < TEST_SIZE:
        pose = (float(rng.uniform(lo[0], hi[0])), float(rng.uniform(lo[1], hi[1])), float(rng.uniform(-180, 180)))
        if placement_error(arena, pose, sc.goal) is not None:
            continue
        world = WorldCore(w, dataclasses.replace(sc, robot=pose), int(rng.integers(2**31)), arena=arena)
        fusion = build("fusion", cfg).core
        [before] = fusion.on_raw(world.sense())
        v, rot, gripper = command_of(rng.random(3), sc, w)
        [after] = fusion.on_raw(world.step(v, rot, gripper))
        sms.append((*before.s, *normalise_motor(v, rot, gripper, w.max_translational, w.max_rotational)))
        targets.append(after.s)
    out = np.array(sms), np.array(targets)
    _cache[key] = out
    return out


def model_error(learner: Learner, cfg: RunConfig) -> float:
    """The mean squared prediction error of ``learner`` over the scenario's test set."""
    sms, targets = test_set(cfg)
    errors = [float(np.sum((learner.predict(sm) - s) ** 2)) for sm, s in zip(sms, targets)]
    mean = sum(errors) / len(errors)
    return round(mean, 8) if math.isfinite(mean) else mean
