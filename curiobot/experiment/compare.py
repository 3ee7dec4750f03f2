"""``curiobot compare BASE OTHER``: one cell of an experiment against a cell of another.

``curiobot experiment`` compares the cells of one matrix; a setting measured in its own
folder is often to be held against a baseline measured in another, on the same seeds
(issue 11's curiosity against the paper's random actions). Each side is
``CONDITION:DIR[@SETTINGS]``: the runs of that condition in an experiment's or pool's
folder, only those whose ``--set`` variant has every ``KEY=VALUE`` of SETTINGS (``;``
between them, spelt as results.csv spells them, as for ``curiobot tradeoff``). For each
scenario both sides ran, it prints the lines the experiment's summary prints for a pair:
the steps to the goal, the success rate and the exploration columns, each difference
(OTHER minus BASE) with its bootstrap 95% interval.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from curiobot.experiment import tables
from curiobot.experiment.pool import PoolError, read_block, split_settings, with_settings
from curiobot.shared.config import CONDITIONS


def side(spec: str) -> tuple[str, list[dict], str]:
    """(condition, its runs, a name for them) of ``CONDITION:DIR[@SETTINGS]``."""
    condition, sep, rest = spec.partition(":")
    if not sep or condition not in CONDITIONS:
        raise PoolError(f"{spec}: expected CONDITION:DIR[@SETTINGS], CONDITION one of {', '.join(CONDITIONS)}")
    folder, settings = split_settings(rest)
    wanted = ";".join(sorted(settings))
    rows = with_settings([r for r in read_block(Path(folder))[0] if r["condition"] == condition], settings)
    if not rows:
        have = f" with the settings {wanted}" if settings else ""
        raise PoolError(f"{folder}: no {condition} runs{have}")
    variants = sorted({str(r["settings"]) for r in rows})
    if len(variants) > 1:
        raise PoolError(
            f"{folder}: {condition}{' @' + wanted if wanted else ''} matches {len(variants)} cells; name one with @KEY=VALUE;..."
        )
    return condition, rows, f"{tables.label(condition, variants[0])} ({folder})"


def compare(base: str, other: str, scenarios: tuple[str, ...] = ()) -> list[str]:
    """The summary's lines for OTHER against BASE in each scenario both ran (or those named)."""
    _, a, a_name = side(base)
    _, b, b_name = side(other)
    ran = [s for s in dict.fromkeys(r["scenario"] for r in a) if any(r["scenario"] == s for r in b)]
    chosen = [s for s in ran if not scenarios or s in scenarios]
    if not chosen:
        raise PoolError(f"no scenario{' of ' + ', '.join(scenarios) if scenarios else ''} has runs on both sides")
    out = []
    for scenario in chosen:
        sa = [r for r in a if r["scenario"] == scenario]
        sb = [r for r in b if r["scenario"] == scenario]
        seeds_a, seeds_b = sorted(r["seed"] for r in sa), sorted(r["seed"] for r in sb)
        same = "the same seeds" if seeds_a == seeds_b else "other seeds"
        out.append(f"### {scenario} ({len(sa)} and {len(sb)} runs, {same})")
        out += tables.comparison(a_name, sa, b_name, sb)
    return out


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "compare",
        help="one cell of an experiment against a cell of another, with intervals",
        description="Compare the runs of one (condition, --set variant) cell of a `curiobot experiment` or "
        "`curiobot pool` folder with another's: steps to the goal, success and exploration, each difference "
        "(OTHER minus BASE) with a bootstrap 95% interval.",
    )
    for name in ("base", "other"):
        p.add_argument(
            name,
            metavar=f"{name.upper()}",
            help="CONDITION:DIR[@KEY=VALUE;...], e.g. random:docs/results-own/seeds-0-39",
        )
    p.add_argument("--scenarios", default="", help="only these scenarios, comma-separated (default: all both ran)")
    p.set_defaults(func=cmd_compare)


def cmd_compare(args: argparse.Namespace) -> int:
    try:
        lines = compare(args.base, args.other, tuple(s for s in args.scenarios.split(",") if s))
    except PoolError as exc:
        print(f"curiobot compare: error: {exc}", file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0
