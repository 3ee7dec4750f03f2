"""``curiobot tutor [send VALUE | auto]``: reward the robot from a terminal or a script."""

from __future__ import annotations

import argparse
import logging
import sys
import time

from curiobot import registry
from curiobot.commands.flags import (
    add_config_flag,
    add_run_dir_flag,
    add_zenoh_flags,
    open_bus,
    robot_of,
    running_set_run,
    seconds,
)
from curiobot.services.tutor.client import Entry, TutorClient, TutorInputError, parse_entry
from curiobot.services.tutor.screen import TutorScreen
from curiobot.shared import messages as m
from curiobot.shared.bins import motor_bins
from curiobot.shared.loading import load_run_config


def _common(suppress: bool) -> argparse.ArgumentParser:
    """Flags accepted before or after ``send``/``auto`` (the inner copy must not clobber the outer)."""
    common = argparse.ArgumentParser(add_help=False, argument_default=argparse.SUPPRESS if suppress else None)
    add_zenoh_flags(common)
    add_config_flag(common)
    add_run_dir_flag(common)
    common.add_argument("--sender", help="your name in the hub's log (default: user@pid)")
    return common


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tutor", parents=[_common(False)], help="reward the robot: interactive screen, `send VALUE`, or `auto`"
    )
    tsub = p.add_subparsers(dest="action", parser_class=type(p))
    s = tsub.add_parser("send", parents=[_common(True)], help="send one reward and wait for the hub's answer")
    s.add_argument("value", help="the reward, a number within the configured bound")
    s.add_argument("--note", default="", help="a note kept with the reward")
    s.add_argument("--timeout", type=seconds, default=5.0, help="seconds to wait for the hub's answer")
    a = tsub.add_parser("auto", parents=[_common(True)], help="run the scripted tutor (a model of a person watching)")
    a.add_argument("--seed", type=int, default=0, help="seed of the tutor's attention draws")
    p.add_argument(
        "--ack-timeout",
        type=seconds,
        default=3.0,
        help="screen: seconds to wait for the hub's answer before saying none came (default 3)",
    )
    p.set_defaults(func=cmd_tutor)


def cmd_tutor(args: argparse.Namespace) -> int:
    # the running set's own scenario (which motor dimensions it allows) when it is found here
    joined = running_set_run(args.run_dir) if not (args.connect or args.zenoh) else {}
    cfg = load_run_config(args.config, scenario=joined.get("scenario"), seed=getattr(args, "seed", None))
    bound = cfg.rewards.tutor_bound
    if args.action == "send":
        try:
            entry = parse_entry(" ".join([args.value, args.note]).strip(), bound)
        except TutorInputError as exc:
            print(f"curiobot tutor send: error: {exc}; nothing sent", file=sys.stderr)
            return 2
    if args.action is None and not (sys.stdin.isatty() and sys.stdout.isatty()):
        print(
            "curiobot tutor: error: the tutor's screen needs a terminal; from a script use `curiobot tutor send VALUE`",
            file=sys.stderr,
        )
        return 2
    user = m.TUTOR_USER if args.action == "auto" else m.PERSON_USER  # the scripted tutor, or a person
    with open_bus(args, robot_of(args, cfg.robot), discover=True, user=user) as bus:
        if args.action == "auto":
            logging.basicConfig(level=logging.INFO, format="%(asctime)s tutor %(levelname)s %(message)s")
            spec = registry.spec("tutor")
            return spec.node(registry.build("tutor", cfg), registry.NodeContext(cfg, bus)).run()
        period = cfg.world.dt * cfg.world.ticks_per_step
        clock = next(s.name for s in registry.SPECS if s.drives_loop)  # its liveliness: the world runs
        client = TutorClient(bus, args.sender, reaction_steps=round(cfg.tutor.reaction_time / period), world=clock)
        if args.action == "send":
            return _send(client, entry, args.timeout)
        sc = cfg.scenario
        allowed = (sc.translational, sc.rotational, sc.gripper)
        TutorScreen(client, bound, motor_bins(cfg.motivation, offset=0), args.ack_timeout, allowed).run()
    return 0


def _send(client: TutorClient, entry: Entry, timeout: float) -> int:
    time.sleep(0.3)  # let the session's subscriptions reach the router before we publish
    rid = client.send(entry)
    ack = client.wait_ack(rid, timeout)
    if ack is None:
        print(
            f"curiobot tutor send: error: no reward hub answered within {timeout:g} s "
            "(is the process set up? see --connect)",
            file=sys.stderr,
        )
        return 3
    if not ack.accepted:
        print(f"curiobot tutor send: refused by the hub: {ack.reason}", file=sys.stderr)
        return 1
    print(
        f"reward {entry.value:+g} received by the hub at step {ack.t}, credited to step {ack.about}, "
        f"region {ack.region}, bin {ack.bin}"
    )
    return 0
