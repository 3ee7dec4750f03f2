"""``curiobot experiment``: the scenario x condition x seed matrix, its table and plots."""

from __future__ import annotations

import argparse
import dataclasses
import importlib.metadata
import itertools
import json
import platform
import re
import shlex
import subprocess
import sys
from pathlib import Path

from curiobot.commands.flags import add_config_flag, positive_float, positive_int, seed_int
from curiobot.experiment import events, plots, tables
from curiobot.experiment.matrix import (
    RESULT_FIELDS,
    TIMING_FIELDS,
    ClusterLost,
    Job,
    SchedulerError,
    Trace,
    code_fingerprint,
    run_matrix,
    write_rows,
)
from curiobot.shared.config import CONDITIONS, ConfigError
from curiobot.shared.lazy import installed
from curiobot.shared.loading import load_run_config, scenario_names, toml_value


def _names(allowed: list[str] | tuple[str, ...], what: str):
    def parse(text: str) -> list[str]:
        names = [n.strip() for n in text.split(",") if n.strip()]
        bad = [n for n in names if n not in allowed]
        if not names or bad:
            raise argparse.ArgumentTypeError(
                f"unknown {what} {', '.join(bad) or '(none)'} (choose from {', '.join(allowed)})"
            )
        return names

    return parse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("experiment", help="run the paper's experiment matrix in parallel; table + plots")
    p.add_argument(
        "--scenarios",
        type=_names(scenario_names(), "scenario"),
        default=["reach_goal", "full"],
        help="comma-separated (default reach_goal,full)",
    )
    p.add_argument(
        "--conditions",
        type=_names(CONDITIONS, "condition"),
        default=["intrinsic", "extrinsic", "interactive"],
        help="comma-separated",
    )
    p.add_argument("--seeds", type=positive_int, default=20, help="seeds per cell (default 20)")
    p.add_argument("--first-seed", type=seed_int, default=0, help="first seed (default 0)")
    p.add_argument("--out", default="out/experiment", help="output folder (default out/experiment)")
    p.add_argument("--jobs", type=positive_int, default=None, help="worker processes (default: one per core)")
    p.add_argument("--record", action="store_true", help="also write an .rrd per run under OUT/recordings")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="run on this Dask distributed cluster (e.g. tcp://10.0.0.5:8786; its workers need curiobot "
        "installed) instead of local processes; the same results.csv",
    )
    add_config_flag(p, sweep=True)
    p.add_argument(
        "--plot-condition",
        choices=CONDITIONS,
        default=None,
        help="the condition the gripping and path plots follow (default: intrinsic, as the paper's figures)",
    )
    p.add_argument(
        "--worker-timeout",
        type=positive_float,
        default=60.0,
        metavar="SECONDS",
        help="--scheduler: how long the cluster may be without a worker, at the start or later, before the "
        "experiment stops with what it has (default 60)",
    )
    p.add_argument(
        "--resume",
        metavar="OUT",
        default=None,
        help="finish the interrupted experiment in OUT: its matrix and settings as it recorded them, only the "
        "runs not yet in OUT/runs.jsonl run (where and how fast, from this command's --jobs or --scheduler)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_experiment)


RUNS_FILE = "runs.jsonl"
"""each finished run as it finishes: its name, results row and trace (``--resume`` reads it)."""
MATRIX_ARGS = ("scenarios", "conditions", "seeds", "first_seed", "config", "set", "plot_condition", "record")
"""what an experiment is (experiment.json's ``arguments``): a resume takes these from there."""


def variants(sets: list[tuple[str, list[object]]] | None) -> list[tuple[tuple[str, object], ...]]:
    """Every combination of the ``--set`` values, in the order given: the sweep's cells."""
    if not sets:
        return [()]
    keys = [k for k, _ in sets]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"--set {next(k for k in keys if keys.count(k) > 1)} is given twice")
    return [tuple(zip(keys, combo)) for combo in itertools.product(*(values for _, values in sets))]


