"""A synthetic test of curiosity: does the learner prefer the learnable over noise and the mastered?

Three activities, chosen through the motor: the first motor value v in [0, 1/3) is
pure noise (the outcome is uniform, unlearnable), [1/3, 2/3) is already mastered (the
outcome is constant), [2/3, 1] is a smooth map of the context that a kNN expert needs
hundreds of samples to learn. Each step the context x ~ U[0, 1]² is drawn, a greedy
chooser runs the robot's own eq. 3 (``select_exact`` over the learner's (leaf, bin)
values, bins = the three activities) and the learner observes the outcome — the same
pieces as on the robot, without the robot.

``run`` reports the share of choices of each activity after a warm-up and the test
error of the learnable map at the end; ``compare`` sets curiosity (a given LP measure)
against a uniform-random chooser with the same number of samples. ``curiobot bench
curiosity`` prints both for the paper's signed LP, the robust LP and the trend LP, for
the signed and trend LP measured on leave-one-out errors (``[motivation.errors] kind = "loo"``),
with held histories, and with an expert per (leaf, bin) (``[motivation] expert = "cell"``).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np

from curiobot.experiment.stats import bootstrap_ci
from curiobot.services.action.conditions import RewardSum
from curiobot.services.action.mirror import RegionMirror
from curiobot.services.action.select import MotorSpace, select_exact
from curiobot.services.motivation.learner import Learner
from curiobot.shared.bins import MotorBins
from curiobot.shared.config import MotivationConfig, RewardsConfig
from curiobot.shared.loading import configured
from curiobot.shared.messages import Learning

ACTIVITIES = ("noise", "mastered", "learnable")
BINS = MotorBins(translational=3, rotational=1, gripper=False, offset=2)
"""SM = [x1, x2, v, w, gripper]: the activity is the third of v."""
MOTOR = MotorSpace(translational=True, rotational=False, gripper=False)


def outcome(activity: int, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    if activity == 0:
        return rng.uniform(0.0, 1.0, 2)
    if activity == 1:
        return np.array([0.5, 0.5])
    return 0.5 + 0.4 * np.array([np.sin(2 * np.pi * x[0]) * np.cos(np.pi * x[1]), np.cos(3 * x[0] + 2 * x[1])])


@dataclass(frozen=True)
class Result:
    shares: tuple[float, float, float]
    """choices of noise, mastered, learnable after the warm-up."""
    learnable_samples: int
    test_error: float
    """mean squared error of the learner on the learnable map at the end."""


def run(
    cfg: MotivationConfig,
    steps: int = 3000,
    seed: int = 0,
    warmup: int = 500,
    chooser: str = "curious",
    rewards: RewardsConfig | None = None,
) -> Result:
    """One run of the three-activity test; ``chooser`` is 'curious' (greedy eq. 3) or 'random';
    ``rewards`` weighs the values as on the robot (its ``revisit`` bonus; default: none)."""
    rng = np.random.default_rng(seed)
    learner = Learner(5, 2, cfg, seed=seed, bins=BINS)
    mirror = RegionMirror(sm_dim=5, bins=BINS, prior=learner.progress.prior)
    valuation = RewardSum("intrinsic", (), rewards or RewardsConfig())
    counts = np.zeros(3, int)
    learnable = 0
    for t in range(steps):
        x = rng.uniform(0.0, 1.0, 2)
        if chooser == "random":
            action = MOTOR.sample(rng)
        else:
            choice = select_exact(mirror, x, t, valuation, MOTOR, rng)
            action = choice.action if choice is not None else MOTOR.sample(rng)
        activity = min(int(action[0] * 3), 2)
        if t >= warmup:
            counts[activity] += 1
        learnable += activity == 2
        obs = learner.observe(np.concatenate([x, action]), outcome(activity, x, rng))
        mirror.on_learning(
            Learning(
                t=t,
                region=obs.region,
                error=obs.error,
                mean_error=obs.mean_error,
                lp=obs.lp,
                region_count=learner.region_count,
                split=obs.split,
                bin=obs.bin,
                seen=obs.seen,
            )
        )
    test = np.random.default_rng(10_000 + seed)
    errors = []
    for _ in range(300):
        x, v = test.uniform(0.0, 1.0, 2), test.uniform(2 / 3, 1.0)
        guess = learner.predict(np.array([*x, v, 0.5, 0.5]))
        errors.append(float(np.sum((guess - outcome(2, x, test)) ** 2)))
    total = max(1, counts.sum())
    return Result(tuple(float(c / total) for c in counts), learnable, float(np.mean(errors)))  # type: ignore[arg-type]


def compare(cfg: MotivationConfig, seeds: range, steps: int = 3000, rewards: RewardsConfig | None = None) -> dict:
    """Curiosity under ``cfg`` (and ``rewards``' revisit bonus) against a uniform-random chooser
    on the same seeds: mean shares, learnable samples, and the test error — mean, median, the
    seeds where curiosity's is lower, and the median paired difference with its 95% interval
    (a bootstrap over seeds)."""
    curious = [run(cfg, steps, s, rewards=rewards) for s in seeds]
    random = [run(cfg, steps, s, chooser="random") for s in seeds]
    out: dict = {}
    for i, name in enumerate(ACTIVITIES):
        out[f"share_{name}"] = round(float(np.mean([r.shares[i] for r in curious])), 3)
    out["learnable_samples"] = round(float(np.mean([r.learnable_samples for r in curious])), 1)
    out["random_learnable_samples"] = round(float(np.mean([r.learnable_samples for r in random])), 1)
    mine, theirs = np.array([r.test_error for r in curious]), np.array([r.test_error for r in random])
    out["test_error_mean"] = round(float(mine.mean()), 5)
    out["random_test_error_mean"] = round(float(theirs.mean()), 5)
    out["test_error_median"] = round(float(np.median(mine)), 5)
    out["random_test_error_median"] = round(float(np.median(theirs)), 5)
    out["test_error_lower_in"] = f"{int((mine < theirs).sum())}/{len(mine)}"
    low, high = bootstrap_ci(mine - theirs)
    out["test_error_median_difference"] = f"{np.median(mine - theirs):+.5f} [{low:+.5f}, {high:+.5f}]"
    return out


def bench_curiosity(args: argparse.Namespace) -> dict:
    """``curiobot bench curiosity``: the three-activity test for each measure of progress, on
    seeds 0-19 (the measures' settings were chosen on seeds 100-109)."""
    steps = args.steps or 3000
    base = MotivationConfig(split_threshold=100)
    out: dict = {}
    # (progress, errors, split_histories, expert): the three measures on arrival errors as
    # they were chosen (IAC's copied histories), two on leave-one-out errors, signed and trend
    # LP with held histories (the default since), and trend and signed LP with an expert per
    # (leaf, bin) (expert = "cell", chosen on seeds 100-119), and trend LP with held histories
    # and an expert per cell (deploy/overlays/curious.toml's motivation)
    for progress, errors, histories, expert in (
        ("paper", "arrival", "parent", "leaf"),
        ("robust", "arrival", "parent", "leaf"),
        ("trend", "arrival", "parent", "leaf"),
        ("paper", "loo", "parent", "leaf"),
        ("trend", "loo", "parent", "leaf"),
        ("paper", "arrival", "held", "leaf"),
        ("trend", "arrival", "held", "leaf"),
        ("trend", "arrival", "parent", "cell"),
        ("paper", "arrival", "held", "cell"),
        ("trend", "arrival", "held", "cell"),
    ):
        cfg = configured(base, {"progress": progress, "errors": errors, "split_histories": histories, "expert": expert})
        name = (
            progress
            + ("" if errors == "arrival" else f"_{errors}")
            + ("" if histories == "parent" else f"_{histories}")
            + ("" if expert == "leaf" else f"_{expert}")
        )
        for key, value in compare(cfg, range(20), steps).items():
            out[f"{name}_{key}"] = value
    return out
