"""The ``curiobot`` command: one entry point, a sub-command per job.

Every bad argument ends in one line on stderr (``curiobot <cmd>: error: ...``) and
exit status 2; ``--help`` on any sub-command explains its flags.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
from collections.abc import Sequence
from typing import Any

from curiobot.commands.flags import Parser, add_run_flags, run_config
from curiobot.shared.config import ConfigError

COMMANDS: dict[str, tuple[str, ...]] = {
    "curiobot.benchmarks.command": ("bench",),
    "curiobot.commands.service": ("service",),
    "curiobot.commands.up": ("up", "status", "down"),
    "curiobot.commands.report": ("report",),
    "curiobot.commands.tutor": ("tutor",),
    "curiobot.commands.topic": ("topic",),
    "curiobot.experiment.command": ("experiment",),
    "curiobot.experiment.pool": ("pool",),
    "curiobot.experiment.compare": ("compare",),
    "curiobot.experiment.tradeoff": ("tradeoff",),
    "curiobot.experiment.model": ("model-set",),
    "curiobot.commands.secure": ("secure",),
    "curiobot.commands.chaos": ("chaos",),
}
"""the module that registers each sub-command (``register(sub)``), in the order ``--help``
lists them after ``run``. Only the module of the sub-command asked for is imported: every
one of them took a command 1.2 s of imports (the benchmarks', the tutor screen's), and a
process set starts eight (``python -m curiobot service …``)."""


class _Version(argparse.Action):
    """``--version``, looked up only when asked for (``importlib.metadata`` costs a start ~0.1 s)."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kw: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kw)

    def __call__(self, parser: argparse.ArgumentParser, *_: Any) -> None:
        print(f"curiobot {importlib.import_module('importlib.metadata').version('curiobot')}")
        parser.exit()


def cmd_run(args: argparse.Namespace) -> int:
    cfg = run_config(args)  # a bad setting is its one line before the loop's modules load
    summary = importlib.import_module("curiobot.runner").run(cfg, args.steps).summary()
    if args.json:
        print(json.dumps(summary))
    else:
        width = max(map(len, summary))
        for key, value in summary.items():
            print(f"{key:<{width}}  {value}")
    return 0


def build_parser(argv: Sequence[str] | None = None) -> Parser:
    """The whole command line, or with ``argv`` only what its sub-command needs: a name
    ``COMMANDS`` knows registers its own module alone, anything else (``--help``, a typo)
    every module, so the top level's help and errors list every sub-command."""
    parser = Parser(prog="curiobot", description="Curiosity-driven robot learning over zenoh.")
    parser.add_argument("--version", action=_Version, help="show the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    asked = _command_in(argv)
    if argv is not None and list(argv[:1]) == ["--version"]:
        return parser  # nothing else is read
    if asked in (None, "run"):
        p = sub.add_parser("run", help="one in-process run of the whole loop; prints a summary")
        add_run_flags(p)
        p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
        p.set_defaults(func=cmd_run)
    for module, names in COMMANDS.items():
        if asked is None or asked in names:
            importlib.import_module(module).register(sub)
    return parser


def _command_in(argv: Sequence[str] | None) -> str | None:
    """The sub-command ``argv`` names, if it is one (its first word: the top level takes
    only ``-h`` and ``--version`` before it); None for none or an unknown one."""
    first = argv[0] if argv else None
    known = {"run", *(name for names in COMMANDS.values() for name in names)}
    return first if first in known else None


def main(argv: list[str] | None = None) -> int:
    parser = build_parser(sys.argv[1:] if argv is None else argv)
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