def cmd_experiment(args: argparse.Namespace) -> int:
    done: dict[str, tuple[dict, Trace | None]] = {}
    if args.resume is not None:
        args, done = _resume(args)
    cells_of_sweep = variants(args.set)
    for v in cells_of_sweep:  # a bad config file or setting fails here, once, with one line
        load_run_config(args.config, settings=dict(v))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    record = str(out / "recordings") if args.record else None
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    # the plots follow one condition: intrinsic, as in the paper's figures, if it runs; the
    # gripping plots trace every seed of it (closing frequency across runs), the others the first
    shown = args.plot_condition or ("intrinsic" if "intrinsic" in args.conditions else args.conditions[0])
    traced = {(s, shown) for s in args.scenarios}
    jobs = [
        Job(
            s,
            c,
            seed,
            trace=(s, c) in traced and i == 0 and (seed == args.first_seed or s == "gripping"),
            record_dir=record,
            config=tuple(args.config or ()),
            settings=v,
        )
        for s in args.scenarios
        for c in args.conditions
        for i, v in enumerate(cells_of_sweep)
        for seed in seeds
    ]
    if args.seeds < MIN_SEEDS:
        print(
            f"curiobot experiment: warning: {args.seeds} seeds a cell; a verdict on fewer than {MIN_SEEDS} "
            "is not worth much (--seeds 20 for the results pages)",
            file=sys.stderr,
        )
    jobs = [job.resolved() for job in jobs]  # every run's whole configuration, resolved here, sent as data
    made_by = json.loads(json.dumps(provenance(args), default=str))  # as the file will hold it
    if done and made_by["configuration"] != json.loads((out / "experiment.json").read_text())["configuration"]:
        raise ConfigError(f"--resume {out}: its runs were made with another configuration than its files give now")
    (out / "experiment.json").write_text(json.dumps(made_by, indent=1) + "\n")
    todo = [job for job in jobs if job.name not in done]
    results = dict(done)
    torn = bool(done) and not (out / RUNS_FILE).read_bytes().endswith(b"\n")  # stopped in the middle of a line
    with open(out / RUNS_FILE, "a" if done else "w") as journal:
        journal.write("\n" if torn else "")

        def keep(i: int, row: dict, trace: Trace | None) -> None:  # as each run finishes: an interruption loses no run
            results[todo[i].name] = (row, trace)
            line = {"run": todo[i].name, "row": row, "trace": trace.to_json() if trace else None}
            journal.write(json.dumps(line) + "\n")
            journal.flush()

        if done:
            print(f"curiobot experiment: resuming {out}: {len(done)} runs done, {len(todo)} to go", file=sys.stderr)
        try:
            if todo:
                run_matrix(todo, args.jobs, not args.quiet, args.scheduler, keep, args.worker_timeout)
        except SchedulerError as exc:
            finished = len(results)
            if finished == len(done) and not isinstance(exc, ClusterLost):
                raise  # nothing ran: nothing to resume
            raise SchedulerError(
                f"{exc}; the {finished} runs finished are kept in {out / RUNS_FILE}: "
                f"curiobot experiment --resume {out} runs the other {len(jobs) - finished}"
            ) from None
    results_in_order = [results[job.name] for job in jobs]
    rows = [row for row, _ in results_in_order]
    for name, fields in (("results.csv", RESULT_FIELDS), ("timings.csv", TIMING_FIELDS)):
        write_rows(out / name, rows, fields)
    names = tuple(Job("", "", 0, settings=v).variant for v in cells_of_sweep)
    shown_rows = tables.labelled(rows)
    labels = [tables.label(c, v) for c in args.conditions for v in names]
    summary = tables.markdown(shown_rows, args.scenarios, args.conditions, command=_command(args), variants=names)
    (out / "summary.md").write_text(summary)
    (out / "cells.json").write_text(json.dumps(tables.cells(shown_rows, args.scenarios, labels), indent=1))
    gripping = [
        trace for job, (_, trace) in zip(jobs, results_in_order) if trace is not None and job.scenario == "gripping"
    ]
    if gripping:  # Fig. 2's figures are data: written with or without the plots
        found = events.lp_around_grips(gripping)
        limit = min(int(r["step_limit"]) for r in rows if r["scenario"] == "gripping")  # every run's thirds
        closing = events.closing_rise(gripping, limit)
        fig2 = {"condition": shown, **found, "closing": closing}
        (out / "fig2.json").write_text(json.dumps(fig2, indent=1) + "\n")
        summary += f"\n### Fig. 2: learning progress around grips ({shown})\n\n{events.verdict(found)}\n"
        summary += f"\n### Fig. 2: closing the gripper, early and late ({shown})\n\n{events.closing_verdict(closing)}\n"
        (out / "summary.md").write_text(summary)
    if not installed("matplotlib"):
        print(
            "curiobot experiment: no plots: matplotlib is not installed (pip install 'curiobot[viz]')", file=sys.stderr
        )
        print(summary)
        print(f"results: {out / 'results.csv'}")
        return 0
    made = [plots.plot_steps_to_goal(shown_rows, args.scenarios, labels, out)]
    made += [p for p in (plots.plot_goal_room(shown_rows, labels, out), plots.plot_tradeoff_of(rows, out)) if p]
    made += [p for p in (plots.plot_model_error(shown_rows, args.scenarios, labels, out),) if p]
    if gripping:
        title = f"Closing the gripper over the run (gripping, {shown}, {len(gripping)} seeds)"
        made.append(plots.plot_closing(gripping, out, title))
        title = f"LP of the grip's cell around grips (gripping, {shown}, {len(gripping)} seeds)"
        made.append(plots.plot_grip_lp(events.triggered_average(gripping), out, title))
    for job, (_, trace) in zip(jobs, results_in_order):
        if trace is None or job.seed != args.first_seed:
            continue
        title = f"{job.scenario}, {job.condition}, seed {job.seed}"
        if job.scenario == "gripping":
            made.append(plots.plot_gripping(trace, out, f"Learning progress and gripping ({title})"))
        if job.scenario == "full":
            scen = load_run_config(scenario="full").scenario
            made.append(plots.plot_path(trace, scen.world, scen.goal, out, f"A path in the full scenario ({title})"))
    print(summary)
    for p in made:
        print(f"plot: {p}")
    print(f"results: {out / 'results.csv'}")
    return 0


