"""Benchmarks of a set under load: ``bench recorder`` (does the recorder's memory stay flat
over a long run?) and ``bench flood`` (does the loop keep moving while a key is flooded?).

``bench recorder``
It runs ``curiobot up --mode lockstep`` (full scenario, random actions, so the run does not
end at the goal) for ``--steps`` steps (default 20,000) and reads the recorder process's
resident memory (``VmRSS``) from /proc every 0.2 s beside the world's step (its checkpoint
``world.json``). The figures are the memory at each 2,000 steps (``--every``) and the ratio of
the last to the first: a recorder that keeps what it must on disk and bounded buffers in memory stays
within a few percent of its memory at step 2,000.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from curiobot import registry
from curiobot.commands.ports import free_port
from curiobot.commands.proctree import cpu_by_process, process_tree, resident_mb
from curiobot.services.world.snapshot import Checkpoint
from curiobot.shared import codec
from curiobot.shared import messages as m
from curiobot.shared.bus import open_zenoh_bus
from curiobot.shared.keys import TOPICS
from curiobot.shared.layout import SENSOR_DIM
from curiobot.shared.secure import OBSERVER

RECORDER = next(s.name for s in registry.SPECS if s.serves_live)
"""the service that writes the recording."""
EVERY = 2_000
"""steps between the memory figures of ``bench recorder``."""


def bench_recorder(args: argparse.Namespace) -> dict:
    steps = args.steps or 20_000
    every = getattr(args, "every", None) or EVERY
    marks: dict[int, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        command = ["up", "--mode", "lockstep", "--steps", str(steps), "--port", str(free_port())]
        command += ["--run-dir", str(run_dir), "--scenario", "full", "--condition", "random"]
        up = subprocess.Popen(
            [sys.executable, "-m", "curiobot", *command], stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT
        )
        world, recorder, started = Checkpoint(run_dir / "world.json"), None, time.perf_counter()
        while up.poll() is None:
            snap = world.load()
            t = snap["t"] if snap else -1
            if recorder is None or resident_mb(recorder) is None:  # found once it runs (again, after a restart)
                recorder = {name: pid for pid, name in process_tree(up.pid).items()}.get(RECORDER)
            rss = resident_mb(recorder) if recorder is not None else None
            if rss is not None and t >= every:
                marks.setdefault(t // every * every, rss)  # the first sight of each 2,000 steps (--every)
            time.sleep(0.2)
        seconds = time.perf_counter() - started
        reached = (world.load() or {"t": 0})["t"]
    if up.returncode != 0 or len(marks) < 2:
        raise RuntimeError(f"the set ended with status {up.returncode} at step {reached} of {steps}")
    first, last = min(marks), max(marks)
    return {
        "steps": reached,
        "seconds": round(seconds, 1),
        **{f"recorder_mb_at_{t}": round(mb, 1) for t, mb in sorted(marks.items())},
        f"ratio_{last}_to_{first}": round(marks[last] / marks[first], 3),
    }


FLOOD_RATE = 10_000
"""messages a second of ``bench flood``."""
FLOOD_SECONDS = 10.0
"""how long ``bench flood`` floods."""
FLOODED_KEY = "percept"
"""the key ``bench flood`` floods: fusion's percepts, which four services take (motivation,
rewards, action, the recorder), sent as fusion with fusion's own login (a leaked one)."""


