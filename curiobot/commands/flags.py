"""Argument helpers every ``curiobot`` sub-command shares: the parser, numbers, run and zenoh flags.

Every bad argument ends in one line on stderr (``curiobot <cmd>: error: ...``) and
exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
from typing import Any

from curiobot.shared.bus import ZenohBus, open_zenoh_bus
from curiobot.shared.config import CONDITIONS, ConfigError, RunConfig, deploy_file, is_path
from curiobot.shared.handoff import Handoff
from curiobot.shared.loading import load_run_config, parse_setting, scenario_names
from curiobot.shared.secure import OBSERVER, login_of

RUNS = Path(os.environ.get("CURIOBOT_RUNS") or Path.cwd() / "runs")
"""where ``curiobot up`` puts its run directories (``runs/`` where the command is run, or
``$CURIOBOT_RUNS``); ``runs/current`` is the latest."""
ENDPOINT_FILE = "endpoint"
"""in a run directory: the router endpoint of the running set (written by ``up``)."""
SECURE_FILE = "secure"
"""in a run directory of a secured set: the path of the secure directory the set uses."""
RUN_SECURE_DIR = "credentials"
"""in a run directory: the secure directory ``up`` makes for the run unless ``--secure DIR``."""
RUN_FILE = "run.json"
"""what a set runs (scenario, condition, seed, mode), for the tools that join it."""

CONFIG_HELP = "configuration overlay stacked on deploy/curiobot.toml (repeatable; later files win)"


def add_config_flag(p: argparse.ArgumentParser, sweep: bool = False) -> None:
    p.add_argument("--config", action="append", metavar="FILE", help=CONFIG_HELP)
    p.add_argument(
        "--set",
        action="append",
        type=setting_arg,
        default=None,
        metavar="SECTION.NAME=" + ("V1,V2,..." if sweep else "VALUE"),
        help=(
            "one setting, wins over every file, e.g. motivation.theta=15 (repeatable)"
            if not sweep
            else "a setting swept over its values, each a cell of the matrix, e.g. motivation.theta=15,25,35 "
            "(repeatable: the cells are every combination)"
        ),
    )


def setting_arg(text: str) -> tuple[str, list[Any]]:
    try:
        return parse_setting(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def settings_of(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--set`` values of a command that runs one configuration (one value each)."""
    out: dict[str, Any] = {}
    for key, values in getattr(args, "set", None) or ():
        if len(values) != 1:
            raise ConfigError(f"--set {key}: one value here (several values sweep, in `curiobot experiment`)")
        out[key] = values[0]
    return out


def run_config(args: argparse.Namespace, condition: str | None = None) -> RunConfig:
    """The run configuration of a command's flags: --config, --scenario, --world, --set,
    --condition (else ``condition``), --seed."""
    return load_run_config(
        args.config,
        scenario=args.scenario,
        condition=args.condition or condition,
        seed=args.seed,
        world=getattr(args, "world", None),
        settings=settings_of(args),
    )


class Parser(argparse.ArgumentParser):
    """argparse, but an error is one line, not the usage block."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")

    def parse_args(self, args: Any = None, namespace: Any = None) -> argparse.Namespace:  # type: ignore[override]
        """What no parser took is the error of the sub-command it was given to
        (``curiobot secure show: error: ...``), not of the top level's."""
        parsed, extra = self.parse_known_args(args, namespace)
        if extra:
            innermost(self, parsed).error(f"unrecognized arguments: {' '.join(extra)}")
        return parsed