def _resume(args: argparse.Namespace) -> tuple[argparse.Namespace, dict[str, tuple[dict, Trace | None]]]:
    """The interrupted experiment in ``args.resume``: its own arguments (this command's say
    only where and how to run) and the runs it finished, by name. One-line errors when it is
    not one, or its code is not this one."""
    out = Path(args.resume)
    try:
        record = json.loads((out / "experiment.json").read_text())
        arguments = record["arguments"]
        lines = (out / RUNS_FILE).read_text().splitlines()
    except (OSError, ValueError, KeyError) as exc:
        raise ConfigError(f"--resume {out}: not an experiment's folder ({exc})") from None
    if record.get("code") != code_fingerprint():
        raise ConfigError(f"--resume {out}: its runs were made by other curiobot code (files {record.get('code')})")
    done = {}
    for line in lines:
        try:
            run = json.loads(line)
        except ValueError:  # the line being written when it stopped
            continue
        done[run["run"]] = (run["row"], Trace.from_json(run["trace"]) if run["trace"] else None)
    merged = argparse.Namespace(**{**vars(args), **{k: arguments[k] for k in MATRIX_ARGS}, "out": str(out)})
    merged.set = [(k, list(v)) for k, v in merged.set or ()]
    return merged, done


MIN_SEEDS = 10
"""fewer seeds a cell than this and the command warns that its verdicts are weak."""


def dependency_versions() -> dict[str, str | None]:
    """The installed version of every distribution curiobot requires (its extras' included;
    None: not installed), so a result names the numpy, zenoh or Dask it was made with."""
    out: dict[str, str | None] = {}
    for requirement in importlib.metadata.requires("curiobot") or []:
        name = re.split(r"[\s<>=!~;\[(]", requirement, maxsplit=1)[0]
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return dict(sorted(out.items()))


def provenance(args: argparse.Namespace) -> dict[str, object]:
    """What made these results: the git commit, the exact command, every resolved setting."""
    root = Path(__file__).resolve().parent.parent.parent

    def git(*a: str) -> str:
        # an installed wheel has no checkout: then its version is the provenance
        if not (root / ".git").exists():
            return ""
        try:
            return subprocess.run(["git", *a], cwd=root, capture_output=True, text=True).stdout.strip()
        except OSError:
            return ""

    return {
        "version": importlib.metadata.version("curiobot"),
        "code": code_fingerprint(),
        # the files by absolute path: a resume may start from another directory
        "arguments": {k: getattr(args, k) for k in MATRIX_ARGS}
        | {"config": [str(Path(c).resolve()) for c in args.config or ()]},
        "python": platform.python_version(),
        "dependencies": dependency_versions(),
        "commit": git("rev-parse", "HEAD") or None,
        "uncommitted_changes": bool(git("status", "--porcelain", "--untracked-files=no")),
        "command": _command(args) + f" --out {args.out}",
        "scheduler": args.scheduler,
        "configuration": {s: dataclasses.asdict(load_run_config(args.config, scenario=s)) for s in args.scenarios},
        "sweep": {k: values for k, values in args.set or ()},
    }


def _settings(config: list[str] | None, scenario: str) -> dict[str, object]:
    settings = dataclasses.asdict(load_run_config(config, scenario=scenario))
    for per_run in ("seed", "condition"):
        settings.pop(per_run)
    return settings


def _command(args: argparse.Namespace) -> str:
    config = "".join(f" --config {c}" for c in args.config or ())
    config += "".join(
        " --set " + shlex.quote(f"{k}={','.join(toml_value(v) for v in values)}") for k, values in args.set or ()
    )
    shown = f" --plot-condition {args.plot_condition}" if args.plot_condition else ""
    return (
        f"curiobot experiment{config} --scenarios {','.join(args.scenarios)} "
        f"--conditions {','.join(args.conditions)} --seeds {args.seeds} --first-seed {args.first_seed}{shown}"
    )
