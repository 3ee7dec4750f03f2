"""The one generic node loop: any service core over a ZenohBus, as its own process.

Subscribes the core's inputs (bounded inbox; zenoh callbacks only enqueue bytes),
answers its queries, holds a liveliness token ``alive/<service>``, and blocks on the
inbox in the main thread, calling the core and publishing what it returns. SIGTERM,
SIGINT and a ``control`` stop end the loop; the session is always closed and
``on_exit`` hooks (the recorder's file) always run.
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from collections.abc import Callable

from shared import messages as m
from shared.bus import ZenohBus
from shared.wiring import Service, bind

log = logging.getLogger("curiobot.node")


class Node:
    def __init__(self, name: str, bus: ZenohBus, service: Service | None = None) -> None:
        self.name, self.bus, self.service = name, bus, service
        self.stop = threading.Event()
        self.ticks: list[tuple[float, Callable[[], None]]] = []
        self.on_exit: list[Callable[[], None]] = []
        self._next: list[float] = []
        if service is not None:
            bind(bus, service)
            for cls, answer in service.answers.items():
                bus.serve(cls, answer)
        bus.subscribe(m.Control, self._on_control)

    def _on_control(self, msg: m.Control) -> None:
        if msg.command == "stop":
            log.info("%s: stop requested at step %d", self.name, msg.t)
            self.stop.set()

    def every(self, period: float, fn: Callable[[], None]) -> None:
        """Call ``fn`` every ``period`` seconds of wall time from the loop (also once running)."""
        self.ticks.append((period, fn))
        self._next.append(time.monotonic() + period)

    def run(self) -> int:
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, lambda *_: self.stop.set())
        self.bus.declare_alive(self.name)
        log.info("%s: running", self.name)
        try:
            while not self.stop.is_set():
                self.bus.process(timeout=self._wait())
                self._tick()
            self._drain()
        finally:
            for hook in self.on_exit:
                try:
                    hook()
                except Exception:
                    log.exception("%s: exit hook failed", self.name)
            stats = dict(self.bus.stats)
            self.bus.close()
            log.info("%s: stopped (%s)", self.name, stats)
        return 0

    def _drain(self, budget: float = 3.0) -> None:
        """Handle what is still queued (the recorder's backlog) before closing, within a budget."""
        deadline = time.monotonic() + budget
        while time.monotonic() < deadline and self.bus.process(timeout=0.05):
            pass

    def _wait(self) -> float:
        if not self._next:
            return 0.1
        return max(0.0, min(0.1, min(self._next) - time.monotonic()))

    def _tick(self) -> None:
        now = time.monotonic()
        for i, (period, fn) in enumerate(self.ticks):
            if now >= self._next[i]:
                self._next[i] = max(self._next[i] + period, now - period)
                fn()
