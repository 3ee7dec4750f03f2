"""``curiobot bench codec``: what encoding and decoding a message costs, by message type."""

from __future__ import annotations

import argparse
import functools
import statistics
import time
from collections.abc import Callable
from typing import Any

from curiobot.runner import run
from curiobot.shared import codec
from curiobot.shared import messages as m
from curiobot.shared.bus import LocalBus
from curiobot.shared.loading import load_run_config

MEASURED = (m.Raw, m.Percept, m.Learning, m.Rewards, m.Motor)
"""the loop's messages of every step."""
REPEATS = 5
"""passes over the messages; the median pass is reported."""


def bench_codec(args: argparse.Namespace) -> dict:
    """Microseconds a message, by type, over the loop's own messages (``curiobot run``, full,
    intrinsic, from step ``steps // 10``): ``decode_us_*`` as every service decodes (the
    codec's generated fast path), ``checker_us_*`` the same bytes through the checker alone
    (``decode(..., fast=False)``: the reference the fast path is held to),
    ``decode_share_*`` the one against the other, ``encode_us_*`` a publish's encoding.
    The median of ``REPEATS`` passes; compare within one run."""
    steps = args.steps or 2000
    messages = steady_messages(steps, MEASURED)
    out: dict[str, Any] = {"steps": steps}
    for cls in MEASURED:
        msgs = [msg for msg in messages if type(msg) is cls]
        if not msgs:
            continue
        data = [codec.encode(msg) for msg in msgs]
        name = cls.__name__
        decode = _per_item(functools.partial(codec.decode, cls), data)
        checker = _per_item(functools.partial(codec.decode, cls, fast=False), data)
        out[f"decode_us_{name}"] = round(decode, 2)
        out[f"checker_us_{name}"] = round(checker, 2)
        out[f"decode_share_{name}"] = round(decode / checker, 3) if checker else None
        out[f"encode_us_{name}"] = round(_per_item(codec.encode, msgs), 2)
        out[f"bytes_{name}"] = round(statistics.mean(map(len, data)), 1)
    return out


def steady_messages(steps: int, classes: tuple[type, ...]) -> list[Any]:
    """The messages of ``classes`` that the loop (``curiobot run``, full, intrinsic, the
    default seed) publishes from step ``steps // 10`` on, in order: the process sets'
    steady state, as ``bench zenoh`` measures it."""
    cfg = load_run_config(scenario="full", condition="intrinsic")
    first = steps // 10
    taken: list[Any] = []

    def keep(bus: LocalBus) -> None:
        def take(msg: Any) -> None:
            if msg.t >= first:
                taken.append(msg)

        for cls in classes:
            bus.subscribe(cls, take)

    run(cfg, steps, observers=(keep,))
    return taken


def _per_item(fn: Callable[[Any], Any], items: list[Any]) -> float:
    """Microseconds ``fn`` takes an item, the median of ``REPEATS`` passes over ``items``."""
    passes = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        for item in items:
            fn(item)
        passes.append((time.perf_counter() - start) / len(items))
    return 1e6 * statistics.median(passes)
