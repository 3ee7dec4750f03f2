"""``curiobot topic list | echo KEY | hz KEY``: look into a running set, as ``ros2 topic`` does.

Each command opens a client session of the running set's router (found through its run
directory like ``curiobot status``, or ``--connect``), listens, and prints:

- ``list``: every key of the robot, its message type, and how many messages it carried
  in the listening window (with their rate), then the services alive;
- ``echo KEY``: each message on KEY, decoded, as one JSON object a line (``--count``);
- ``hz KEY``: the rate of KEY over a window, and the steps it covered.

KEY is a key's suffix (``motor``, ``world/raw``) or the whole key (``curiobot/p2dx/motor``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from collections.abc import Callable
from typing import Any

from curiobot.commands.flags import add_run_dir_flag, add_zenoh_flags, count_int, open_bus, robot_of, seconds
from curiobot.shared.config import ConfigError
from curiobot.shared.keys import BY_USER, PREFIX, TOPICS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("topic", help="list the keys of a running set, echo one, measure its rate")
    tsub = p.add_subparsers(dest="topic_command", required=True, parser_class=type(p))
    common = []
    q = tsub.add_parser("list", help="every key, its type and its traffic, and the services alive")
    q.add_argument("--window", type=seconds, default=1.0, help="seconds to listen (default 1)")
    q.add_argument("--json", action="store_true", help="one JSON object")
    q.set_defaults(func=cmd_list)
    common.append(q)
    q = tsub.add_parser("echo", help="print each message on KEY as a JSON line")
    q.add_argument("key", help="a key suffix (motor, world/raw, ...) or the whole key")
    q.add_argument("--count", type=count_int, default=0, help="stop after this many (default: until Ctrl-C)")
    q.add_argument("--timeout", type=seconds, default=0.0, help="stop after this many seconds (default: never)")
    q.set_defaults(func=cmd_echo)
    common.append(q)
    q = tsub.add_parser("hz", help="the rate of messages on KEY")
    q.add_argument("key", help="a key suffix (motor, world/raw, ...) or the whole key")
    q.add_argument("--window", type=seconds, default=2.0, help="seconds to measure over (default 2)")
    q.add_argument("--json", action="store_true", help="one JSON object")
    q.set_defaults(func=cmd_hz)
    common.append(q)
    for q in common:
        add_zenoh_flags(q)
        add_run_dir_flag(q)


def topic_of(key: str, robot: str) -> tuple[str, type, str | None]:
    """(suffix, message type, user) of a key given as its suffix or in full; a key under
    ``keys.BY_USER`` may end with one user (``tutor/reward/person``: that user's only)."""
    root = f"{PREFIX}/{robot}/"
    suffix = key[len(root) :] if key.startswith(root) else key.strip("/")
    user = None
    head, _, last = suffix.rpartition("/")
    if head in BY_USER and last:
        suffix, user = head, last
    if suffix not in TOPICS:
        per_user = ", ".join(f"{t}/<user>" for t in BY_USER)
        raise ConfigError(f"unknown key {key!r} (keys: {', '.join(TOPICS)}; also {per_user})")
    return suffix, TOPICS[suffix], user


def _of_user(user: str | None, handler: Callable[[Any], None]) -> Callable[[Any], None]:
    """``handler`` for the messages of ``user`` alone (every message when None)."""
    if user is None:
        return handler
    return lambda msg: handler(msg) if msg.user == user else None


def plain(msg: object) -> dict[str, Any]:
    """A message as JSON-ready values (non-finite floats as strings: JSON has none)."""

    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return str(v)
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    return {"_type": type(msg).__name__, **clean(dataclasses.asdict(msg))}  # type: ignore[call-overload]


def _listen(bus: Any, window: float) -> None:
    deadline = time.monotonic() + window
    while time.monotonic() < deadline:
        bus.process(timeout=0.05)


def cmd_list(args: argparse.Namespace) -> int:
    robot = robot_of(args)
    seen: dict[str, list[float]] = {suffix: [] for suffix in TOPICS}
    with open_bus(args, robot, discover=True) as bus:
        for suffix, cls in TOPICS.items():
            bus.subscribe(cls, _stamper(seen[suffix]))
        _listen(bus, args.window)
        alive = bus.alive(timeout=0.5)
    rows: list[dict[str, Any]] = [
        {"key": f"{PREFIX}/{robot}/{s}", "type": TOPICS[s].__name__, "messages": len(t), "rate": _rate(t)}
        for s, t in seen.items()
    ]
    if args.json:
        print(json.dumps({"keys": rows, "alive": alive}))
        return 0
    width = max(len(r["key"]) for r in rows)
    for r in rows:
        rate = f"{r['rate']:.1f}/s" if r["rate"] is not None else "-"
        print(f"{r['key']:<{width}}  {r['type']:<12} {r['messages']:>6} in {args.window:g} s  {rate}")
    print(f"alive: {', '.join(alive) or '(none)'}")
    return 0


def cmd_echo(args: argparse.Namespace) -> int:
    robot = robot_of(args)
    _, cls, user = topic_of(args.key, robot)
    printed = 0
    deadline = time.monotonic() + args.timeout if args.timeout else math.inf

    def show(msg: object) -> None:
        nonlocal printed
        if args.count and printed >= args.count:
            return
        print(json.dumps(plain(msg)), flush=True)
        printed += 1

    with open_bus(args, robot, discover=True) as bus:
        bus.subscribe(cls, _of_user(user, show))
        while (not args.count or printed < args.count) and time.monotonic() < deadline:
            bus.process(timeout=0.1)
    return 0


def cmd_hz(args: argparse.Namespace) -> int:
    robot = robot_of(args)
    suffix, cls, user = topic_of(args.key, robot)
    marks: list[tuple[float, int]] = []
    with open_bus(args, robot, discover=True) as bus:
        bus.subscribe(cls, _of_user(user, lambda msg: marks.append((time.monotonic(), msg.t))))
        _listen(bus, args.window)
    rate = _rate([t for t, _ in marks])
    steps = (marks[0][1], marks[-1][1]) if marks else None
    key = f"{PREFIX}/{robot}/{suffix}" + (f"/{user}" if user else "")
    out = {"key": key, "messages": len(marks), "window": args.window, "rate": rate}
    out["steps"] = list(steps) if steps else None
    if args.json:
        print(json.dumps(out))
    elif rate is None:
        print(f"{out['key']}: {len(marks)} messages in {args.window:g} s (too few for a rate)")
    else:
        assert steps is not None
        print(f"{out['key']}: {rate:.1f} messages/s ({len(marks)} in {args.window:g} s, steps {steps[0]}..{steps[1]})")
    return 0


def _stamper(times: list[float]) -> Any:
    return lambda msg: times.append(time.monotonic())


def _rate(times: list[float]) -> float | None:
    if len(times) < 2 or times[-1] <= times[0]:
        return None
    return round((len(times) - 1) / (times[-1] - times[0]), 2)
