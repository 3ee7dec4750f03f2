"""A zenoh session's configuration: the file in deploy/zenoh, its endpoints, zenoh's runtime.

Every process of a set opens its sessions from a JSON5 file (``deploy/zenoh/local.json5`` by
default) with the endpoints the command gives, multicast scouting off, and zenoh's async
runtime set before its first session (``ZENOH_RUNTIME``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

from .config import DEPLOY
from .lazy import lazy_import

if TYPE_CHECKING:
    import zenoh
else:
    zenoh = lazy_import("zenoh")  # the process set's (curiobot[set])

DEFAULT_ZENOH_CONFIG = DEPLOY / "zenoh" / "local.json5"
"""the session file a command uses unless it names another (``--zenoh-config``)."""


ZENOH_RUNTIME = (
    "(rx: (handover: app), acc: (handover: app), net: (handover: app), tx: (handover: app), app: (worker_threads: 1))"
)
"""zenoh's async runtime in every process of a set: its receive, accept, network and transmit
work handed over to one app runtime of one worker thread. Measured by ``curiobot bench
zenoh`` (three alternating pairs in one session), zenoh's default of several runtimes, whose
threads hand each message on to the next, takes 0.40-0.46 ms a round trip between two sessions
against 0.16-0.18 ms, and the lock-step set runs at 219-249 steps/s against 256-299. A
``ZENOH_RUNTIME`` in the environment wins (``()``: zenoh's defaults)."""


def use_zenoh_runtime() -> None:
    """Give zenoh ``ZENOH_RUNTIME`` unless the environment names one: zenoh reads it when it
    starts its runtime, at the first session a process opens."""
    os.environ.setdefault("ZENOH_RUNTIME", ZENOH_RUNTIME)


def zenoh_config(
    path: Path | str | None = None,
    *,
    mode: str | None = None,
    listen: list[str] | None = None,
    connect: list[str] | None = None,
) -> zenoh.Config:
    """A zenoh Config from a JSON5 file in deploy/ with optional endpoint overrides (and
    zenoh's runtime for the process, ``use_zenoh_runtime``, before its first session)."""
    use_zenoh_runtime()
    path = Path(path or DEFAULT_ZENOH_CONFIG)
    if not path.exists():
        raise FileNotFoundError(f"zenoh config {path} does not exist")
    conf = zenoh.Config.from_file(str(path))
    if mode is not None:
        conf.insert_json5("mode", json.dumps(mode))
    if listen is not None:
        conf.insert_json5("listen/endpoints", json.dumps(listen))
    if connect is not None:
        conf.insert_json5("connect/endpoints", json.dumps(connect))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf
