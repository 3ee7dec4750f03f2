"""``curiobot service NAME``: run one service as its own process over zenoh.

NAME is one of router, world, fusion, motivation, rewards, action, recorder, tutor.
The router is a plain zenoh session in router mode (there is no zenohd on PyPI) that
the others connect to; see deploy/zenoh/.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from pathlib import Path

from shared.bus import ZenohBus, zenoh_config
from shared.config import load_run_config
from shared.keys import Keys

NAMES = ("router", "world", "fusion", "motivation", "rewards", "action", "recorder", "tutor")


def add_zenoh_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--zenoh", default=None, help="zenoh JSON5 config (default: deploy/zenoh/local.json5)")
    p.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                   help="zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable; overrides the file)")
    p.add_argument("--robot", default=None, help="robot id: the key segment after curiobot/")


def open_bus(args: argparse.Namespace, robot: str, wait: float = 0.0) -> ZenohBus:
    """A session from the flags, retrying for ``wait`` seconds (a service may start before
    its router); an unreachable router is then a one-line ConfigError."""
    import time

    from shared.config import ConfigError

    deadline = time.monotonic() + wait
    while True:
        try:
            conf = zenoh_config(args.zenoh, connect=args.connect)
        except FileNotFoundError as exc:
            raise ConfigError(str(exc)) from None
        try:
            return ZenohBus(Keys(robot), conf, inbox=200_000)
        except Exception as exc:  # zenoh.ZError: nothing listening there (yet)
            if time.monotonic() < deadline:
                time.sleep(0.2)
                continue
            where = ", ".join(args.connect) if args.connect else (args.zenoh or "deploy/zenoh/local.json5")
            first = str(exc).split(" at ")[0]
            raise ConfigError(f"cannot reach zenoh ({where}): {first} — is the process set up (`make up`)?") from None


def register(sub: argparse._SubParsersAction) -> None:
    from shared.cli import add_run_flags

    p = sub.add_parser("service", help="run one service as a process over zenoh")
    p.add_argument("name", choices=NAMES)
    add_run_flags(p, steps_help="world: end the run after this many steps")
    add_zenoh_flags(p)
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep", help="world clock")
    p.add_argument("--run-dir", default=None, help="run directory (recording, checkpoints)")
    p.add_argument("--listen", action="append", default=None, metavar="ENDPOINT", help="router: listen endpoint")
    p.add_argument("--wait-for", action="append", default=None, metavar="SERVICE",
                   help="world: start the loop only once this service is alive (repeatable)")
    p.set_defaults(func=cmd_service)


def cmd_service(args: argparse.Namespace) -> int:
    logging.basicConfig(level=logging.INFO, format=f"%(asctime)s {args.name} %(levelname)s %(message)s",
                        stream=sys.stdout)
    if args.name == "router":
        return run_router(args)
    cfg = load_run_config(args.config, scenario=args.scenario, condition=args.condition, seed=args.seed)
    robot = args.robot or cfg.robot
    bus = open_bus(args, robot, wait=20.0)
    run_dir = Path(args.run_dir) if args.run_dir else None
    if args.name == "world":
        from services.world.node import WorldNode

        return WorldNode(cfg, bus, args.mode, args.steps, run_dir).run(wait_for=tuple(args.wait_for or ()))
    if args.name == "recorder":
        from services.recorder.node import recorder_node

        return recorder_node(cfg, bus, run_dir).run()
    if args.name == "tutor":
        from services.tutor.node import scripted_tutor_node

        return scripted_tutor_node(cfg, bus).run()
    from services.nodes import service_node

    return service_node(args.name, cfg, bus, run_dir).run()


def run_router(args: argparse.Namespace) -> int:
    from shared.config import DEPLOY

    path = args.zenoh or DEPLOY / "zenoh" / "router.json5"
    conf = zenoh_config(path, listen=args.listen)
    import zenoh

    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    with zenoh.open(conf) as session:
        logging.info("router %s listening", session.zid())
        while not stop.wait(0.5):
            pass
    return 0
