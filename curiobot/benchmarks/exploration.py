"""``curiobot bench exploration``: does the curiosity bonus help a deep RL agent explore?

PPO (Stable-Baselines3's defaults, ``curiobot[rl]``) trains on sparse-reward tasks with the
learner's LP bonus (``CuriosityWrapper``), with a count bonus (``CountBonus``) and with no
bonus, for ``--seeds`` seeds each. For every run: whether an episode reached the goal (the
task terminated) during training, the step it first did, and the coverage — the share of a
``GRID`` x ``GRID`` grid over the observation space's bounds that the run's observations
visited. Cells: goals reached k of n with Wilson's 95 % interval; coverage, mean with a
bootstrap 95 % interval (seeded). Runs go to ``--workers`` processes, one torch thread each.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import multiprocessing
import sys
import time
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium
import numpy as np

from curiobot.curious import DEFAULT_WEIGHT, CountBonus, CuriosityWrapper
from curiobot.shared.lazy import require

TASKS = ("MountainCarContinuous-v0", "MountainCar-v0")
"""sparse-reward tasks: the goal ends the episode, nothing on the way rewards it (the
continuous car pays for its throttle; the discrete one pays -1 a step)."""
BONUSES = ("lp", "count", "none")
GRID = 20
"""coverage: cells per observation dimension."""
STEPS = 50_000
"""training steps of a run (``--steps``)."""
SEEDS = 10


@dataclass(frozen=True)
class Outcome:
    task: str
    bonus: str
    seed: int
    goal: bool
    first_goal: int | None
    """the training step at which an episode first reached the goal."""
    coverage: float
    episodes: int
    seconds: float


class Tracker(gymnasium.Wrapper):
    """Counts what a run visits, beneath any bonus: the grid cells of its observations and the
    episodes that reached the goal."""

    def __init__(self, env: gymnasium.Env) -> None:
        super().__init__(env)
        space = env.observation_space
        assert isinstance(space, gymnasium.spaces.Box)
        self.low, self.high = space.low.astype(np.float64), space.high.astype(np.float64)
        self.cells: set[tuple[int, ...]] = set()
        self.steps = self.episodes = 0
        self.first_goal: int | None = None

    def _visit(self, obs: np.ndarray) -> None:
        u = (np.asarray(obs, np.float64) - self.low) / (self.high - self.low)
        self.cells.add(tuple(np.clip((u * GRID).astype(int), 0, GRID - 1).tolist()))

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._visit(obs)
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        self._visit(obs)
        if terminated or truncated:
            self.episodes += 1
        if terminated and self.first_goal is None:
            self.first_goal = self.steps
        return obs, reward, terminated, truncated, info

    @property
    def coverage(self) -> float:
        return len(self.cells) / GRID ** len(self.low)


def train(task: str, bonus: str, seed: int, steps: int, weight: float = DEFAULT_WEIGHT) -> Outcome:
    """One PPO run, its bonus (of ``weight``) wrapped over the tracker; seeded throughout."""
    import torch  # heavy (curiobot[rl]): only the bench's worker processes load it
    from stable_baselines3 import PPO  # heavy (curiobot[rl], torch)
    from stable_baselines3.common.logger import Logger  # heavy (curiobot[rl], torch)

    torch.set_num_threads(1)
    start = time.perf_counter()
    tracker = Tracker(gymnasium.make(task))
    env: gymnasium.Env = tracker
    if bonus == "lp":
        env = CuriosityWrapper(tracker, seed=seed, weight=weight)
    elif bonus == "count":
        env = CountBonus(tracker, seed=seed, weight=weight)
    model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0)
    model.set_logger(Logger(folder=None, output_formats=[]))  # SB3's own made an empty /tmp/SB3-<time> a run
    model.learn(total_timesteps=steps)
    goal = tracker.first_goal is not None
    seconds = round(time.perf_counter() - start, 1)
    return Outcome(task, bonus, seed, goal, tracker.first_goal, tracker.coverage, tracker.episodes, seconds)


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson's 95 % interval of a proportion k / n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def bootstrap_mean(values: list[float], seed: int = 0, draws: int = 10_000) -> tuple[float, float]:
    """A bootstrap 95 % interval of the mean (seeded)."""
    x = np.asarray(values, dtype=np.float64)
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), (draws, len(x)))].mean(axis=1)
    return (float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5)))


def summarise(outcomes: list[Outcome]) -> dict[str, Any]:
    """Per (task, bonus): goals reached with Wilson's interval, coverage with a bootstrap one."""
    out: dict[str, Any] = {}
    for task in dict.fromkeys(o.task for o in outcomes):
        for bonus in dict.fromkeys(o.bonus for o in outcomes):
            cell = [o for o in outcomes if o.task == task and o.bonus == bonus]
            if not cell:
                continue
            k, n = sum(o.goal for o in cell), len(cell)
            lo, hi = wilson(k, n)
            cov = [o.coverage for o in cell]
            clo, chi = bootstrap_mean(cov)
            firsts = sorted(o.first_goal for o in cell if o.first_goal is not None)
            out[f"{task} {bonus}"] = (
                f"goal {k}/{n} [{lo:.2f}, {hi:.2f}]; coverage {np.mean(cov):.3f} [{clo:.3f}, {chi:.3f}]"
                + (f"; first goal, median step {int(np.median(firsts))}" if firsts else "")
            )
    return out


def bench_exploration(args: argparse.Namespace) -> dict[str, Any]:
    """The bench (see the module): ``--steps`` a run, ``--seeds`` seeds a cell (from
    ``--first-seed``), the bonuses' ``--weight``, ``--workers`` processes; progress on stderr;
    ``--json`` adds every run."""
    require("stable_baselines3", "torch")
    steps = args.steps or STEPS
    seeds = getattr(args, "seeds", None) or SEEDS
    first = getattr(args, "first_seed", None) or 0
    weight = getattr(args, "weight", None)
    weight = DEFAULT_WEIGHT if weight is None else weight
    workers = getattr(args, "workers", None) or 2
    block = range(first, first + seeds)
    jobs = [(task, bonus, seed, steps, weight) for task in TASKS for bonus in BONUSES for seed in block]
    outcomes: list[Outcome] = []
    context = multiprocessing.get_context("spawn")  # torch in a fresh interpreter, not a fork of this one
    with concurrent.futures.ProcessPoolExecutor(workers, mp_context=context) as pool:
        futures = [pool.submit(train, *job) for job in jobs]
        for done, future in enumerate(concurrent.futures.as_completed(futures), 1):
            o = future.result()
            outcomes.append(o)
            print(
                f"\rexploration {done}/{len(jobs)} ({o.task} {o.bonus} seed {o.seed}: {o.seconds} s)",
                end="",
                file=sys.stderr,
            )
    print(file=sys.stderr)
    outcomes.sort(key=lambda o: (TASKS.index(o.task), BONUSES.index(o.bonus), o.seed))
    figures: dict[str, Any] = {"steps_a_run": steps, "seeds": f"{first}-{first + seeds - 1}", "weight": weight}
    figures |= summarise(outcomes)
    if getattr(args, "json", False):
        figures["runs"] = [asdict(o) for o in outcomes]
    return figures
