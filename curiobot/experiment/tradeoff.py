"""``curiobot tradeoff [NAME=]DIR ... --out FILE.png``: exploration against stalls, cell by cell.

Issue 11 asks two things of curiosity in the full scenario that pull apart: explore more
than chance (enter the goal object's room) and stall against walls no more than twice as
often as chance. Each setting measured answers both, in its own experiment folder; this
command puts every (condition, ``--set`` variant) cell of several folders on one plot —
the share of runs that entered the goal's room against the stalled steps a run, each
with a bootstrap 95% interval over the runs — and prints the same as a table (or JSON).
A folder may be named for the legend (``NAME=DIR``); by default its name, or its
parent's with it when it is a block of seeds (``results-hold/seeds-0-39``). ``DIR@SETTINGS``
draws only the cells whose ``--set`` variant has every ``KEY=VALUE`` of SETTINGS (``;``
between them, spelt as results.csv spells them), so one cell of a large sweep can stand
beside the others.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from curiobot.experiment import plots
from curiobot.experiment.pool import PoolError, read_block, split_settings, with_settings


def _name(spec: str) -> tuple[str, Path, set[str]]:
    """(legend name, folder, the KEY=VALUE settings a drawn cell must have) of a folder's spec."""
    spec, settings = split_settings(spec)
    name, sep, folder = spec.partition("=")
    if sep:
        return name, Path(folder), settings
    path = Path(spec)
    return (f"{path.parent.name}/{path.name}" if path.name.startswith("seeds") else path.name), path, settings


def points(specs: list[str], scenario: str = "full", conditions: tuple[str, ...] = ()) -> list[dict]:
    """A point per (folder, condition, variant) cell with runs of ``scenario``: the share
    of runs that entered the goal's room and the mean stalled steps a run (and those not
    against the goal object, where the folder has them), with 95% intervals. A cell whose
    runs are those of an earlier point (random ignores the motivation settings) is named
    in that point's ``same_runs`` instead of drawn again."""
    out: list[dict] = []
    for spec in specs:
        name, folder, wanted = _name(spec)
        rows = [r for r in read_block(folder)[0] if r["scenario"] == scenario]
        rows = with_settings(rows, wanted)
        if not rows and wanted:
            raise PoolError(f"{folder}: no {scenario} cell has the settings {';'.join(sorted(wanted))}")
        missing = [k for k in ("goal_room_step", "stalled_steps") if rows and k not in rows[0]]
        if missing:
            raise PoolError(f"{folder}: its results.csv has no {' or '.join(missing)} column (an older experiment)")
        plots.add_points(out, rows, name, conditions)
    for p in out:
        del p["_runs"]
    return out


def markdown(pts: list[dict]) -> str:
    lines = [
        "| folder | cell | runs | entered the goal's room [95% CI] | stalled steps a run [95% CI] "
        "| not against the object | the same runs |",
        "|---|---|---:|---:|---:|---:|---|",
    ]
    for p in pts:
        (glo, ghi), (slo, shi) = p["goal_room_ci"], p["stalled_ci"]
        elsewhere = "" if p["stalled_elsewhere"] is None else f"{p['stalled_elsewhere']:.0f}"
        lines.append(
            f"| {p['folder']} | {p['cell']} | {p['runs']} | {p['goal_room']:.0%} [{glo:.0%}, {ghi:.0%}] "
            f"| {p['stalled']:.0f} [{slo:.0f}, {shi:.0f}] | {elsewhere} | {'; '.join(p['same_runs'])} |"
        )
    return "\n".join(lines)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tradeoff",
        help="plot exploration against stalls for every cell of several experiments",
        description="Put every (condition, --set variant) cell of several `curiobot experiment` or `curiobot pool` "
        "folders on one plot: the share of runs that entered the goal object's room against the stalled steps "
        "a run, with bootstrap 95% intervals; and print them as a table.",
    )
    p.add_argument(
        "folders",
        nargs="+",
        metavar="[NAME=]DIR[@SETTINGS]",
        help="an experiment's or pool's --out folder; @KEY=VALUE;... draws only the cells with those settings",
    )
    p.add_argument("--out", required=True, metavar="FILE.png", help="the plot to write")
    p.add_argument("--scenario", default="full", help="the scenario whose runs are plotted (default: full)")
    p.add_argument("--conditions", default="", help="only these conditions, comma-separated (default: all)")
    p.add_argument("--json", action="store_true", help="print the points as JSON instead of a table")
    p.set_defaults(func=cmd_tradeoff)


def cmd_tradeoff(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.suffix.lower() != ".png":
        print(f"curiobot tradeoff: error: --out {args.out}: give a .png file", file=sys.stderr)
        return 2
    conditions = tuple(c for c in args.conditions.split(",") if c)
    try:
        pts = points(args.folders, args.scenario, conditions)
    except PoolError as exc:
        print(f"curiobot tradeoff: error: {exc}", file=sys.stderr)
        return 2
    if not pts:
        print(
            f"curiobot tradeoff: error: no {args.scenario} runs of those conditions in these folders", file=sys.stderr
        )
        return 2
    out.parent.mkdir(parents=True, exist_ok=True)
    plots.plot_tradeoff(pts, out, args.scenario)
    print(json.dumps(pts, indent=1) if args.json else markdown(pts))
    print(f"plot: {out}", file=sys.stderr if args.json else sys.stdout)
    return 0
