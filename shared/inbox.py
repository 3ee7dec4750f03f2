"""The journalled inbox: what zenoh's threads hand to a service's loop (``ZenohBus``'s second room).

A zenoh callback copies a sample's bytes out and puts them here, nothing else; the loop
takes them in ``ZenohBus.process``. The inbox is bounded: a full one drops what comes,
counted (``dropped_overflow``), never blocks zenoh's thread. With a journal, every message
is appended to it before a handler sees it: as it is handled (a service's inputs, in the
order handled), or as it arrives (``on_arrival``: an observer whose backlog must outlive a
kill, the recorder), the journal and the inbox then in one order, so the records after the
last one delivered are exactly those still waiting.
"""

from __future__ import annotations

import queue
import threading
from collections import Counter
from typing import Any

from .journal import Journal

Item = tuple[str, Any, Any, int]
"""(kind "msg", "object", "query" or "alive", message type, payload (an "object" one: the message
itself, handed over by a composed service or decoded as it arrived, with its bytes or None),
journal record number or 0)."""


class JournalledInbox:
    """A bounded queue from zenoh's threads to the loop, with the journal beside it."""

    def __init__(self, size: int, stats: Counter[str]) -> None:
        # a SimpleQueue (C) bounded by its size, not a Queue, whose put and timed get go through
        # a Condition written in Python: a lock-step set spent 0.77-0.80 of the CPU (docs/benchmarks.md)
        self._queue: queue.SimpleQueue[Item] = queue.SimpleQueue()
        self._size = size
        self.stats = stats
        self.journal: Journal | None = None
        """every message delivered is appended here first (``curiobot.shared.journal``)."""
        self.on_arrival = False
        """journal each message as it arrives (zenoh's thread), not as it is handled."""
        self.write_error: OSError | None = None
        """a journal write that failed on zenoh's thread; the loop raises it."""
        self._lock = threading.Lock()
        self._delivered = 0
        """the journal's record number of the last message delivered, journalling on arrival."""

    def keep(self, journal: Journal | None, on_arrival: bool = False) -> None:
        """Journal every message from now on, as it is handled or ``on_arrival``."""
        self.journal, self.on_arrival = journal, on_arrival

    def arrive(self, cls: type, payload: bytes, msg: object = None) -> None:
        """Runs on a zenoh thread: journal the message if it is journalled as it comes, and
        queue it (journal and inbox in one order: zenoh may call back on several threads);
        ``msg``: the payload already decoded, which the loop then takes instead of the bytes."""
        kind, what = ("msg", payload) if msg is None else ("object", (msg, payload))
        if self.on_arrival and self.journal is not None and self.write_error is None:
            with self._lock:
                try:
                    self.journal.append_bytes(cls, payload)
                except OSError as exc:  # the node's loop raises it (an exception here would die with the thread)
                    self.write_error = exc
                else:
                    self.put((kind, cls, what, self.journal.written))
        else:
            self.put((kind, cls, what, 0))

    def put(self, item: Item) -> None:
        """Into the inbox, from a zenoh thread; a full inbox drops it, counted (two threads
        putting at once may each find room for the last place: the bound holds to within
        the threads zenoh calls back on)."""
        if self._queue.qsize() >= self._size:
            self.stats["dropped_overflow"] += 1
        else:
            self._queue.put_nowait(item)

    def take(self, timeout: float | None) -> Item | None:
        """The next item, waiting up to ``timeout`` (0 or None: not at all); None if none came."""
        try:
            return self._queue.get(timeout=timeout) if timeout else self._queue.get_nowait()
        except queue.Empty:
            return None

    def delivered(self, record: int) -> None:
        """The loop delivered the message of journal record ``record`` (0: not journalled as it came)."""
        if record:
            self._delivered = record

    def handling(self, msg: object, payload: bytes | None = None) -> None:
        """The loop is about to hand ``msg`` to its handlers: journal it now (``payload``: its
        bytes as they came, journalled as they are), unless it was as it came."""
        if self.journal is not None and not self.on_arrival:
            if payload is None:
                self.journal.append(msg)
            else:
                self.journal.append_bytes(type(msg), payload)

    @property
    def handled_upto(self) -> int:
        """The journal's ``written`` as of the last record delivered (all of them, unless it
        journals on arrival): ``Journal.handled`` takes it."""
        if self.journal is None:
            return 0
        return self._delivered if self.on_arrival else self.journal.written
