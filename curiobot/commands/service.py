"""``curiobot service NAME``: run one service of the registry as its own process over zenoh.

NAME is any service of ``curiobot.registry`` (router, world, fusion, motivation,
rewards, action, tutor, recorder). The router is a plain zenoh session in router mode
(there is no zenohd on PyPI) that the others connect to; see deploy/zenoh/.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path
from typing import NoReturn

from curiobot import registry
from curiobot.commands.flags import add_run_flags, add_zenoh_flags, endpoint, open_bus, port_number, run_config
from curiobot.shared import checkpoint
from curiobot.shared.bus import ZenohBus
from curiobot.shared.config import RunConfig
from curiobot.shared.journal import Journal
from curiobot.shared.node import Node
from curiobot.shared.window import STEP_WINDOW

log = logging.getLogger("curiobot.commands.service")
WRITE_FAILED = 74
"""a service's exit status when it cannot write its run directory (EX_IOERR): ``up`` stops
the set and says which file; supervisord does not restart it (a full disk stays full)."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("service", help="run one service as a process over zenoh")
    p.add_argument("name", choices=registry.NAMES)
    add_run_flags(p, steps_help="world: end the run after this many steps")
    add_zenoh_flags(p)
    p.add_argument("--mode", choices=tuple(registry.CLOCKS), default="lockstep", help="world clock")
    p.add_argument("--run-dir", default=None, help="run directory (recording, checkpoints)")
    p.add_argument(
        "--listen", action="append", type=endpoint, default=None, metavar="ENDPOINT", help="router: listen endpoint"
    )
    p.add_argument(
        "--wait-for",
        action="append",
        default=None,
        metavar="SERVICE",
        help="world: start the loop only once this service is alive (repeatable)",
    )
    p.add_argument(
        "--live-port",
        type=port_number,
        default=None,
        metavar="PORT",
        help="recorder: also serve the recording live to viewers on 127.0.0.1:PORT",
    )
    p.set_defaults(func=cmd_service)


def cmd_service(args: argparse.Namespace) -> int:
    logging.basicConfig(
        level=logging.INFO, format=f"%(asctime)s {args.name} %(levelname)s %(message)s", stream=sys.stdout
    )
    spec = registry.spec(args.name)
    cfg = run_config(args)
    robot, window = args.robot or cfg.robot, STEP_WINDOW[args.mode]
    bus = open_bus(args, robot, wait=20.0, user=spec.name, ahead=window) if spec.needs_bus else None
    try:
        return exit_now(_serve(args, spec, cfg, bus), bus)
    except OSError as exc:
        if exc.filename is None:  # not a file of the run directory: a bug to see whole
            raise
        # a full or read-only disk heals by no restart: stop, say which file, keep the rest
        log.error(
            "%s: cannot write %s: %s; the service stops (what was written is kept)",
            spec.name,
            exc.filename,
            exc.strerror,
        )
        return WRITE_FAILED
    finally:
        if bus is not None:
            bus.close()


def exit_now(status: int, bus: ZenohBus | None = None) -> NoReturn:
    """End the process once its work has stopped cleanly (exit hooks run, files written and
    closed, ``bus`` closed here): the interpreter's own teardown of zenoh's, Rerun's and the
    numeric libraries' threads and modules took 0.2-0.6 s a service and 1.3-2.5 s in ``up``,
    most of a set's stop."""
    if bus is not None:
        bus.close()
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed terminal or pipe: nothing more to say there
            pass
    os._exit(status)


def _serve(args: argparse.Namespace, spec: registry.ServiceSpec, cfg: RunConfig, bus: ZenohBus | None) -> int:
    service = spec.build(cfg, registry.seeds_for(cfg)) if spec.build is not None else None
    journal = None
    if bus is not None and args.run_dir and spec.journals:
        # every input is journalled before it is handled; a restart replays the journal first
        journal = Journal(Path(args.run_dir) / "journal" / f"{spec.name}.bin")
        bus.keep_journal(journal, on_arrival=spec.journals_arrivals)
    resumed = journal is not None and journal.path.stat().st_size > 0
    ctx = registry.NodeContext(
        cfg,
        bus,
        Path(args.run_dir) if args.run_dir else None,
        args.mode,
        args.steps,
        tuple(args.wait_for or ()),
        args.zenoh,
        tuple(args.listen) if args.listen else None,
        args.live_port,
        resumed,
        Path(args.secure) if args.secure else None,
    )
    node = spec.node(service, ctx)
    if spec.checkpoints and journal is not None and service is not None:
        assert isinstance(node, Node), spec.name  # the generic loop, which ticks
        checkpoint.resume_and_checkpoint(
            spec.name, service.core, node, Path(args.run_dir) / f"{spec.name}.ckpt", journal
        )
    if resumed and bus is not None:
        n = bus.replay()
        log.info("%s: resumed from its journal (%d messages)", spec.name, n)
    return node.run()
