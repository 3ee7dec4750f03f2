"""``curiobot service NAME``: run one service of the registry as its own process over zenoh.

NAME is any service of ``curiobot.registry`` (router, world, fusion, motivation,
rewards, action, tutor, recorder), or a group of them joined by ``+`` (``world+fusion``):
the services of a group run in one process, each in a thread of its own with its own
session, journal and checkpoints, and hand the loop's messages to each other in-process
(``curiobot.shared.handoff``; ``up --compose``). The router is a plain zenoh session in
router mode (there is no zenohd on PyPI) that the others connect to; see deploy/zenoh/.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from curiobot import registry
from curiobot.commands.flags import add_run_flags, add_zenoh_flags, endpoint, open_bus, port_number, run_config
from curiobot.shared import checkpoint
from curiobot.shared.bus import ZenohBus
from curiobot.shared.config import RunConfig
from curiobot.shared.handoff import Handoff
from curiobot.shared.journal import Journal
from curiobot.shared.node import Node, stop_all
from curiobot.shared.window import STEP_WINDOW

log = logging.getLogger("curiobot.commands.service")
WRITE_FAILED = 74
"""a service's exit status when it cannot write its run directory (EX_IOERR): ``up`` stops
the set and says which file; supervisord does not restart it (a full disk stays full)."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("service", help="run one service as a process over zenoh")
    p.add_argument(
        "name",
        metavar="NAME",
        help=f"a service ({', '.join(registry.NAMES)}) or composable services joined by + (world+fusion)",
    )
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
    members = registry.group(args.name)
    composed = len(members) > 1
    who = f"{args.name}[%(threadName)s]" if composed else args.name
    logging.basicConfig(level=logging.INFO, format=f"%(asctime)s {who} %(levelname)s %(message)s", stream=sys.stdout)
    cfg = run_config(args)
    robot, window = args.robot or cfg.robot, STEP_WINDOW[args.mode]
    handoff = Handoff(registry.carried(members, cfg)) if composed else None
    buses: list[ZenohBus] = []
    try:
        for spec in members:
            if spec.needs_bus:
                buses.append(open_bus(args, robot, wait=20.0, user=spec.name, ahead=window, handoff=handoff))
        if not composed:
            spec, bus = members[0], (buses[0] if buses else None)
            return exit_now(_guarded(spec.name, lambda: _prepare(args, spec, cfg, bus).run()), *buses)
        nodes: list[tuple[str, registry.Runnable]] = []

        def prepare() -> int:
            nodes.extend((s.name, _prepare(args, s, cfg, bus)) for s, bus in zip(members, buses, strict=True))
            return 0

        status = _guarded(args.name, prepare)
        return exit_now(status or run_together(nodes), *buses)
    finally:
        for bus in buses:
            bus.close()


def _guarded(name: str, run: Callable[[], int]) -> int:
    """Run a service; a file of the run directory it cannot write ends it with ``WRITE_FAILED``."""
    try:
        return run()
    except OSError as exc:
        if exc.filename is None:  # not a file of the run directory: a bug to see whole
            raise
        # a full or read-only disk heals by no restart: stop, say which file, keep the rest
        log.error(
            "%s: cannot write %s: %s; the service stops (what was written is kept)", name, exc.filename, exc.strerror
        )
        return WRITE_FAILED


def run_together(nodes: list[tuple[str, registry.Runnable]]) -> int:
    """Run composed services, each in a thread named after it, until every one has stopped:
    SIGTERM and SIGINT stop them all, and so does one that ends with an error (the process
    then exits with it, and its supervisor restarts the group, every member resuming as it
    would alone). The exit status: ``WRITE_FAILED`` if a member could not write its run
    directory, else the first other failure, else 0."""
    statuses: dict[str, int] = {}

    def serve(name: str, node: registry.Runnable) -> None:
        status = 1
        try:
            status = _guarded(name, node.run)
        except BaseException:
            log.exception("%s: failed; its group stops", name)
        finally:
            statuses[name] = status
            if status != 0:
                stop_all()

    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop_all())
    threads = [threading.Thread(target=serve, args=(name, node), name=name, daemon=True) for name, node in nodes]
    for thread in threads:
        thread.start()
    for thread in threads:
        while thread.is_alive():
            thread.join(0.2)  # a short join: the main thread takes signals between them
    failed = [v for v in statuses.values() if v != 0]
    return WRITE_FAILED if WRITE_FAILED in failed else (failed[0] if failed else 0)


def exit_now(status: int, *buses: ZenohBus | None) -> NoReturn:
    """End the process once its work has stopped cleanly (exit hooks run, files written and
    closed, ``buses`` closed here): the interpreter's own teardown of zenoh's, Rerun's and the
    numeric libraries' threads and modules took 0.2-0.6 s a service and 1.3-2.5 s in ``up``,
    most of a set's stop."""
    for bus in buses:
        if bus is not None:
            bus.close()
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed terminal or pipe: nothing more to say there
            pass
    os._exit(status)


def _prepare(
    args: argparse.Namespace, spec: registry.ServiceSpec, cfg: RunConfig, bus: ZenohBus | None
) -> registry.Runnable:
    """One service ready to run: its core, its journal kept and replayed, its checkpoints."""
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
    return node
