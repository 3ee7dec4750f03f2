"""Running a matrix of (scenario, condition, seed) runs in parallel, deterministically.

Each run is the in-process loop of ``curiobot.runner`` with the scenario's step limit;
runs are independent, so a pool of worker processes (one per core by default) takes
them in any order and the results are sorted afterwards: the same command gives the
same results file whatever the scheduling. A run may also record a trace for the
plots (learning progress per region, gripper closing, the path) and an .rrd.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import hashlib
import importlib.metadata
import multiprocessing as mp
import os
import platform
import sys
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import curiobot
from curiobot.experiment.model import MODEL_STEPS, ModelProbe, model_error
from curiobot.runner import run
from curiobot.services.recorder.recorder import Recorder
from curiobot.shared import messages as m
from curiobot.shared.config import ConfigError, RunConfig
from curiobot.shared.loading import load_run_config, toml_value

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
    *(f"model_error_{k}" for k in MODEL_STEPS),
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
    cfg: RunConfig | None = None
    """the run's whole configuration, resolved where the experiment was started
    (``resolved``): a worker elsewhere runs exactly this, whatever files it has or where
    it runs from. None: ``run_job`` resolves it from ``config`` and ``settings``."""

    @property
    def variant(self) -> str:
        """The settings as results.csv spells them: ``motivation.theta=15;...`` ("" for none)."""
        return ";".join(f"{k}={toml_value(v)}" for k, v in self.settings)

    @property
    def name(self) -> str:
        """``scenario-condition-seed[-settings]``: the run's name in runs.jsonl and on a Dask dashboard."""
        return f"{self.scenario}-{self.condition}-{self.seed}" + (f"-{self.variant}" if self.settings else "")

    def resolved(self) -> Job:
        """This job with its configuration resolved here (one-line ConfigError if it cannot be)."""
        cfg = load_run_config(
            self.config, scenario=self.scenario, condition=self.condition, seed=self.seed, settings=dict(self.settings)
        )
        return dataclasses.replace(self, cfg=cfg)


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

    def to_json(self) -> dict[str, Any]:
        """As plain JSON (runs.jsonl keeps it, so a resumed experiment plots every run)."""
        lp = [[r, b, points] for (r, b), points in self.lp.items()]
        return {"lp": lp, "closes": self.closes, "grips": self.grips, "path": self.path}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Trace:
        lp = {(int(r), int(b)): [(int(t), float(v)) for t, v in points] for r, b, points in data["lp"]}
        path = [(float(x), float(y)) for x, y in data["path"]]
        return cls(lp, [int(t) for t in data["closes"]], [int(t) for t in data["grips"]], path)


def run_job(job: Job, fingerprint: str | None = None) -> tuple[dict, Trace | None]:
    """One run of the matrix: its results row and, if asked, its trace. ``fingerprint``: the
    code the experiment was started with (``code_fingerprint``); a worker whose own differs
    refuses the run, naming itself."""
    if fingerprint is not None and code_fingerprint() != fingerprint:
        raise WrongCode(
            f"{_where()} runs other curiobot code than the experiment (its files hash to "
            f"{code_fingerprint()[:12]}, the experiment's to {fingerprint[:12]}): install the same curiobot there"
        )
    cfg = job.cfg or job.resolved().cfg
    assert cfg is not None
    trace = Trace() if job.trace else None
    observers = [trace.attach] if trace else []
    recorder = None
    if job.record_dir:
        recorder = Recorder(cfg, Path(job.record_dir) / f"{job.scenario}-{job.condition}-s{job.seed}.rrd")
        observers.append(recorder.attach)
    probe = ModelProbe(cfg)
    result = run(cfg, observers=tuple(observers), probes=(probe.attach,))
    if recorder is not None:
        recorder.close()
    s = result.summary()
    row = {k: s[k] for k in RESULT_FIELDS if k in s}
    row["step_limit"] = cfg.scenario.step_limit
    motivation = result.services.get("motivation")
    if motivation is not None:  # the learnt model, judged on the scenario's test set
        row["model_error"] = model_error(motivation.core.learner, cfg)
        row |= probe.columns(row["model_error"])
    row["settings"] = job.variant
    row["wall_seconds"] = s["wall_seconds"]
    return row, trace


Result = tuple[dict, Trace | None]
OnResult = Callable[[int, dict, Trace | None], None]


