"""``curiobot report RRD``: summarise a recording offline and write PNG plots."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from curiobot.services.recorder import plots
from curiobot.services.recorder.reader import RecordingError, load, summarise


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="summarise a recording (.rrd) offline and plot it")
    p.add_argument("rrd", help="path to a recording, e.g. runs/current/recording.rrd")
    p.add_argument("--out", default=None, help="folder for the PNG plots (default: <rrd folder>/report)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=cmd_report)


def cmd_report(args: argparse.Namespace) -> int:
    try:
        rec = load(args.rrd)
    except RecordingError as exc:
        print(f"curiobot report: error: {exc}", file=sys.stderr)
        return 2
    summary = summarise(rec)
    out = Path(args.out) if args.out else Path(args.rrd).resolve().parent / "report"
    summary["plots"] = [
        str(p) for p in (plots.plot_lp(rec, out), plots.plot_rewards(rec, out), plots.plot_path(rec, out))
    ]
    if args.json:
        print(json.dumps(summary))
        return 0
    width = max(map(len, summary))
    for key, value in summary.items():
        if key == "rewards":
            for kind, figs in value.items():
                print(f"{'reward ' + kind:<{width}}  {figs['events']} events, total {figs['total']:+.3f}")
        elif key == "plots":
            for p in value:
                print(f"{'plot':<{width}}  {p}")
        else:
            print(f"{key:<{width}}  {value}")
    return 0
