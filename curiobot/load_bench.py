"""Benchmarks of a set under load: ``bench recorder`` (does the recorder's memory stay flat
over a long run?) and ``bench flood`` (does the loop keep moving while a key is flooded?).

``bench recorder``
It runs ``curiobot up --mode lockstep`` (full scenario, random actions, so the run does not
end at the goal) for ``--steps`` steps (default 20,000) and reads the recorder process's
resident memory (``VmRSS``) from /proc every 0.2 s beside the world's step (its checkpoint
``world.json``). The figures are the memory at each 2,000 steps and the ratio of the last to
the first: a recorder that keeps what it must on disk and bounded buffers in memory stays
within a few percent of its memory at step 2,000.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from curiobot.processes import free_port
from curiobot.proctree import process_tree, resident_mb
from curiobot.services.world.node import Checkpoint

EVERY = 2_000
"""steps between the memory figures of ``bench recorder``."""


def bench_recorder(args: argparse.Namespace) -> dict:
    steps = args.steps or 20_000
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
                recorder = next((pid for pid, name in process_tree(up.pid).items() if name == "recorder"), None)
            rss = resident_mb(recorder) if recorder is not None else None
            if rss is not None and t >= EVERY:
                marks.setdefault(t // EVERY * EVERY, rss)  # the first sight of each 2,000 steps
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