def innermost(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.ArgumentParser:
    """The innermost sub-command's parser that ``args`` came through."""
    while True:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        name = getattr(args, subs[0].dest, None) if subs else None
        if name is None or name not in subs[0].choices:
            return parser
        parser = subs[0].choices[name]


def _whole_number(text: str, minimum: int, complaint: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(complaint.format(value))
    return value


def port_number(text: str) -> int:
    value = _whole_number(text, 1, "port {} must be at least 1")
    if value > 65535:
        raise argparse.ArgumentTypeError(f"port {value} is above 65535")
    return value


def seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"{text} s: a time cannot be negative")
    return value


def robot_id(text: str) -> str:
    if not text or any(c in text for c in "/*$?# "):
        raise argparse.ArgumentTypeError(
            f"robot id {text!r} must be a non-empty key chunk (no '/', '*', '$', '?', '#')"
        )
    return text


ENDPOINT_PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws", "unixsock-stream")


def endpoint(text: str) -> str:
    """A zenoh endpoint ``<protocol>/<address>``, e.g. tcp/127.0.0.1:7447."""
    protocol, _, address = text.partition("/")
    if protocol not in ENDPOINT_PROTOCOLS or not address:
        raise argparse.ArgumentTypeError(
            f"endpoint {text!r} must be <protocol>/<address> with protocol one of "
            f"{', '.join(ENDPOINT_PROTOCOLS)}, e.g. tcp/127.0.0.1:7447"
        )
    if protocol in ("tcp", "udp", "tls", "quic", "ws"):
        host, _, port = address.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise argparse.ArgumentTypeError(f"endpoint {text!r} needs host:port with a port in 1..65535")
    return text


def deploy_arg(folder: str):  # noqa: ANN201 (an argparse type)
    """A name in deploy/<folder>, or a path to a file of one's own (made absolute)."""

    def parse(text: str) -> str:
        try:
            path = deploy_file(text, folder)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return str(path) if is_path(text) else text

    return parse


def positive_int(text: str) -> int:
    return _whole_number(text, 1, "{} must be at least 1")


def _finite(text: str, zero: bool) -> float:
    """A finite number above 0, or 0 or more (``zero``), else the one-line reason."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value < 0 or (value == 0 and not zero):
        raise argparse.ArgumentTypeError(f"{text} must be a finite number{', 0 or more' if zero else ' above 0'}")
    return value


def positive_float(text: str) -> float:
    """A finite number above 0 (seconds, rates)."""
    return _finite(text, zero=False)


def nonnegative_float(text: str) -> float:
    """A finite number, 0 or more (weights)."""
    return _finite(text, zero=True)


def seed_int(text: str) -> int:
    return _whole_number(text, 0, "seed {} must be 0 or more")


def count_int(text: str) -> int:
    return _whole_number(text, 0, "count {} must be 0 or more")


def add_run_flags(p: argparse.ArgumentParser, steps_help: str = "world steps (default: the scenario's limit)") -> None:
    p.add_argument(
        "--scenario",
        type=deploy_arg("scenarios"),
        default=None,
        metavar="NAME|FILE",
        help=f"a scenario of deploy/scenarios ({', '.join(scenario_names())}) or a .toml file of one's own",
    )
    p.add_argument(
        "--world",
        type=deploy_arg("worlds"),
        default=None,
        metavar="NAME|FILE",
        help="the world instead of the scenario's: a world of deploy/worlds or a .toml file of one's own",
    )
    p.add_argument("--condition", choices=CONDITIONS, default=None, help="reward setting or baseline")
    p.add_argument("--steps", type=positive_int, default=None, help=steps_help)
    p.add_argument("--seed", type=seed_int, default=None, help="run seed (every random draw derives from it)")
    add_config_flag(p)


def add_zenoh_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--zenoh", default=None, help="zenoh JSON5 config (default: deploy/zenoh/local.json5)")
    p.add_argument(
        "--connect",
        action="append",
        type=endpoint,
        default=None,
        metavar="ENDPOINT",
        help="zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable; overrides the file)",
    )
    p.add_argument("--robot", type=robot_id, default=None, help="robot id: the key segment after curiobot/")
    p.add_argument(
        "--secure",
        metavar="DIR",
        default=None,
        help="log in with the credentials in DIR (`curiobot secure init`); by default those of the "
        "set in --run-dir (runs/current) when it is that set's router you connect to",
    )


def add_run_dir_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--run-dir",
        metavar="DIR",
        help="the running set to join (default: runs/current; its router endpoint is read from "
        "DIR/endpoint unless --connect or --zenoh is given)",
    )


def _run_file(run_dir: str | Path | None, name: str) -> str | None:
    """A file a running set wrote into its run directory (default: runs/current), if there."""
    path = Path(run_dir) if run_dir else RUNS / "current"
    try:
        text = (path / name).read_text().strip()
    except OSError:
        return None
    return text or None


def running_set_endpoint(run_dir: str | Path | None) -> list[str] | None:
    """The router endpoint a running set wrote into its run directory, if there is one."""
    text = _run_file(run_dir, ENDPOINT_FILE)
    return [text] if text else None


def running_set_secure(run_dir: str | Path | None) -> str | None:
    """The secure directory of a running set started with ``up --secure``, if it is one."""
    return _run_file(run_dir, SECURE_FILE)


def running_set_run(run_dir: str | Path | None) -> dict[str, Any]:
    """What a running set runs (``up`` writes it: scenario, condition, seed, mode), or {}."""
    text = _run_file(run_dir, RUN_FILE)
    try:
        found = json.loads(text) if text else {}
    except ValueError:
        return {}
    return found if isinstance(found, dict) else {}


def fleet_of(args: argparse.Namespace) -> list[str]:
    """The robots of the running set in --run-dir (runs/current) when it is a fleet
    (``up --robots``) and the tool joins it (not --connect elsewhere, nor --zenoh), else []."""
    run_dir = getattr(args, "run_dir", None)
    if args.zenoh or (args.connect and args.connect != running_set_endpoint(run_dir)):
        return []
    robots = running_set_run(run_dir).get("robots") or []
    return [str(r) for r in robots] if isinstance(robots, list) else []


def robot_of(args: argparse.Namespace, default: str = "p2dx") -> str:
    """The robot a tool looks at: --robot; else the robot of a fleet's robot directory given
    as --run-dir (``runs/current/r1``); else, joining a fleet, a one-line ConfigError that
    names its robots; else ``default``."""
    if args.robot:
        return str(args.robot)
    found = running_set_run(getattr(args, "run_dir", None))
    if isinstance(found.get("robot"), str):
        return str(found["robot"])
    if robots := fleet_of(args):
        raise ConfigError(f"the set runs a fleet ({', '.join(robots)}): choose a robot with --robot ID")
    return default


def open_bus(
    args: argparse.Namespace,
    robot: str,
    wait: float = 0.0,
    discover: bool = False,
    user: str = OBSERVER,
    ahead: int | None = None,
    handoff: Handoff | None = None,
) -> ZenohBus:
    """A client session from the zenoh flags (see ``curiobot.shared.bus.open_zenoh_bus``); with
    ``discover``, and neither --connect nor --zenoh, the running set's own endpoint. A session
    to the running set's router (found, or named by --connect) logs in with the set's own
    credentials, as ``user``, unless --secure names others, and belongs to its run
    (``ZenohBus.run``); ``ahead``: its step window; ``handoff``: the services composed with it."""
    connect = args.connect
    secure = getattr(args, "secure", None)
    run_dir = getattr(args, "run_dir", None)
    found = running_set_endpoint(run_dir)
    if discover and not connect and not args.zenoh:
        connect = found
    ours = bool(connect) and connect == found
    if secure is None and ours:
        secure = running_set_secure(run_dir)
    # a session of the running set's own carries its run's token: commands of another run stop nothing here
    run = str(running_set_run(run_dir).get("run_id", "")) if ours else ""
    login = login_of(Path(secure), robot, user) if secure is not None else None  # a fleet's robot user
    return open_zenoh_bus(
        robot,
        args.zenoh,
        connect,
        wait=wait,
        secure=secure,
        user=user,
        ahead=ahead,
        run=run,
        handoff=handoff,
        login=login,
    )
