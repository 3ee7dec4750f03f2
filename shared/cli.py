"""The ``curiobot`` command: one entry point, a sub-command per job.

Every bad argument ends in one line on stderr (``curiobot <cmd>: error: ...``) and
exit status 2; ``--help`` on any sub-command explains its flags.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable

from shared.config import CONDITIONS, ConfigError, load_run_config, scenario_names


class Parser(argparse.ArgumentParser):
    """argparse, but an error is one line, not the usage block."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _whole_number(text: str, minimum: int, complaint: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(complaint.format(value))
    return value


def positive_int(text: str) -> int:
    return _whole_number(text, 1, "{} must be at least 1")


def seed_int(text: str) -> int:
    return _whole_number(text, 0, "seed {} must be 0 or more")


def add_run_flags(p: argparse.ArgumentParser, steps_help: str = "world steps (default: the scenario's limit)") -> None:
    p.add_argument("--scenario", choices=scenario_names(), default=None, help="scenario file in deploy/scenarios")
    p.add_argument("--condition", choices=CONDITIONS, default=None, help="reward setting or baseline")
    p.add_argument("--steps", type=positive_int, default=None, help=steps_help)
    p.add_argument("--seed", type=seed_int, default=None, help="run seed (every random draw derives from it)")
    p.add_argument("--config", default=None, help="run configuration TOML (default: deploy/curiobot.toml)")


def cmd_run(args: argparse.Namespace) -> int:
    from shared.runner import run

    cfg = load_run_config(args.config, scenario=args.scenario, condition=args.condition, seed=args.seed)
    summary = run(cfg, args.steps).summary()
    if args.json:
        print(json.dumps(summary))
    else:
        width = max(map(len, summary))
        for key, value in summary.items():
            print(f"{key:<{width}}  {value}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from shared.bench import BENCHES, print_report

    names = list(BENCHES) if args.name == "all" else [args.name]
    results = {}
    for name in names:
        results[name] = BENCHES[name](args)
        if not args.json:
            print_report(name, results[name])
    if args.json:
        print(json.dumps(results if args.name == "all" else results[args.name]))
    return 0


def build_parser() -> Parser:
    from shared.bench import BENCHES

    parser = Parser(prog="curiobot", description="Curiosity-driven robot learning over zenoh.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    p = sub.add_parser("run", help="one in-process run of the whole loop; prints a summary")
    add_run_flags(p)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("bench", help="benchmarks: print figures (steps/s, costs)")
    p.add_argument("name", choices=[*BENCHES, "all"], help="what to measure")
    p.add_argument("--steps", type=positive_int, default=None, help="steps to measure over (bench-specific default)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.set_defaults(func=cmd_bench)
    for register in EXTRA_COMMANDS:
        register(sub)
    return parser


def _extra_commands() -> list[Callable[[argparse._SubParsersAction], None]]:
    from services.experiment import cli as experiment
    from services.tutor import cli as tutor
    from shared import procset, report, serve

    return [serve.register, procset.register, report.register, tutor.register, experiment.register]


EXTRA_COMMANDS = _extra_commands()


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"curiobot {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `curiobot report … | head`: the reader left, not an error
        sys.stdout = None  # type: ignore[assignment]  (no flush at exit into the closed pipe)
        return 0


if __name__ == "__main__":
    sys.exit(main())
