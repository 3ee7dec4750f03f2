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
    """World + fusion under uniformly random motor commands (full scenario).

    The headline is steps of one 0.1 s tick (Stage's step, what the simulator costs);
    the second figure is learning steps at the configured control period
    (``ticks_per_step`` ticks held, sensors read once at the end).
    """
    import dataclasses

    steps = args.steps or 20_000
    cfg = load_run_config(scenario="full")
    one_tick = _world_rate(dataclasses.replace(cfg.world, ticks_per_step=1), cfg.scenario, steps)
    held = _world_rate(cfg.world, cfg.scenario, max(1, steps // cfg.world.ticks_per_step))
    return {
        "steps": steps,
        "steps_per_second": round(one_tick["rate"], 1),
        "us_per_step": round(1e6 / one_tick["rate"], 1),
        "stalled_fraction": one_tick["stalled"],
        f"learning_steps_per_second_at_{cfg.world.ticks_per_step}_ticks": round(held["rate"], 1),
        "native_kernel": one_tick["native"],
    }


def _world_rate(world_cfg, scenario, steps: int) -> dict:
    from services.fusion.core import FusionConfig, FusionCore
    from services.world.core import WorldCore

    world = WorldCore(world_cfg, scenario, 0)
    fusion = FusionCore(FusionConfig(world_cfg, scenario.goal_event))
    rng = np.random.default_rng(0)
    vmax, wmax = world_cfg.max_translational, world_cfg.max_rotational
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
    return {"rate": steps / elapsed, "stalled": round(stalls / steps, 3), "native": world._sonar_caster.native}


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
