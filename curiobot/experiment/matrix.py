"""Running a matrix of (scenario, condition, seed) runs in parallel, deterministically.

Each run is the in-process loop of ``curiobot.runner`` with the scenario's step limit;
runs are independent, so a pool of worker processes (one per core by default) takes
them in any order and the results are sorted afterwards: the same command gives the
same results file whatever the scheduling. A run may also record a trace for the
plots (learning progress per region, gripper closing, the path) and an .rrd.
"""

from __future__ import annotations

import csv
import importlib.metadata
import multiprocessing as mp
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from curiobot.experiment.model import model_error
from curiobot.runner import run
from curiobot.services.recorder.recorder import Recorder
from curiobot.shared import messages as m
from curiobot.shared.config import ConfigError, load_run_config, toml_value

RESULT_FIELDS = (
    "scenario",
    "condition",
    "settings",
    "seed",
    "goal_reached",
    "goal_step",
    "steps",
    "step_limit",
    "collisions",
    "grips",
    "regions",
    "splits",
    "motor_splits",
    "greedy_fraction",
    "stalled_steps",
    "stalled_on_goal",
    "min_goal_distance",
    "goal_room_step",
    "near_obstacle_steps",
    "model_error",
)
"""the columns of results.csv: everything a run decides, nothing a machine does (the same
command gives the same bytes, locally or on a Dask cluster); wall times go to timings.csv."""
TIMING_FIELDS = ("scenario", "condition", "settings", "seed", "wall_seconds")


def write_rows(path: Path, rows: list[dict], fields: tuple[str, ...]) -> None:
    """A results table as CSV: ``fields`` in order, anything else in a row left out."""
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


@dataclass(frozen=True)
class Job:
    scenario: str
    condition: str
    seed: int
    trace: bool = False
    record_dir: str | None = None
    config: tuple[str, ...] = ()
    """overlays stacked on deploy/curiobot.toml."""
    settings: tuple[tuple[str, Any], ...] = ()
    """``--set`` values of this cell, ("section.name", value), over every file."""

    @property
    def variant(self) -> str:
        """The settings as results.csv spells them: ``motivation.theta=15;...`` ("" for none)."""
        return ";".join(f"{k}={toml_value(v)}" for k, v in self.settings)


@dataclass
class Trace:
    """What the plots need from one run."""

    lp: dict[tuple[int, int], list[tuple[int, float]]] = field(default_factory=dict)
    """(region, motor bin) -> (step, LP) whenever that cell learnt."""
    closes: list[int] = field(default_factory=list)
    grips: list[int] = field(default_factory=list)
    path: list[tuple[float, float]] = field(default_factory=list)

    def attach(self, bus) -> None:
        bus.subscribe(m.Learning, self._on_learning)
        bus.subscribe(m.Motor, self._on_motor)
        bus.subscribe(m.Raw, lambda raw: self.path.append(raw.pose[:2]))
        bus.subscribe(m.Percept, self._on_percept)

    def _on_percept(self, p: m.Percept) -> None:
        if p.grip:
            self.grips.append(p.t)

    def _on_learning(self, msg: m.Learning) -> None:
        if msg.region >= 0:
            self.lp.setdefault((msg.region, msg.bin), []).append((msg.t, msg.lp))

    def _on_motor(self, msg: m.Motor) -> None:
        if msg.gripper == "close":
            self.closes.append(msg.t)


