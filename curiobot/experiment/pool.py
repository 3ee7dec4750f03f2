"""``curiobot pool DIR DIR ... --out DIR``: several blocks of one experiment as one.

Research here chooses settings on one block of seeds and reports on others; a verdict on
"40 seeds a cell (two blocks of 20)" needs the blocks' runs in one table. ``pool`` reads
each block's ``results.csv`` (and ``experiment.json``), checks that they are the same
matrix — the same cells (scenario, condition, ``--set`` variant), the same resolved
configuration, no seed run twice — and writes the tables, intervals and comparisons of
``curiobot experiment`` over all their runs: ``results.csv`` (the blocks' rows, in the
experiment's order), ``summary.md``, ``cells.json``, the steps-to-goal plot and
``experiment.json`` (this command, and each block's command and commit). Pooling
seeds 0-19 and 20-39 writes the tables one experiment over seeds 0-39 would (a test).
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import sys
from pathlib import Path

from curiobot.experiment import plots, tables
from curiobot.experiment.matrix import RESULT_FIELDS, write_rows
from curiobot.experiment.model import MODEL_STEPS

INTS: tuple[str, ...] = ("seed", "goal_step", "steps", "step_limit", "collisions", "grips", "regions", "splits")
INTS += ("motor_splits", "stalled_steps", "stalled_on_goal", "goal_room_step", "near_obstacle_steps")
FLOATS = ("greedy_fraction", "min_goal_distance", "model_error", *(f"model_error_{k}" for k in MODEL_STEPS))


class PoolError(Exception):
    """Blocks that cannot be pooled: missing, unreadable, or not the same experiment."""


def typed(row: dict[str, str]) -> dict[str, object]:
    """A results.csv row as the experiment had it in memory (empty: None)."""
    out: dict[str, object] = dict(row)
    for key in (*INTS, *FLOATS):
        if key not in row:
            continue
        text = row[key]
        out[key] = None if text in ("", "None") else (int(text) if key in INTS else float(text))
    if "goal_reached" in row:
        if row["goal_reached"] not in ("True", "False"):
            raise ValueError(f"goal_reached is {row['goal_reached']!r}, not True or False")
        out["goal_reached"] = row["goal_reached"] == "True"
    out["settings"] = row.get("settings") or ""
    return out


def read_block(folder: Path) -> tuple[list[dict], dict]:
    """A block's typed rows and its experiment.json ({} if it has none)."""
    path = folder / "results.csv" if folder.is_dir() else folder
    if not path.is_file():
        raise PoolError(f"{folder}: no results.csv (the --out folder of a curiobot experiment)")
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            missing = [
                k
                for k in ("scenario", "condition", "seed", "goal_reached", "goal_step", "step_limit")
                if k not in (reader.fieldnames or ())
            ]
            if missing:
                raise PoolError(f"{path}: not an experiment's results.csv (no {', '.join(missing)} column)")
            rows = [typed(r) for r in reader]
    except (ValueError, UnicodeDecodeError, csv.Error) as exc:
        raise PoolError(f"{path}: unreadable row ({exc})") from None
    if not rows:
        raise PoolError(f"{path}: no runs")
    meta_path = path.parent / "experiment.json"
    try:
        meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
    except (ValueError, UnicodeDecodeError) as exc:
        raise PoolError(f"{meta_path}: unreadable ({exc})") from None
    return rows, meta


def split_settings(spec: str) -> tuple[str, set[str]]:
    """``DIR@KEY=VALUE;...`` (``tradeoff``, ``compare``): the part before the ``@`` and the
    settings a cell must have (none without an ``@``)."""
    before, _, wanted = spec.partition("@")
    return before, {kv for kv in wanted.split(";") if kv}


def with_settings(rows: list[dict], wanted: set[str]) -> list[dict]:
    """The rows whose ``--set`` variant has every ``KEY=VALUE`` of ``wanted`` (spelt as
    results.csv spells them)."""
    return [r for r in rows if wanted <= set(str(r["settings"]).split(";"))]


def _in_order(values: list[str]) -> list[str]:
    return list(dict.fromkeys(values))


