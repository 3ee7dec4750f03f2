"""The router: a plain zenoh session in router mode that every service connects to.

There is no zenohd on PyPI, so a Python session routes (deploy/zenoh/router.json5 on
one host, multi_host_router.json5 across hosts). It runs until SIGTERM or SIGINT.
"""

from __future__ import annotations

import logging
import signal
import threading
from pathlib import Path

import zenoh

from curiobot.shared.bus import zenoh_config
from curiobot.shared.config import DEPLOY

log = logging.getLogger("curiobot.router")


def run_router(config: Path | str | None = None, listen: list[str] | None = None) -> int:
    conf = zenoh_config(config or DEPLOY / "zenoh" / "router.json5", listen=listen)
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    with zenoh.open(conf) as session:
        log.info("router %s listening", session.zid())
        while not stop.wait(0.5):
            pass
    return 0
