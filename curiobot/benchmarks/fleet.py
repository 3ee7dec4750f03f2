"""``curiobot bench fleet``: what a robot costs in a fleet on one router (``up --robots``).

Lock-step, composed (``--compose host``), for each fleet size: every robot's steady-state
steps/s, the CPU a robot's step costs across all the fleet's processes (the router and
``up``'s watchers shared out), and the resident memory a robot holds; one split fleet beside
them, for a robot's CPU and memory split. Real time, composed, the largest fleet for
``--seconds``: the share of each robot's control periods met, a period met when its action's
motor(t) reached an observer before its world's raw(t+1) (as ``bench flood`` counts them),
and how late its steps came against the period.
"""

from __future__ import annotations

import argparse
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from curiobot.commands.ports import free_port
from curiobot.commands.procset import fleet_ids
from curiobot.commands.proctree import cpu_by_process, process_tree, resident_mb
from curiobot.services.world.snapshot import Checkpoint
from curiobot.shared import messages as m
from curiobot.shared.bus import ZenohBus, open_zenoh_bus
from curiobot.shared.loading import load_run_config

SIZES = (1, 2, 5, 10)
"""the fleet sizes measured in lock-step (``--fleet`` chooses others)."""
SECONDS = 60.0
"""seconds the largest fleet runs in real time (``--seconds``)."""
STEPS = 600
"""lock-step steps a robot (``--steps``)."""
SPLIT = 2
"""the fleet size measured split too (a process a service)."""


def _fleet(args: list[str], run_dir: Path, n: int) -> subprocess.Popen:
    command = ["up", "--robots", str(n), "--port", str(free_port()), "--run-dir", str(run_dir)]
    command += ["--scenario", "full", "--condition", "intrinsic", "--no-view", *args]
    return subprocess.Popen(
        [sys.executable, "-m", "curiobot", *command], stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT
    )


def _steps(run_dir: Path, robots: list[str]) -> dict[str, int]:
    """Each robot's step, from its world's checkpoint (-1: none yet)."""
    out = {}
    for robot in robots:
        snap = Checkpoint(run_dir / robot / "world.json").load()
        out[robot] = int(snap["t"]) if snap else -1
    return out


def _rss(tree: Mapping[int, str]) -> float:
    return sum(mb for pid in tree if (mb := resident_mb(pid)) is not None)


@dataclass(frozen=True)
class LockstepFleet:
    """One lock-step fleet's figures (``lockstep_fleet``)."""

    steps_per_second: float
    """a robot's steady-state steps/s (the mean over the fleet's robots)."""
    slowest: float
    """the slowest robot's steps/s."""
    cpu_ms: float
    """CPU milliseconds a robot's step, every process of the fleet counted."""
    rss_mb: float
    """resident memory of every process of the fleet, a robot's share."""


def lockstep_fleet(n: int, steps: int, compose: str | None) -> LockstepFleet:
    """``up --robots n --mode lockstep --steps steps`` (full scenario, intrinsic, secured):
    measured from when every robot has made a tenth of its steps to when the first has made
    them all (the fleet at full strength, none finished)."""
    robots = fleet_ids(str(n))
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        extra = ["--mode", "lockstep", "--steps", str(steps), *(["--compose", compose] if compose else [])]
        proc = _fleet(extra, run_dir, n)
        marks: list[tuple[float, dict[str, int], float]] = []
        tree: dict[int, str] = {}
        rss = 0.0
        while proc.poll() is None:
            made = _steps(run_dir, robots)
            if min(made.values()) >= steps // 10 and max(made.values()) < steps:
                tree = tree or process_tree(proc.pid)
                marks.append((time.perf_counter(), made, sum(cpu_by_process(tree).values())))
                rss = _rss(tree) or rss
            time.sleep(0.05)
    if len(marks) < 2:
        raise RuntimeError(f"a lock-step fleet of {n} made no steady-state steps (status {proc.returncode})")
    (start, first, cpu_first), (end, last, cpu_last) = marks[0], marks[-1]
    rates = [(last[r] - first[r]) / (end - start) for r in robots]
    made_all = sum(last[r] - first[r] for r in robots)
    return LockstepFleet(statistics.mean(rates), min(rates), 1e3 * (cpu_last - cpu_first) / made_all, rss / n)


def periods_met(raws: Mapping[int, float], motors: Mapping[int, float]) -> list[bool]:
    """For each raw(t) heard but the last: whether motor(t) came before raw(t + 1), the
    step's answer within its control period (times of arrival at an observer, by step)."""
    return [t in motors and motors[t] < raws[t + 1] for t in sorted(raws) if t + 1 in raws]


