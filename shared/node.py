"""The one generic node loop: a service core bound to any Bus, run as its own process.

``Service`` is a core with its wiring: which message type reaches which method, and
which queries it answers. ``bind`` subscribes those methods on a bus and publishes
whatever they return; the in-process runner and every node use it. ``Node`` holds a
liveliness token ``alive/<service>``, blocks on the bus in the main thread and calls
periodic ticks between deliveries. SIGTERM, SIGINT and a ``control`` stop end the
loop; the bus is always closed and ``on_exit`` hooks (the recorder's file, the
learner's checkpoint) always run.

The node knows no service: a service that needs more than this loop (the world's
clock, the learner's checkpoints, the action node's region reload) adds ticks,
handlers and exit hooks to a ``Node`` in its own ``node.py``. The clock is injectable
so those additions have unit tests over ``LocalBus`` without sleeping.
"""

from __future__ import annotations

import logging
import signal
import threading
import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from . import messages as m
from .bus import Bus

log = logging.getLogger("curiobot.node")
Clock = Callable[[], float]


@dataclass
class Service:
    """A service core and its wiring: the inputs it handles and the queries it answers."""

    name: str
    core: Any
    inputs: dict[type, Callable[[Any], list[Any]]]
    answers: dict[type, Callable[[], object]] = field(default_factory=dict)
    counts: Callable[[], dict[str, int]] | None = None
    """what the core counted, logged with the bus's counts when the node stops (the hub's tutor
    rewards heard, credited and refused)."""


def bind(bus: Bus, service: Service, skip: tuple[type, ...] = ()) -> None:
    """Subscribe each input to its method and publish whatever the method returns."""
    for cls, method in service.inputs.items():
        if cls in skip:
            continue

        def handle(msg: Any, method: Callable[[Any], list[Any]] = method) -> None:
            for out in method(msg):
                bus.publish(out)

        bus.subscribe(cls, handle)


_NODES: weakref.WeakSet[Node] = weakref.WeakSet()
"""every node of this process (several when services are composed in it)."""


def stop_all() -> None:
    """Ask every node of this process to stop (SIGTERM of a composed process)."""
    for node in list(_NODES):
        node.stop.set()


class Node:
    def __init__(self, name: str, bus: Bus, service: Service | None = None, clock: Clock = time.monotonic) -> None:
        self.name, self.bus, self.service, self.clock = name, bus, service, clock
        self.stop = threading.Event()
        _NODES.add(self)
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
        """Call ``fn`` every ``period`` seconds of the node's clock from the loop."""
        self.ticks.append((period, fn))
        self._next.append(self.clock() + period)

    def run(self) -> int:
        if threading.current_thread() is threading.main_thread():
            # composed, a node runs in a thread of its own and the process's main thread stops them all
            for sig in (signal.SIGTERM, signal.SIGINT):
                signal.signal(sig, lambda *_: self.stop.set())
        self.bus.declare_alive(self.name)
        log.info("%s: running", self.name)
        try:
            while not self.stop.is_set():
                self.bus.process(timeout=self._wait())
                self.tick()
            self._drain()
        finally:
            self.close()
        return 0

    def close(self) -> None:
        """Run the exit hooks and close the bus (also when a hook fails)."""
        for hook in self.on_exit:
            try:
                hook()
            except OSError as exc:  # a full or read-only disk: one line, the file named
                if exc.filename is None:
                    log.exception("%s: exit hook failed", self.name)
                else:
                    log.error("%s: cannot write %s: %s (at exit)", self.name, exc.filename, exc.strerror)
            except Exception:  # one failing hook must not keep the others from running
                log.exception("%s: exit hook failed", self.name)
        stats = dict(self.bus.stats)
        if self.service is not None and self.service.counts is not None:
            stats |= self.service.counts()
        self.bus.close()
        log.info("%s: stopped (%s)", self.name, stats)

    def _drain(self, budget: float = 3.0) -> None:
        """Handle what is still queued (the recorder's backlog) before closing, within a budget."""
        deadline = self.clock() + budget
        while self.clock() < deadline and self.bus.process(timeout=0.05):
            pass

    def _wait(self) -> float:
        if not self._next:
            return 0.1
        return max(0.0, min(0.1, min(self._next) - self.clock()))

    def tick(self) -> None:
        """Call every periodic function that is due (the loop calls this between deliveries)."""
        now = self.clock()
        for i, (period, fn) in enumerate(self.ticks):
            if now >= self._next[i]:
                self._next[i] = max(self._next[i] + period, now - period)
                fn()
