"""``curiobot experiment``: the scenario x condition x seed matrix, its table and plots."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

from curiobot.experiment import plots, tables
from curiobot.experiment.matrix import RESULT_FIELDS, Job, run_matrix
from curiobot.flags import add_config_flag, positive_int, seed_int
from shared.config import CONDITIONS, load_run_config, scenario_names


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
    add_config_flag(p)
    p.add_argument(
        "--plot-condition",
        choices=CONDITIONS,
        default=None,
        help="the condition the gripping and path plots follow (default: intrinsic, as the paper's figures)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_experiment)


def cmd_experiment(args: argparse.Namespace) -> int:
    load_run_config(args.config)  # a bad config file fails here, once, with one line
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
            trace=(s, c) in traced and (seed == args.first_seed or s == "gripping"),
            record_dir=record,
            config=tuple(args.config or ()),
        )
        for s in args.scenarios
        for c in args.conditions
        for seed in seeds
    ]
    if args.seeds < MIN_SEEDS:
        print(
            f"curiobot experiment: warning: {args.seeds} seeds a cell; a verdict on fewer than {MIN_SEEDS} "
            "is not worth much (--seeds 20 for the README's tables)",
            file=sys.stderr,
        )
    results = run_matrix(jobs, args.jobs, progress=not args.quiet)
    rows = [row for row, _ in results]
    with open(out / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=RESULT_FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    summary = tables.markdown(rows, args.scenarios, args.conditions, command=_command(args))
    (out / "summary.md").write_text(summary)
    made = [plots.plot_steps_to_goal(rows, args.scenarios, args.conditions, out)]
    gripping = [trace for job, (_, trace) in zip(jobs, results) if trace is not None and job.scenario == "gripping"]
    if gripping:
        made.append(
            plots.plot_closing(
                gripping, out, f"Closing the gripper over the run (gripping, {shown}, {len(gripping)} seeds)"
            )
        )
    for job, (_, trace) in zip(jobs, results):
        if trace is None or job.seed != args.first_seed:
            continue
        title = f"{job.scenario}, {job.condition}, seed {job.seed}"
        if job.scenario == "gripping":
            made.append(plots.plot_gripping(trace, out, f"Learning progress and gripping ({title})"))
        if job.scenario == "full":
            scen = load_run_config(scenario="full").scenario
            made.append(plots.plot_path(trace, scen.world, scen.goal, out, f"A path in the full scenario ({title})"))
    (out / "cells.json").write_text(json.dumps(tables.cells(rows, args.scenarios, args.conditions), indent=1))
    (out / "experiment.json").write_text(json.dumps(provenance(args), indent=1, default=str) + "\n")
    print(summary)
    for p in made:
        print(f"plot: {p}")
    print(f"results: {out / 'results.csv'}")
    return 0


MIN_SEEDS = 10
"""fewer seeds a cell than this and the command warns that its verdicts are weak."""


def provenance(args: argparse.Namespace) -> dict[str, object]:
    """What made these results: the git commit, the exact command, every resolved setting."""
    root = Path(__file__).resolve().parent.parent.parent
    git = lambda *a: subprocess.run(["git", *a], cwd=root, capture_output=True, text=True).stdout.strip()  # noqa: E731
    return {
        "commit": git("rev-parse", "HEAD") or None,
        "uncommitted_changes": bool(git("status", "--porcelain", "--untracked-files=no")),
        "command": _command(args) + f" --out {args.out}",
        "configuration": {s: dataclasses.asdict(load_run_config(args.config, scenario=s)) for s in args.scenarios},
    }


def _settings(config: list[str] | None, scenario: str) -> dict[str, object]:
    settings = dataclasses.asdict(load_run_config(config, scenario=scenario))
    for per_run in ("seed", "condition"):
        settings.pop(per_run)
    return settings


def _command(args: argparse.Namespace) -> str:
    config = "".join(f" --config {c}" for c in args.config or ())
    return (
        f"curiobot experiment{config} --scenarios {','.join(args.scenarios)} "
        f"--conditions {','.join(args.conditions)} --seeds {args.seeds} --first-seed {args.first_seed}"
    )