def lateness(raws: Mapping[int, float], period: float) -> list[float]:
    """How far each step came after the one before, in control periods (1.0: on time)."""
    return [(raws[t] - raws[t - 1]) / period for t in sorted(raws) if t - 1 in raws]


def _observe(bus: ZenohBus) -> tuple[dict[int, float], dict[int, float]]:
    """When each raw(t) and motor(t) reached this session (on zenoh's thread, as they come)."""
    raws: dict[int, float] = {}
    motors: dict[int, float] = {}

    def note(into: dict[int, float]) -> Callable[[Any], None]:
        def noted(msg: Any) -> None:
            into.setdefault(msg.t, time.perf_counter())

        return noted

    bus.on_arrival(m.Raw, note(raws))
    bus.on_arrival(m.Motor, note(motors))
    return raws, motors


def realtime_fleet(n: int, seconds: float) -> dict[str, float | int]:
    """``up --robots n --mode realtime --compose host`` for ``seconds`` once every robot steps."""
    robots = fleet_ids(str(n))
    cfg = load_run_config(scenario="full", condition="intrinsic")
    period = cfg.world.dt * cfg.world.ticks_per_step
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        proc = _fleet(["--mode", "realtime", "--compose", "host"], run_dir, n)
        buses: list[ZenohBus] = []
        try:
            deadline = time.monotonic() + 300
            while min(_steps(run_dir, robots).values()) < 2:
                if proc.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"a real-time fleet of {n} did not get going (status {proc.poll()})")
                time.sleep(0.2)
            endpoint = (run_dir / "endpoint").read_text().strip()
            heard = {}
            for robot in robots:
                buses.append(bus := open_zenoh_bus(robot, connect=[endpoint], wait=10, secure=run_dir / "credentials"))
                heard[robot] = _observe(bus)
            tree = process_tree(proc.pid)
            time.sleep(2 * period)  # the subscriptions in place: count from the next step
            began, cpu_before = time.perf_counter(), sum(cpu_by_process(tree).values())
            time.sleep(seconds)
            ended, cpu_after, rss = time.perf_counter(), sum(cpu_by_process(tree).values()), _rss(tree)
        finally:
            for bus in buses:
                bus.close()
            proc.send_signal(signal.SIGINT)
            proc.wait(120)
    met, late = {}, []
    for robot, (raws, motors) in heard.items():
        window = {t: at for t, at in raws.items() if began <= at <= ended}
        met[robot] = periods_met(window, motors)
        late += lateness(window, period)
    shares = [sum(v) / max(len(v), 1) for v in met.values()]
    return {
        f"realtime_{n}_robots_seconds": round(ended - began, 1),
        f"realtime_{n}_period_s": period,
        f"realtime_{n}_periods": sum(len(v) for v in met.values()),
        f"realtime_{n}_periods_met_worst_robot": round(min(shares), 4),
        f"realtime_{n}_periods_met_all": round(
            sum(sum(v) for v in met.values()) / max(sum(map(len, met.values())), 1), 4
        ),
        f"realtime_{n}_step_interval_p99_periods": round(sorted(late)[int(0.99 * (len(late) - 1))], 3) if late else 0,
        f"realtime_{n}_cpu_cores_busy": round((cpu_after - cpu_before) / (ended - began), 3),
        f"realtime_{n}_rss_mb_per_robot": round(rss / n, 1),
    }


def bench_fleet(args: argparse.Namespace) -> dict:
    """Every fleet size in lock-step composed, one split, and the largest in real time."""
    sizes = args.fleet or SIZES
    steps = args.steps or STEPS
    out: dict[str, float | int] = {"lockstep_steps_per_robot": steps}
    for n in sizes:
        cell = lockstep_fleet(n, steps, "host")
        out |= {
            f"lockstep_{n}_steps_per_second_per_robot": round(cell.steps_per_second, 1),
            f"lockstep_{n}_steps_per_second_slowest_robot": round(cell.slowest, 1),
            f"lockstep_{n}_steps_per_second_all_robots": round(cell.steps_per_second * n, 1),
            f"lockstep_{n}_cpu_ms_per_robot_step": round(cell.cpu_ms, 2),
            f"lockstep_{n}_rss_mb_per_robot": round(cell.rss_mb, 1),
        }
    split = lockstep_fleet(SPLIT, steps, None)
    out |= {
        f"lockstep_{SPLIT}_split_steps_per_second_per_robot": round(split.steps_per_second, 1),
        f"lockstep_{SPLIT}_split_cpu_ms_per_robot_step": round(split.cpu_ms, 2),
        f"lockstep_{SPLIT}_split_rss_mb_per_robot": round(split.rss_mb, 1),
    }
    return out | realtime_fleet(max(sizes), args.seconds or SECONDS)
