"""The ``curiobot`` command: one entry point, a sub-command per job.

Every bad argument ends in one line on stderr (``curiobot <cmd>: error: ...``) and
exit status 2; ``--help`` on any sub-command explains its flags.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import sys

from curiobot.benchmarks import command as bench
from curiobot.commands import chaos, report, secure, service, topic, tutor, up
from curiobot.commands.flags import Parser, add_run_flags, run_config
from curiobot.experiment import command as experiment
from curiobot.experiment import compare, model, pool, tradeoff
from curiobot.runner import run
from curiobot.shared.config import ConfigError


def cmd_run(args: argparse.Namespace) -> int:
    cfg = run_config(args)
    summary = run(cfg, args.steps).summary()
    if args.json:
        print(json.dumps(summary))
    else:
        width = max(map(len, summary))
        for key, value in summary.items():
            print(f"{key:<{width}}  {value}")
    return 0


def build_parser() -> Parser:
    parser = Parser(prog="curiobot", description="Curiosity-driven robot learning over zenoh.")
    parser.add_argument("--version", action="version", version=f"curiobot {importlib.metadata.version('curiobot')}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    p = sub.add_parser("run", help="one in-process run of the whole loop; prints a summary")
    add_run_flags(p)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=cmd_run)
    for module in (
        bench,
        service,
        up,
        report,
        tutor,
        topic,
        experiment,
        pool,
        compare,
        tradeoff,
        model,
        secure,
        chaos,
    ):
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # as given (`up --detach` runs it again)
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"curiobot {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `curiobot report … | head`: the reader left, not an error
        # what is still buffered for the closed pipe goes nowhere, at exit too (Python's recipe)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        if exc.filename is None:  # not about a file: a bug to see whole
            raise
        print(f"curiobot {args.command}: error: {exc.filename}: {exc.strerror}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
