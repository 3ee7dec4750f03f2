"""Benchmarks: commands that print figures (``curiobot bench NAME``, ``make bench``).

Each returns a flat dict of figures; ``print_report`` shows it as a table. On a noisy
machine compare ratios measured in one run, not absolute numbers across runs.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from shared.config import load_run_config


def bench_world(args: argparse.Namespace) -> dict:
    """World + fusion steps per second under uniformly random motor commands (full scenario)."""
    from services.fusion.core import FusionConfig, FusionCore
    from services.world.core import WorldCore

    steps = args.steps or 20_000
    cfg = load_run_config(scenario="full")
    world = WorldCore(cfg.world, cfg.scenario, 0)
    fusion = FusionCore(FusionConfig(cfg.world, cfg.scenario.goal_event))
    rng = np.random.default_rng(0)
    vmax, wmax = cfg.world.max_translational, cfg.world.max_rotational
    commands = [(float(v), float(w), g) for v, w, g in zip(
        rng.uniform(-vmax, vmax, steps), rng.uniform(-wmax, wmax, steps), rng.choice(["open", "none", "close"], steps))]
    fusion.fuse(world.reset())
    stalls = 0
    start = time.perf_counter()
    for v, w, g in commands:
        raw = world.step(v, w, g)
        fusion.fuse(raw)
        stalls += raw.stall
    elapsed = time.perf_counter() - start
    return {
        "steps": steps,
        "seconds": round(elapsed, 3),
        "steps_per_second": round(steps / elapsed, 1),
        "us_per_step": round(1e6 * elapsed / steps, 1),
        "stalled_fraction": round(stalls / steps, 3),
        "native_kernel": world._sonar_caster.native,
    }


def bench_learner(args: argparse.Namespace) -> dict:
    from services.motivation.bench import bench_learner as run

    return run(args)


def bench_action(args: argparse.Namespace) -> dict:
    from services.action.bench import bench_action as run

    return run(args)


def bench_loop(args: argparse.Namespace) -> dict:
    from shared.bench_loop import bench_loop as run

    return run(args)


def bench_zenoh(args: argparse.Namespace) -> dict:
    from shared.bench_loop import bench_zenoh as run

    return run(args)


BENCHES: dict[str, Callable[[argparse.Namespace], dict]] = {
    "world": bench_world, "learner": bench_learner, "action": bench_action, "loop": bench_loop, "zenoh": bench_zenoh,
}


def print_report(name: str, figures: dict) -> None:
    print(f"bench {name}")
    width = max(map(len, figures))
    for key, value in figures.items():
        print(f"  {key:<{width}}  {value}")
