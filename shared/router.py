"""The router: a plain zenoh session in router mode that every service connects to.

There is no zenohd on PyPI, so a Python session routes (deploy/zenoh/router.json5 on
one host, multi_host_router.json5 across hosts). It runs until SIGTERM or SIGINT.
"""

from __future__ import annotations

import json
import logging
import signal
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .config import DEPLOY, ConfigError
from .lazy import lazy_import
from .secure import secure_router
from .session import zenoh_config

if TYPE_CHECKING:
    import zenoh
else:
    zenoh = lazy_import("zenoh")  # the process set's (curiobot[set]): LocalBus and the library need none of it

log = logging.getLogger("curiobot.router")


def run_router(
    config: Path | str | None = None,
    listen: list[str] | None = None,
    secure: Path | str | None = None,
    acl: Mapping[str, Any] | None = None,
    limits: Mapping[str, float] | None = None,
) -> int:
    """Route until SIGTERM or SIGINT. With ``secure`` (a directory of ``curiobot secure
    init``) every session must log in, ``acl`` says who may publish what, and ``tls/``
    endpoints serve the deployment's router certificate. ``limits``: per key expression, the
    most messages a second taken from each session (``keys.flood_limits``)."""
    try:
        conf = zenoh_config(config or DEPLOY / "zenoh" / "router.json5", listen=listen)
    except FileNotFoundError as exc:
        raise ConfigError(str(exc)) from None
    if limits:
        rules = [{"key_expr": key, "freq": hz} for key, hz in limits.items()]
        shed = {"id": "flood-limits", "flows": ["ingress"], "messages": ["put"], "rules": rules}
        conf.insert_json5("downsampling", json.dumps([shed]))
    endpoints = listen or json.loads(conf.get_json("listen/endpoints"))
    if secure is not None:
        secure_router(conf, Path(secure), acl or {}, endpoints)
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    try:
        session = zenoh.open(conf)
    except zenoh.ZError as exc:
        first = str(exc).split(" at ")[0]
        raise ConfigError(f"the router cannot listen on {', '.join(endpoints)}: {first}") from None
    with session:
        log.info("router %s listening on %s%s", session.zid(), ", ".join(endpoints), " (secured)" if secure else "")
        while not stop.wait(0.5):
            pass
    return 0