def pool(folders: list[Path]) -> tuple[list[dict], list[dict], list[str]]:
    """The pooled rows in the experiment's order (scenario, condition, variant, seed), each
    block's provenance (folder, command, commit) and warnings (blocks from different
    commits); PoolError if the blocks are not one matrix."""
    blocks = [(f, *read_block(f)) for f in folders]
    first, first_rows, first_meta = blocks[0]
    cells = sorted({(r["scenario"], r["condition"], r["settings"]) for r in first_rows})
    seen: dict[tuple, Path] = {}
    warnings = []
    for folder, rows, meta in blocks:
        mine = sorted({(r["scenario"], r["condition"], r["settings"]) for r in rows})
        if mine != cells:
            extra = set(mine) ^ set(cells)
            raise PoolError(f"{folder} and {first} hold different cells (e.g. {sorted(extra)[0]}): not one experiment")
        if meta.get("configuration") != first_meta.get("configuration"):
            raise PoolError(f"{folder} and {first} ran with different configurations: not one experiment")
        if meta.get("commit") != first_meta.get("commit"):
            warnings.append(f"{folder} was run at commit {meta.get('commit')}, {first} at {first_meta.get('commit')}")
        for r in rows:
            key = (r["scenario"], r["condition"], r["settings"], r["seed"])
            if key in seen:
                raise PoolError(
                    f"seed {r['seed']} of {r['scenario']}/{r['condition']} is in both {seen[key]} and {folder}"
                )
            seen[key] = folder
    rows = [r for _, block, _ in blocks for r in block]
    scenarios = _in_order([r["scenario"] for r in first_rows])
    conditions = _in_order([r["condition"] for r in first_rows])
    variants = _in_order([r["settings"] for r in first_rows])
    order = {
        (s, c, v): i for i, (s, c, v) in enumerate((s, c, v) for s in scenarios for c in conditions for v in variants)
    }
    rows.sort(key=lambda r: (order[(r["scenario"], r["condition"], r["settings"])], r["seed"]))
    sources = [
        {"folder": str(f), "command": meta.get("command"), "commit": meta.get("commit")} for f, _, meta in blocks
    ]
    return rows, sources, warnings


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "pool",
        help="pool blocks of one experiment (other seeds) into one table",
        description="Pool the results of several `curiobot experiment` folders — the same matrix on other "
        "seeds — into one summary with intervals over all their runs.",
    )
    p.add_argument("blocks", nargs="+", metavar="DIR", help="an experiment's --out folder (two or more)")
    p.add_argument("--out", required=True, help="folder for the pooled results.csv, summary.md, cells.json, plot")
    p.add_argument("--quiet", action="store_true", help="write the files, print only where they are")
    p.set_defaults(func=cmd_pool)


def cmd_pool(args: argparse.Namespace) -> int:
    if len(args.blocks) < 2:
        print("curiobot pool: error: give two or more experiment folders", file=sys.stderr)
        return 2
    try:
        rows, sources, warnings = pool([Path(b) for b in args.blocks])
    except PoolError as exc:
        print(f"curiobot pool: error: {exc}", file=sys.stderr)
        return 2
    for w in warnings:
        print(f"curiobot pool: warning: {w}", file=sys.stderr)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_rows(out / "results.csv", rows, RESULT_FIELDS)
    scenarios = _in_order([r["scenario"] for r in rows])
    conditions = _in_order([r["condition"] for r in rows])
    variants = tuple(_in_order([r["settings"] for r in rows]))
    shown = tables.labelled(rows)
    labels = [tables.label(c, v) for c in conditions for v in variants]
    seeds = sorted({r["seed"] for r in rows})
    command = "curiobot pool " + " ".join(shlex.quote(b) for b in args.blocks) + f" --out {shlex.quote(args.out)}"
    summary = tables.markdown(shown, scenarios, conditions, command=command, variants=variants)
    summary = summary.replace("\n\n", f"\n\n{len(seeds)} seeds a cell ({_ranges(seeds)}).\n\n", 1)
    (out / "summary.md").write_text(summary)
    (out / "cells.json").write_text(json.dumps(tables.cells(shown, scenarios, labels), indent=1))
    provenance = {"command": command, "seeds": seeds, "blocks": sources}
    (out / "experiment.json").write_text(json.dumps(provenance, indent=1) + "\n")
    made = [plots.plot_steps_to_goal(shown, scenarios, labels, out), plots.plot_goal_room(shown, labels, out)]
    made.append(plots.plot_tradeoff_of(rows, out))
    if not args.quiet:
        print(summary)
    for plot in made:
        if plot is not None:
            print(f"plot: {plot}")
    print(f"results: {out / 'results.csv'}")
    return 0


def _ranges(seeds: list[int]) -> str:
    """1, 2, 3, 7 -> "seeds 1-3, 7"."""
    parts, start = [], seeds[0]
    for i, a in enumerate(seeds):
        if i + 1 == len(seeds) or seeds[i + 1] != a + 1:
            parts.append(f"{start}-{a}" if a != start else f"{a}")
            if i + 1 < len(seeds):
                start = seeds[i + 1]
    return "seeds " + ", ".join(parts)