def run_job(job: Job) -> tuple[dict, Trace | None]:
    cfg = load_run_config(
        job.config, scenario=job.scenario, condition=job.condition, seed=job.seed, settings=dict(job.settings)
    )
    trace = Trace() if job.trace else None
    observers = [trace.attach] if trace else []
    recorder = None
    if job.record_dir:
        recorder = Recorder(cfg, Path(job.record_dir) / f"{job.scenario}-{job.condition}-s{job.seed}.rrd")
        observers.append(recorder.attach)
    result = run(cfg, observers=tuple(observers))
    if recorder is not None:
        recorder.close()
    s = result.summary()
    row = {k: s[k] for k in RESULT_FIELDS if k in s}
    row["step_limit"] = cfg.scenario.step_limit
    motivation = result.services.get("motivation")
    if motivation is not None:  # the learnt model, judged on the scenario's test set
        row["model_error"] = model_error(motivation.core.learner, cfg)
    row["settings"] = job.variant
    row["wall_seconds"] = s["wall_seconds"]
    return row, trace


def run_matrix(
    jobs: list[Job], workers: int | None = None, progress: bool = True, scheduler: str | None = None
) -> list[tuple[dict, Trace | None]]:
    """All jobs, in parallel, results in job order: in local worker processes, or on the
    Dask distributed cluster whose scheduler is at ``scheduler``."""
    bar = Progress(len(jobs), enabled=progress)
    if scheduler is not None:
        return _on_dask(jobs, scheduler, bar)
    workers = workers or os.cpu_count() or 1
    if workers == 1:
        out = []
        for job in jobs:
            out.append(run_job(job))
            bar.tick()
        return out
    ctx = mp.get_context("spawn")  # no state inherited from the parent: each run starts clean
    with ctx.Pool(workers) as pool:
        results = []
        for res in pool.imap(run_job, jobs, chunksize=1):
            results.append(res)
            bar.tick()
    return results


class Progress:
    """A one-line progress bar on stderr (a plain line per 10% when not a terminal)."""

    def __init__(self, total: int, enabled: bool = True) -> None:
        self.total, self.done, self.enabled = total, 0, enabled
        self.start = time.monotonic()
        self.tty = sys.stderr.isatty()
        self._last_decile = -1

    def tick(self) -> None:
        self.done += 1
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        width = 30
        filled = int(width * self.done / self.total)
        line = (
            f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} runs  {elapsed:.0f} s  eta {eta:.0f} s"
        )
        if self.tty:
            print("\r" + line, end="" if self.done < self.total else "\n", file=sys.stderr, flush=True)
        elif (decile := 10 * self.done // self.total) != self._last_decile:
            self._last_decile = decile
            print(line, file=sys.stderr, flush=True)


class SchedulerError(ConfigError):
    """The Dask cluster cannot take the runs; the message is one line for the user."""


def _worker_version() -> str:
    return importlib.metadata.version("curiobot")


def _on_dask(jobs: list[Job], address: str, bar: Progress) -> list[tuple[dict, Trace | None]]:
    """The jobs as Dask tasks, one per run (each is a pure function of its job: the results
    are the same whichever worker runs which); results in job order."""
    try:
        import distributed  # heavy optional: only --scheduler needs it (pip install 'curiobot[dask]')
    except ImportError:
        raise SchedulerError("--scheduler needs dask.distributed: pip install 'curiobot[dask]'") from None
    try:
        client = distributed.Client(address, timeout=10, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SchedulerError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    with client:
        try:
            versions = client.run(_worker_version)
        except Exception as exc:  # a worker without curiobot cannot even unpickle the question
            raise SchedulerError(f"the Dask workers at {address} cannot run curiobot: {exc}") from None
        if not versions:
            raise SchedulerError(f"the Dask scheduler at {address} has no worker")
        ours = _worker_version()
        wrong = sorted(f"{w} has {v}" for w, v in versions.items() if v != ours)
        if wrong:
            raise SchedulerError(f"workers must run curiobot {ours}: {'; '.join(wrong)}")
        # pure=False: a task per job even when two jobs are equal; retries=0: a run that
        # fails is an error to see, not to hide
        futures = client.map(run_job, jobs, pure=False)
        for _ in distributed.as_completed(futures, loop=client.loop):
            bar.tick()
        results: list[tuple[dict, Trace | None]] = client.gather(futures)
    return results
