"""Benchmarks: commands that print figures (``curiobot bench NAME``, ``make bench``).

One table, ``BENCHES``: the world with fusion, the learner, action selection, the whole
loop in one process, the codec's encoding and decoding, the process set over zenoh, a fleet of robots on one router, the
three-activity curiosity test and
what the services' checkpoints cost, and how far the live web viewer lags the robot. Each returns a flat dict of
figures; ``print_report`` shows it as a table. On a noisy machine compare ratios
measured in one run, not absolute numbers across runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from curiobot import registry
from curiobot.benchmarks.activities import bench_curiosity
from curiobot.benchmarks.decoding import bench_codec
from curiobot.benchmarks.exploration import bench_exploration
from curiobot.benchmarks.fleet import bench_fleet
from curiobot.benchmarks.load import bench_flood, bench_recorder
from curiobot.benchmarks.session import bench_demo, bench_liveview
from curiobot.benchmarks.zenoh import bench_zenoh
from curiobot.commands.flags import nonnegative_float, positive_float, positive_int, seed_int
from curiobot.commands.ports import free_port
from curiobot.runner import run
from curiobot.services.action.bench import bench_action
from curiobot.services.fusion.core import FusionCore
from curiobot.services.motivation.bench import bench_learner
from curiobot.services.recorder.recorder import Recorder
from curiobot.services.world.core import WorldCore
from curiobot.services.world.snapshot import Checkpoint
from curiobot.shared import checkpoint
from curiobot.shared.config import FusionConfig
from curiobot.shared.journal import Journal
from curiobot.shared.lazy import lazy_import
from curiobot.shared.loading import load_run_config

if TYPE_CHECKING:
    import zenoh
else:
    zenoh = lazy_import("zenoh")  # the process set's (curiobot[set])


def bench_world(args: argparse.Namespace) -> dict:
    """World + fusion under uniformly random motor commands (full scenario).

    The headline is steps of one 0.1 s tick (Stage's step, what the simulator costs);
    the second figure is learning steps at the configured control period
    (``ticks_per_step`` ticks held, sensors read once at the end).
    """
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
    world = WorldCore(world_cfg, scenario, 0)
    fusion = FusionCore(FusionConfig(world_cfg, scenario.goal_event))
    rng = np.random.default_rng(0)
    vmax, wmax = world_cfg.max_translational, world_cfg.max_rotational
    commands = [
        (float(v), float(w), g)
        for v, w, g in zip(
            rng.uniform(-vmax, vmax, steps),
            rng.uniform(-wmax, wmax, steps),
            rng.choice(["open", "none", "close"], steps),
        )
    ]
    fusion.fuse(world.reset())
    stalls = 0
    start = time.perf_counter()
    for v, w, g in commands:
        raw = world.step(v, w, g)
        fusion.fuse(raw)
        stalls += raw.stall
    elapsed = time.perf_counter() - start
    return {"rate": steps / elapsed, "stalled": round(stalls / steps, 3), "native": world._sonar_caster.native}


def bench_loop(args: argparse.Namespace) -> dict:
    """World, fusion, motivation, rewards and action in one process on the full scenario."""
    steps = args.steps or 10_000
    cfg = load_run_config(scenario="full", condition="extrinsic", seed=0)
    # keep going past the goal so every run measures the same number of steps
    cfg = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, end_at_goal=False))
    result = run(cfg, steps)
    s = result.summary()
    return {
        "steps": s["steps"],
        "seconds": s["wall_seconds"],
        "steps_per_second": s["steps_per_second"],
        "regions": s["regions"],
        "seconds_per_3000_steps": round(3000 * s["wall_seconds"] / s["steps"], 3),
    }


def bench_checkpoint(args: argparse.Namespace) -> dict:
    """What a checkpoint of each core costs after ``steps`` steps of full, interactive (the
    scripted tutor): bytes and milliseconds (median of 5, pickling and writing the file by
    rename and starting a new journal generation; motivation: the learner's file), against
    the 2 s period at which a running set takes them."""
    steps = args.steps or 10_000
    cfg = load_run_config(scenario="full", condition="interactive", seed=0)
    cfg = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, end_at_goal=False))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        recorder = Recorder(cfg, folder / "recording.part0.rrd")
        result = run(cfg, steps, observers=(recorder.attach,))
        out: dict[str, float | int] = {"steps": result.tally.steps, "regions": result.summary()["regions"]}

        def save_recorder() -> None:  # as its node does: send the batch, wait for the file, then the state
            length = recorder.sync()
            checkpoint.save(recorder, folder / "recorder.ckpt", Journal(folder / "recorder.bin"), segment_bytes=length)

        out["recorder_ms"] = round(1000 * _median_seconds(save_recorder), 2)
        out["recorder_bytes"] = (folder / "recorder.ckpt").stat().st_size
        recorder.close()
        for name, service in result.services.items():
            core = service.core
            if registry.spec(name).checkpoints:
                path = folder / f"{name}.ckpt"
                save = functools.partial(checkpoint.save, core, path, Journal(folder / f"{name}.bin"))
            elif hasattr(core, "learner"):  # the learner's own file, as its node writes it
                path = folder / f"{name}.npz"
                save = functools.partial(core.learner.save, path, {"core": core.snapshot()})
            else:
                continue
            out[f"{name}_ms"] = round(1000 * _median_seconds(save), 2)
            out[f"{name}_bytes"] = path.stat().st_size
    # each service checkpoints in its own process: the largest cost is the largest pause
    out["largest_share_of_period"] = round(max(v for k, v in out.items() if k.endswith("_ms")) / 2000, 4)
    return out


def bench_stop(args: argparse.Namespace) -> dict:
    """Ctrl-C to a running real-time set (``make up``'s, without the live view): seconds from
    the SIGINT to ``up``'s exit, five times, each after ``steps`` steps (default 20), and where
    the median run's stop went (``up``'s log: the services' phases, supervisord, the watch,
    the recording's merge), the set secured as ``up`` is by default."""
    steps, times, parts = args.steps or 20, [], []
    for _ in range(5):
        with tempfile.TemporaryDirectory() as tmp:
            run_dir = Path(tmp) / "run"
            command = [sys.executable, "-m", "curiobot", "up", "--mode", "realtime", "--port", str(free_port())]
            proc = subprocess.Popen(
                [*command, "--run-dir", str(run_dir)],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
            world = Checkpoint(run_dir / "world.json")
            while proc.poll() is None and (world.load() or {"t": -1})["t"] < steps:
                time.sleep(0.05)
            start = time.monotonic()
            proc.send_signal(signal.SIGINT)
            proc.wait()
            times.append(time.monotonic() - start)
            said = [line for line in (run_dir / "logs" / "up.log").read_text().splitlines() if "stopped in" in line]
            parts.append(said[-1].split("stopped in ", 1)[1] if said else "")
    order = sorted(range(len(times)), key=times.__getitem__)
    return {
        "runs": len(times),
        "stop_s_min": round(min(times), 2),
        "stop_s_median": round(statistics.median(times), 2),
        "stop_s_max": round(max(times), 2),
        "median_run_inside_up": parts[order[len(order) // 2]],
    }


def _median_seconds(fn: Callable[[], object], repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


BENCHES: dict[str, Callable[[argparse.Namespace], dict]] = {
    "world": bench_world,
    "learner": bench_learner,
    "action": bench_action,
    "loop": bench_loop,
    "codec": bench_codec,
    "zenoh": bench_zenoh,
    "curiosity": bench_curiosity,
    "checkpoint": bench_checkpoint,
    "stop": bench_stop,
    "recorder": bench_recorder,
    "flood": bench_flood,
    "fleet": bench_fleet,
    "liveview": bench_liveview,
    "demo": bench_demo,
    "exploration": bench_exploration,
}


def print_report(name: str, figures: dict) -> None:
    print(f"bench {name}")
    width = max(map(len, figures))
    for key, value in figures.items():
        print(f"  {key:<{width}}  {value}")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="benchmarks: print figures (steps/s, costs)")
    p.add_argument("name", choices=[*BENCHES, "all"], help="what to measure")
    p.add_argument("--steps", type=positive_int, default=None, help="steps to measure over (bench-specific default)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.add_argument(
        "--every",
        type=positive_int,
        default=None,
        metavar="STEPS",
        help="recorder: steps between memory figures (2000)",
    )
    p.add_argument("--seeds", type=positive_int, default=None, help="exploration: seeds a cell (10)")
    p.add_argument("--first-seed", type=seed_int, default=None, help="exploration: the first seed (0)")
    p.add_argument("--weight", type=nonnegative_float, default=None, help="exploration: the bonuses' weight (1.0)")
    p.add_argument("--workers", type=positive_int, default=None, help="exploration: processes (2)")
    p.add_argument(
        "--fleet", type=fleet_sizes, default=None, metavar="N,N,...", help="fleet: the fleet sizes (1,2,5,10)"
    )
    p.add_argument(
        "--seconds", type=positive_float, default=None, help="fleet: seconds of real time, the largest fleet (60)"
    )
    p.set_defaults(func=cmd_bench)


def fleet_sizes(text: str) -> tuple[int, ...]:
    """``--fleet 1,2,5``: fleet sizes, each 1 or more."""
    try:
        sizes = tuple(positive_int(part) for part in text.split(","))
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"--fleet {text!r}: {exc}") from None
    return sizes


def cmd_bench(args: argparse.Namespace) -> int:
    names = list(BENCHES) if args.name == "all" else [args.name]
    if args.name == "all" and shutil.which("chromium") is None:
        names.remove("liveview")  # the one that needs a browser: `bench all` runs on a bare machine
        print("bench liveview: left out (no chromium on PATH; Debian: apt-get install chromium)", file=sys.stderr)
    if args.name == "all":
        names.remove("exploration")  # research, not speed: 60 PPO runs, half an hour here
        print("bench exploration: left out of all (60 PPO runs, ~30 min): curiobot bench exploration", file=sys.stderr)
    results = {}
    for name in names:
        results[name] = BENCHES[name](args)
        if not args.json:
            print_report(name, results[name])
    if args.json:
        print(json.dumps(results if args.name == "all" else results[args.name]))
    return 0