def flood(endpoint: str, secure: str, user: str, suffix: str, rate: int, seconds: float) -> int:
    """Put ``rate`` well-formed messages a second on ``suffix`` for ``seconds``, each at a step
    far in the future (decoded, then refused by every service's window); returns how many.
    Run as ``python -m curiobot.benchmarks.load``, a process of its own."""
    cls = TOPICS[suffix]
    payload = codec.encode(far_future(cls))
    bus = open_zenoh_bus("p2dx", connect=[endpoint], wait=10, secure=secure or None, user=user)
    sent, start, batch = 0, time.perf_counter(), max(rate // 100, 1)
    while time.perf_counter() - start < seconds:
        for _ in range(batch):
            bus.publish_raw(cls, payload)
        sent += batch
        ahead = sent / rate - (time.perf_counter() - start)
        if ahead > 0:
            time.sleep(ahead)
    return sent  # the session goes with the process (closing it waits on what the router still holds)


def far_future(cls: type) -> object:
    """A well-formed message of ``cls`` a billion steps ahead."""
    t = 10**9
    if cls is m.Percept:
        return m.Percept(t=t, s=(0.5,) * SENSOR_DIM)
    if cls is m.Motor:
        return m.Motor(t=t, translational=0.1, rotational=0.0)
    if cls is m.Raw:
        return m.Raw(t=t, sim_time=0.0, pose=(0.0, 0.0, 0.0), goal=(0.0, 0.0))
    if cls is m.Learning:
        return m.Learning(t=t, region=0, error=0.1, mean_error=0.1, lp=0.0, region_count=1)
    raise ValueError(f"no flood of {cls.__name__}")


def bench_flood(args: argparse.Namespace) -> dict:
    """A lock-step and a real-time set, each flooded on ``FLOODED_KEY`` at ``FLOOD_RATE`` a
    second for ``FLOOD_SECONDS``. Lock-step: the longest pause between two world steps
    during the flood, and the seconds lost (the flood's length less the steps made during it
    at the rate of the 5 s before). Real time: the share of control periods met during the
    flood, a period met when action's motor(t) reached an observer before the world's
    raw(t+1)."""
    out: dict[str, float | int] = {}
    for mode in ("lockstep", "realtime"):
        with tempfile.TemporaryDirectory() as tmp:
            out |= _flooded(mode, Path(tmp) / "run")
    return out


def _flooded(mode: str, run_dir: Path) -> dict[str, float | int]:
    port = free_port()
    command = ["up", "--mode", mode, "--steps", "100000", "--port", str(port), "--run-dir", str(run_dir)]
    command += ["--scenario", "full", "--condition", "intrinsic", "--no-view"]
    up = subprocess.Popen(
        [sys.executable, "-m", "curiobot", *command], stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT
    )
    world = Checkpoint(run_dir / "world.json")

    def step() -> int:
        snap = world.load()
        return snap["t"] if snap else -1

    try:
        _await(lambda: step() >= (300 if mode == "lockstep" else 6), up, 120)
        endpoint, secure = f"tcp/127.0.0.1:{port}", str(run_dir / "credentials")
        observer = open_zenoh_bus("p2dx", connect=[endpoint], wait=10, secure=secure, user=OBSERVER)
        arrived: dict[tuple[str, int], float] = {}
        for cls in (m.Raw, m.Motor):

            def note(msg: Any, kind: str = cls.__name__) -> None:  # on zenoh's thread, as it arrives
                arrived.setdefault((kind, msg.t), time.perf_counter())

            observer.on_arrival(cls, note)
        marks = [(time.perf_counter(), step())]
        while time.perf_counter() - marks[0][0] < 5.0:  # the rate before
            time.sleep(0.02)
            marks.append((time.perf_counter(), step()))
        flooder = subprocess.Popen(
            [sys.executable, "-m", "curiobot.benchmarks.load", endpoint, secure, "fusion", FLOODED_KEY]
            + [str(FLOOD_RATE), str(FLOOD_SECONDS)],
            stdout=subprocess.PIPE,
            text=True,
        )
        tree = process_tree(up.pid)
        cpu_before, began = cpu_by_process(tree), time.perf_counter()
        while flooder.poll() is None:
            time.sleep(0.02)
            marks.append((time.perf_counter(), step()))
        ended, cpu_after = time.perf_counter(), cpu_by_process(tree)
        sent = int((flooder.stdout.read() if flooder.stdout else "0").strip() or 0)
        time.sleep(2.0)
        observer.close()
    finally:
        up.send_signal(signal.SIGINT)
        up.wait(60)
    flood_s = ended - began
    prefix = f"{mode}_"
    figures: dict[str, float | int] = {f"{prefix}flood_per_second": round(sent / flood_s)}
    busy = {name: (cpu_after[name] - cpu_before.get(name, 0.0)) / flood_s for name in cpu_after}
    figures |= {f"{prefix}cpu_share_{name}": round(share, 2) for name, share in sorted(busy.items())}
    if mode == "lockstep":
        before = [(at, t) for at, t in marks if at < began]
        during = [(at, t) for at, t in marks if began <= at <= ended]
        rate = (before[-1][1] - before[0][1]) / (before[-1][0] - before[0][0])
        made = during[-1][1] - before[-1][1]
        changes = (
            [before[-1][0]] + [at for (at, t), (_, prev) in zip(during, [before[-1], *during]) if t != prev] + [ended]
        )
        figures |= {
            f"{prefix}steps_per_second_before": round(rate, 1),
            f"{prefix}steps_per_second_during": round(made / flood_s, 1),
            f"{prefix}longest_pause_s": round(max(b - a for a, b in zip(changes, changes[1:])), 2),
            f"{prefix}seconds_lost": round(max(flood_s - made / rate, 0.0), 2),
        }
    else:
        raws = sorted(t for (kind, t), at in arrived.items() if kind == "Raw" and began <= at <= ended)
        met = [
            ("Motor", t) in arrived and ("Raw", t + 1) in arrived and arrived[("Motor", t)] < arrived[("Raw", t + 1)]
            for t in raws
        ]
        figures |= {f"{prefix}periods": len(met), f"{prefix}periods_met": round(sum(met) / max(len(met), 1), 3)}
    return figures


def _await(ready: Callable[[], bool], proc: subprocess.Popen, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not ready():
        if proc.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f"the set did not get going (status {proc.poll()})")
        time.sleep(0.1)


if __name__ == "__main__":
    endpoint, secure, user, suffix, rate, seconds = sys.argv[1:7]
    print(flood(endpoint, secure, user, suffix, int(rate), float(seconds)), flush=True)
    os._exit(0)