def run_matrix(
    jobs: list[Job],
    workers: int | None = None,
    progress: bool = True,
    scheduler: str | None = None,
    on_result: OnResult | None = None,
    worker_timeout: float = 60.0,
) -> list[Result]:
    """All jobs, in parallel, results in job order: in local worker processes, or on the
    Dask distributed cluster whose scheduler is at ``scheduler``. ``on_result(i, row,
    trace)`` is called as each run finishes, in whatever order they do (the experiment
    keeps each at once). On Dask, no worker for ``worker_timeout`` seconds, at the start or
    later, is a ``SchedulerError``."""
    bar = Progress(len(jobs), enabled=progress)
    results: list[Result | None] = [None] * len(jobs)

    def finished(i: int, result: Result) -> None:
        results[i] = result
        if on_result is not None:
            on_result(i, *result)
        bar.tick()

    if scheduler is not None:
        _on_dask(jobs, scheduler, finished, worker_timeout)
    elif (workers or os.cpu_count() or 1) == 1:
        for i, job in enumerate(jobs):
            finished(i, run_job(job))
    else:
        ctx = mp.get_context("spawn")  # no state inherited from the parent: each run starts clean
        with ctx.Pool(workers or os.cpu_count()) as pool:
            for i, result in pool.imap_unordered(_indexed, list(enumerate(jobs)), chunksize=1):
                finished(i, result)
    assert all(r is not None for r in results)
    return [r for r in results if r is not None]


def _indexed(item: tuple[int, Job]) -> tuple[int, Result]:
    return item[0], run_job(item[1])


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


class ClusterLost(SchedulerError):
    """Every worker went; the runs that finished are kept (``--resume``)."""


class WrongCode(RuntimeError):
    """A worker whose curiobot differs from the experiment's refused a run."""


@functools.cache
def code_fingerprint() -> str:
    """A hash of the package's files as installed here — its code, its ``deploy/`` defaults,
    scenarios and worlds (compiled files left out): two machines agree on it only if they
    would run the same thing. The version string would not tell a worker whose installed
    defaults were edited from the client."""
    root = Path(curiobot.__file__).resolve().parent
    digest = hashlib.sha256()
    for folder, dirs, files in sorted(os.walk(root, followlinks=True)):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__" and not d.endswith(".egg-info"))
        for name in sorted(files):
            path = Path(folder) / name
            if path.suffix in COMPILED:
                continue
            digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


POLL = 0.2
"""seconds between looks at a Dask experiment's runs (and whether the cluster has workers)."""
COMPILED = (".pyc", ".so", ".pyd", ".o")
"""file kinds a build makes (the C kernel compiled on each machine): not part of the fingerprint."""


def _where() -> str:
    """This worker's Dask address, or the host's name outside one."""
    try:
        import distributed  # heavy optional: only a run on a Dask worker has one to name

        return f"worker {distributed.get_worker().address}"
    except (ImportError, ValueError):
        return f"host {platform.node()}"


def _worker_code() -> tuple[str, str]:
    return importlib.metadata.version("curiobot"), code_fingerprint()


def _on_dask(jobs: list[Job], address: str, finished: Callable[[int, Result], None], worker_timeout: float) -> None:
    """The jobs as Dask tasks, one per run, named after it (each is a pure function of its
    job: the results are the same whichever worker runs which); ``finished`` as each ends."""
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
            client.wait_for_workers(1, timeout=worker_timeout)
        except (TimeoutError, distributed.TimeoutError):
            raise SchedulerError(
                f"no Dask worker joined the scheduler at {address} within {worker_timeout:g} s"
            ) from None
        try:
            found = client.run(_worker_code)
        except Exception as exc:  # a worker without curiobot cannot even unpickle the question
            raise SchedulerError(f"the Dask workers at {address} cannot run curiobot: {exc}") from None
        ours = _worker_code()
        wrong = sorted(f"{w} (curiobot {v}, files {h[:12]})" for w, (v, h) in found.items() if (v, h) != ours)
        if wrong:
            raise SchedulerError(
                f"workers must run this curiobot ({ours[0]}, files {ours[1][:12]}); other code on {'; '.join(wrong)}"
            )
        # one task a run, named after it (unique to this experiment); a worker that joins
        # later is checked by the task itself; retries=0: a run that fails is an error to see
        token = uuid.uuid4().hex[:8]
        keys = [f"{job.name}-{token}" for job in jobs]
        futures = client.map(run_job, jobs, [ours[1]] * len(jobs), key=keys)
        index = {f.key: i for i, f in enumerate(futures)}
        pending, alone_since = set(futures), None
        try:
            while pending:
                done = {f for f in pending if f.done()}  # the client's own thread keeps their state
                pending -= done
                if not done:
                    time.sleep(POLL)
                for f in done:
                    if f.status != "finished":
                        raise SchedulerError(f"run {jobs[index[f.key]].name} failed on the cluster: {f.exception()}")
                    finished(index[f.key], f.result())
                    f.release()
                if client.nthreads():
                    alone_since = None
                elif alone_since is None:
                    alone_since = time.monotonic()
                elif time.monotonic() - alone_since > worker_timeout:
                    left = len(pending)
                    raise ClusterLost(
                        f"every Dask worker of {address} was lost: none for {worker_timeout:g} s, {left} runs not done"
                    )
        finally:
            if pending:
                client.cancel(list(pending))
