"""The Bus: how cores' messages travel. ``LocalBus`` in one process, ``ZenohBus`` between processes.

Both route a message by its type (one type per key, see ``curiobot.shared.keys``) and deliver in
the caller's thread from ``process()``: zenoh callbacks only hand bytes to a bounded
queue, never call zenoh or a core. A malformed message is dropped, counted in
``stats`` and logged; it never reaches a handler.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import threading
import time
from collections import Counter, deque
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from . import codec
from . import messages as m
from .config import ConfigError
from .handoff import Handoff
from .inbox import Item, JournalledInbox
from .journal import Journal
from .keys import TOPICS, USER_TYPES, Keys
from .lazy import lazy_import
from .secure import CREDENTIALS, login_refused, secure_client
from .session import DEFAULT_ZENOH_CONFIG, zenoh_config
from .window import StepWindow

if TYPE_CHECKING:
    import zenoh
else:
    zenoh = lazy_import("zenoh")  # the process set's (curiobot[set]): LocalBus and the library need none of it

log = logging.getLogger("curiobot.bus")
Handler = Callable[[Any], None]


TRACE_ENV = "CURIOBOT_TRACE"
"""a folder: every ZenohBus of a process with this set traces its messages and writes the
trace there as ``<service>-<pid>.trace`` when it closes (``curiobot up --trace`` sets it
for a whole set: the breakdown of a step, ``curiobot.commands.tracing``). Times are ``perf_counter_ns``: CLOCK_MONOTONIC,
one clock for every process of a host. For benchmarks: a trace is held in memory."""
TRACE_LIMIT = 120_000
"""events a bus traces at most: ~10,000 steps of the recorder (~12 events a step, each
arrival holding its payload until the trace is written)."""
_TYPES: dict[str, type] = {cls.__name__: cls for cls in TOPICS.values()}


class Bus(Protocol):
    """What a node needs of a transport: typed pub/sub, queries, liveliness."""

    keys: Keys
    stats: Counter[str]

    def publish(self, msg: object) -> None:
        """Send ``msg`` on the key of its type."""

    def inject(self, msg: object) -> None:
        """Hand ``msg`` to this bus's own handlers now, as if it had arrived (a query's answer
        a service must handle like an input: journalled where the bus journals)."""
        ...

    def subscribe(self, cls: type, handler: Handler) -> None:
        """Call ``handler(msg)`` from ``process`` for every message of type ``cls``."""

    def on_arrival(self, cls: type, handler: Handler) -> None:
        """Call ``handler(msg)`` as a message of type ``cls`` arrives, before it waits for
        ``process`` (and after the journal, where the bus journals arrivals): on zenoh's
        threads for a ZenohBus, so quick and thread-safe. Subscribes, as ``subscribe`` does."""

    def process(self, timeout: float | None = 0.0) -> int:
        """Deliver what has arrived (waiting up to ``timeout`` for the first); the count."""

    def serve(self, cls: type, answer: Callable[[], object]) -> None:
        """Answer queries on ``cls``'s key with ``answer()``."""

    def query(self, cls: type, timeout: float = 2.0) -> list[Any]:
        """Every answer to a query on ``cls``'s key."""

    def declare_alive(self, service: str) -> None:
        """Hold the liveliness token ``alive/<service>`` while the bus is open."""

    def alive(self, timeout: float = 1.0) -> list[str]:
        """The services whose token is present now."""

    def watch_alive(self, handler: Callable[[str, bool], None]) -> None:
        """Call ``handler(service, present)`` from ``process`` for every token that
        appears (also those already there) or vanishes."""

    def close(self) -> None:
        """Release everything; the bus is unusable afterwards."""

    @property
    def newest(self) -> int:
        """The newest step this bus has delivered, its step window's anchor (-1: none, or no window)."""
        ...

    @property
    def handled_upto(self) -> int | None:
        """The journal's ``written`` as of the last record delivered, when the bus journals on
        arrival (else None: every journalled record has been handled)."""
        ...

    def resume_clock(self, t: int) -> None:
        """A restarted service's newest step from its checkpoint (a bus without a step window
        ignores it)."""


class LocalBus:
    """In-process, single-threaded, deterministic FIFO delivery.

    ``process()`` delivers every queued message, including those its handlers publish,
    in publication order; handlers of one type run in subscription order. With
    ``through_codec`` every message is encoded and decoded on the way (contract tests).
    """

    def __init__(self, keys: Keys | None = None, through_codec: bool = False) -> None:
        self.keys = keys or Keys()
        self.stats: Counter[str] = Counter()
        self._handlers: dict[type, list[Handler]] = {}
        self._arrivals: dict[type, list[Handler]] = {}
        self._queue: deque[object] = deque()
        self._through_codec = through_codec
        self._answers: dict[type, Callable[[], object]] = {}
        self._alive: set[str] = set()
        self._watchers: list[Callable[[str, bool], None]] = []

    def publish(self, msg: object) -> None:
        if self._through_codec:
            msg = codec.decode(type(msg), codec.encode(msg))
        for h in self._arrivals.get(type(msg), ()):
            h(msg)
        self._queue.append(msg)

    def subscribe(self, cls: type, handler: Handler) -> None:
        self._handlers.setdefault(cls, []).append(handler)

    def on_arrival(self, cls: type, handler: Handler) -> None:
        self._arrivals.setdefault(cls, []).append(handler)

    def inject(self, msg: object) -> None:
        for h in self._handlers.get(type(msg), ()):
            h(msg)

    def process(self, timeout: float | None = 0.0) -> int:
        n = 0
        q, handlers = self._queue, self._handlers
        while q:
            msg = q.popleft()
            n += 1
            for h in handlers.get(type(msg), ()):
                h(msg)
        self.stats["delivered"] += n
        return n

    def serve(self, cls: type, answer: Callable[[], object]) -> None:
        self._answers[cls] = answer

    def query(self, cls: type, timeout: float = 2.0) -> list[Any]:
        """The answer of the one queryable, synchronously (none served: no answers)."""
        answer = self._answers.get(cls)
        if answer is None:
            return []
        msg = answer()
        return [codec.decode(cls, codec.encode(msg)) if self._through_codec else msg]

    def declare_alive(self, service: str) -> None:
        self._alive.add(service)
        for watch in self._watchers:
            watch(service, True)

    def vanish(self, service: str) -> None:
        """Withdraw a token, as a killed process's vanishes (tests)."""
        self._alive.discard(service)
        for watch in self._watchers:
            watch(service, False)

    def alive(self, timeout: float = 1.0) -> list[str]:
        return sorted(self._alive)

    def watch_alive(self, handler: Callable[[str, bool], None]) -> None:
        self._watchers.append(handler)
        for service in sorted(self._alive):
            handler(service, True)

    def close(self) -> None:
        self._queue.clear()
        self._alive.clear()

    @property
    def newest(self) -> int:
        return -1  # no step window: every message is delivered in order

    @property
    def handled_upto(self) -> int | None:
        return None  # no journal of its own

    def resume_clock(self, t: int) -> None:
        pass


class ZenohBus:
    """A real zenoh session: BLOCK congestion control, a bounded inbox, always closed.

    Three rooms: this class is the transport (the session, its publishers, subscribers,
    queryables and liveliness, and the trace); what its callbacks hand over waits in a
    ``JournalledInbox`` (``shared/inbox.py``); a ``StepWindow`` (``shared/window.py``) says
    which steps may reach the handlers."""

    def __init__(
        self,
        keys: Keys | None = None,
        config: Any = None,
        *,
        inbox: int = 4096,
        user: str = "observer",
        ahead: int | None = None,
        run: str = "",
        handoff: Handoff | None = None,
    ) -> None:
        """``ahead``: the step window (see the attribute); ``run``: the run this bus belongs to;
        ``handoff``: the services composed with this one in its process (``shared/handoff.py``)."""
        self._zenoh = zenoh
        self.keys = keys or Keys()
        self.user = user
        """who this session publishes as: the last chunk of its keys under ``keys.BY_USER``
        (in a secured set, the role of the user it logged in as, ``tutor`` for ``tutor`` or a
        fleet's ``r1.tutor``; the router lets it put on no other)."""
        self.stats: Counter[str] = Counter()
        self.session: Any = zenoh.open(config if config is not None else zenoh_config())
        self.handoff = handoff
        """the services composed with this one (None: none): what the hand-off carries goes
        between them in-process, and never through this session."""
        self.inbox = JournalledInbox(inbox, self.stats)
        """what zenoh's threads hand to the loop, and the journal beside it."""
        self.window = StepWindow(ahead)
        """which steps may reach the handlers."""
        self._handlers: dict[type, list[Handler]] = {}
        self._publishers: dict[type, Any] = {}
        self._answers: dict[type, Callable[[], object]] = {}
        self._watchers: list[Callable[[str, bool], None]] = []
        self._keep: list[Any] = []  # subscribers, queryables and tokens live as long as the bus
        self._closed = False
        self._arrivals: dict[type, list[Handler]] = {}
        self._count_lock = threading.Lock()
        """counts kept from zenoh's threads and the loop's (``_shed``)."""
        self._polled: list[tuple[type, Any]] = []
        """subscriptions whose samples wait in a zenoh channel until ``process`` (``subscribe_polled``)."""
        self.trace: list[tuple[Any, ...]] | None = [] if os.environ.get(TRACE_ENV) else None
        """when each message arrived (the zenoh callback's start and end), was delivered (the
        loop's decode, journal and handlers) and each publish (start, encoded, put): ``TRACE_ENV``."""
        self._name = "observer"
        self.run = run
        """the run this bus belongs to (``up``'s token, ``Control.run``): every ``Control`` it
        publishes carries it, and one that names another run is refused (empty: no check)."""
        if handoff is not None:
            handoff.join(self)  # once it can take what it is handed

    def keep_journal(self, journal: Journal, on_arrival: bool = False) -> None:
        """Append every message this bus delivers to ``journal`` first: as it is handled, or
        ``on_arrival`` (zenoh's thread: an observer whose backlog must outlive a kill, the
        recorder, and that needs no order)."""
        self.inbox.keep(journal, on_arrival)

    @property
    def journal(self) -> Journal | None:
        """The journal this bus keeps (None: none)."""
        return self.inbox.journal

    @property
    def ahead(self) -> int | None:
        """The step window: how far ahead of the newest step a message may be (None: no window)."""
        return self.window.ahead

    @property
    def handled_upto(self) -> int:
        """The journal's ``written`` as of the last record this bus delivered (all of them,
        unless it journals on arrival): ``Journal.handled`` takes it."""
        return self.inbox.handled_upto

    @property
    def newest(self) -> int:
        """the newest step this bus has delivered (-1: none yet); the step window's anchor."""
        return self.window.newest

    def resume_clock(self, t: int) -> None:
        """A restarted service's newest step from its checkpoint: the step window holds from
        the first message on, as it would after replaying the whole journal."""
        self.window.resume(t)

    # --- pub/sub ---------------------------------------------------------------
    def publish(self, msg: object) -> None:
        cls = type(msg)
        if self.run and isinstance(msg, m.Control):
            msg = dataclasses.replace(msg, run=self.run)
        pub = self._publishers.get(cls)
        if pub is None:
            pub = self.session.declare_publisher(
                self.keys.publish_key(cls, self.user), congestion_control=self._zenoh.CongestionControl.BLOCK
            )
            self._publishers[cls] = pub
        trace = self.trace
        if trace is None:
            payload = codec.encode(msg)
            pub.put(payload)
        else:
            start = time.perf_counter_ns()
            payload = codec.encode(msg)
            encoded = time.perf_counter_ns()
            pub.put(payload)
            self._traced(("publish", cls.__name__, getattr(msg, "t", -1), start, encoded, time.perf_counter_ns()))
        if self.handoff is not None and cls in self.handoff.carries:
            self.handoff.deliver(self, msg, payload)
        self.stats["published"] += 1

    def wants(self, cls: type) -> bool:
        """Whether a handler here takes messages of ``cls`` (the hand-off asks)."""
        return cls in self._handlers

    def hand(self, msg: object, payload: bytes | None = None) -> None:
        """A message of a service composed with this one, as the object it is, with the bytes
        its sender encoded it to (for the journal): queued like one from zenoh (no decode; the
        window, the run check and the journal as for any)."""
        arrived = time.perf_counter_ns() if self.trace is not None else 0
        self.inbox.put(("object", type(msg), (msg, payload), 0))
        if self.trace is not None:
            self._traced(("arrive", type(msg).__name__, getattr(msg, "t", -1), arrived, time.perf_counter_ns()))

    def subscribe(self, cls: type, handler: Handler) -> None:
        if any(c is cls for c, _ in self._polled):
            raise ValueError(f"{cls.__name__} is already subscribed polled")
        if cls not in self._handlers:
            self._handlers[cls] = []
            if self.handoff is None or cls not in self.handoff.carries:  # carried: from its group, never zenoh

                def on_sample(sample: Any, c: type = cls) -> None:
                    self._enqueue(c, sample)

                self._keep.append(self.session.declare_subscriber(self.keys.subscribe_key(cls), on_sample))
        self._handlers[cls].append(handler)

    def subscribe_polled(self, cls: type, handler: Handler, keep: int = 100_000) -> None:
        """Like ``subscribe``, for an observer that need not wake for every message (``curiobot
        up``'s progress line): what arrives waits in a zenoh ring channel, with no Python
        callback and no thread switch per message, until ``process`` drains it. Messages stay
        in order within the key, not across keys. A ring keeps the newest ``keep``: an
        observer that stops polling loses the oldest, and never makes the loop wait (a full
        channel that blocked would, through the router, stop every publisher). An observer's:
        what it takes is journalled when handled, never on arrival, and a type is taken
        either this way or by ``subscribe``, not both (each message would come twice)."""
        polled = any(c is cls for c, _ in self._polled)
        if cls in self._handlers and not polled:
            raise ValueError(f"{cls.__name__} is already subscribed with a callback")
        handlers = self._handlers.setdefault(cls, [])
        if not polled:
            sub = self.session.declare_subscriber(self.keys.subscribe_key(cls), zenoh.handlers.RingChannel(keep))
            self._polled.append((cls, sub))
            self._keep.append(sub)
        handlers.append(handler)

    def on_arrival(self, cls: type, handler: Handler) -> None:
        self._arrivals.setdefault(cls, []).append(handler)
        self.subscribe(cls, lambda msg: None)  # the key's subscriber (its queue is what handlers see)

    def _enqueue(self, cls: type, sample: Any) -> None:
        """Runs on a zenoh thread: copy the bytes out and hand them over, nothing else."""
        arrived = time.perf_counter_ns() if self.trace is not None else 0
        payload = _payload_of(cls, sample)
        if self._shed(cls, payload):
            return
        hooks = self._arrivals.get(cls)
        msg: object = None
        if hooks:
            try:  # decoded once: the loop delivers this object, not the bytes again
                msg = codec.decode(cls, payload)
            except codec.DecodeError:
                pass  # the bytes go on, to be counted and logged when the loop delivers them
        self.inbox.arrive(cls, payload, msg)
        if msg is not None and self.inbox.write_error is None:
            for hook in hooks or ():
                hook(msg)
        if self.trace is not None:
            self._traced(("arrive", cls.__name__, payload, arrived, time.perf_counter_ns()))

    def _shed(self, cls: type, payload: bytes) -> bool:
        """Runs on a zenoh thread, before a message is journalled or queued: whether to drop
        it at once, counted and logged as the loop would have — bytes that do not start as a
        message does, or a step that the window refuses whatever happens meanwhile (long
        past, or more than ``SHED_AHEAD`` steps ahead). A flood of them then costs each
        service a peek (``codec.peek_t``), not a place in its inbox ahead of the loop's own
        messages, a decode and, for the recorder, a journal record."""
        t = codec.peek_t(payload)
        if t is None:
            self._malformed(cls, "not a message's encoding")
            return True
        refused = self.window.shed(cls, t)
        if refused is not None:
            self._refuse(cls, *refused)
        return refused is not None

    def _malformed(self, cls: type, why: object) -> None:
        """Count bytes that are no message of ``cls`` and log it (the first 10, then every 1000th)."""
        with self._count_lock:
            self.stats["dropped_malformed"] += 1
            count = self.stats["dropped_malformed"]
        if count <= 10 or count % 1000 == 0:
            log.warning("dropped malformed message on %s (%d so far): %s", self.keys.for_type(cls), count, why)

    def process(self, timeout: float | None = 0.0) -> int:
        """Deliver queued messages: wait up to ``timeout`` for the first, then drain."""
        if self.inbox.write_error is not None:
            raise self.inbox.write_error
        n = 0
        for cls, sub in self._polled:
            while (sample := sub.try_recv()) is not None:
                n += self._deliver(("msg", cls, _payload_of(cls, sample), 0))
        item = self.inbox.take(timeout if not n else 0)
        while item is not None:
            n += self._deliver(item)
            item = self.inbox.take(0)
        return n

    def _deliver(self, item: Item) -> int:
        if self.trace is None:
            return self._deliver_one(item)
        start = time.perf_counter_ns()
        n = self._deliver_one(item)
        if item[0] in ("msg", "object"):
            what = item[2] if item[0] == "msg" else getattr(item[2][0], "t", -1)
            self._traced(("deliver", item[1].__name__, what, start, time.perf_counter_ns()))
        return n

    def _traced(self, event: tuple[Any, ...]) -> None:
        """One event of the trace (up to ``TRACE_LIMIT``; a list's append is atomic across threads)."""
        if self.trace is not None and len(self.trace) < TRACE_LIMIT:
            self.trace.append(event)

    def _deliver_one(self, item: Item) -> int:
        kind, cls, payload, number = item
        self.inbox.delivered(number)
        if kind == "alive":
            for watch in self._watchers:
                watch(*payload)
            return 0
        if kind == "query":
            answer = self._answers[cls]()
            payload.reply(self.keys.for_type(cls), codec.encode(answer))
            return 0
        encoded: bytes | None = payload
        if kind == "object":  # handed over by a composed service, or decoded as it arrived
            msg, encoded = payload
        else:
            try:
                msg = codec.decode(cls, payload)
            except codec.DecodeError as exc:
                self._malformed(cls, exc)
                return 0
        if not self._admit(cls, msg.t) or not self._this_run(msg):
            return 0
        self.stats["received"] += 1
        self.inject(msg, encoded)
        return 1

    def _admit(self, cls: type, t: int, replaying: bool = False) -> bool:
        """The step window: whether a message of step ``t`` may reach the handlers (and move
        the newest step), else refused, counted and logged. Replaying a journal applies it
        again, so that what was refused live (a bus that journals on arrival keeps it) is
        refused again, and cannot move the window a restarted service resumes with."""
        refused = self.window.admit(cls, t)
        if self.window.followed is not None:
            first, last = self.window.followed
            log.warning("steps %d..%d in a row beyond the window: following them (the loop moved on)", first, last)
            self.window.followed = None
        if refused is not None:
            reason, detail = refused
            self._refuse(cls, f"{'replayed_' if replaying else ''}{reason}", detail)
        return refused is None

    def inject(self, msg: object, payload: bytes | None = None) -> None:
        """``payload``: ``msg``'s bytes as they came (journalled as they are, not encoded again)."""
        self.inbox.handling(msg, payload)
        for h in self._handlers.get(type(msg), ()):
            h(msg)

    def replay(self) -> int:
        """Hand every journalled message to the handlers again, in order (a restarted service
        rebuilding its state; what they publish meanwhile is dropped: it was sent before).
        Returns how many."""
        journal = self.inbox.journal
        if journal is None:
            return 0
        n = 0
        self.publish = lambda msg: None  # type: ignore[method-assign]
        try:
            for msg in journal.messages():
                t: int = getattr(msg, "t", -1)
                if not self.inbox.on_arrival:  # journalled as handled: every record was admitted
                    self.window.resume(t)
                elif not self._admit(type(msg), t, replaying=True) or not self._this_run(msg, replaying=True):
                    continue  # journalled as it came: what the window refused then, it refuses again
                for h in self._handlers.get(type(msg), ()):
                    h(msg)
                n += 1
        finally:
            del self.publish  # the class's own method again
        self.stats["replayed"] = n
        return n

    def _this_run(self, msg: object, replaying: bool = False) -> bool:
        """Whether a ``Control`` is for this bus's run (any other message: yes), else refused,
        counted and logged: a command for another run, or naming none, stops nothing here."""
        if not isinstance(msg, m.Control) or not self.run or msg.run == self.run:
            return True
        why = "replayed_" if replaying else ""
        detail = f"{msg.command} for run {msg.run or '(none)'!r}, not this run"
        self._refuse(m.Control, f"{why}other_run", detail)
        return False

    def _refuse(self, cls: type, reason: str, detail: str) -> None:
        """Count a well-formed message refused for ``reason`` and log it (the first 10, then
        every 1000th of that reason): the service keeps running."""
        key = f"refused_{reason}"
        with self._count_lock:  # from the loop and from zenoh's threads (``_shed``)
            self.stats[key] += 1
            count = self.stats[key]
        if count <= 10 or count % 1000 == 0:
            log.warning("refused a message on %s (%d so far): %s", self.keys.for_type(cls), count, detail)

    # --- queries and liveliness ---------------------------------------------------
    def serve(self, cls: type, answer: Callable[[], object]) -> None:
        """Answer queries on ``cls``'s key with ``answer()`` (called in ``process``)."""
        self._answers[cls] = answer

        def on_query(query: Any, c: type = cls) -> None:
            self.inbox.put(("query", c, query, 0))

        self._keep.append(self.session.declare_queryable(self.keys.for_type(cls), on_query))

    def query(self, cls: type, timeout: float = 2.0) -> list[Any]:
        """Ask every queryable of ``cls``'s key; the valid answers."""
        out: list[Any] = []
        for reply in self.session.get(self.keys.for_type(cls), timeout=timeout):
            if reply.ok is None:
                continue
            try:
                out.append(codec.decode(cls, reply.ok.payload.to_bytes()))
            except codec.DecodeError as exc:
                self.stats["dropped_malformed"] += 1
                log.warning("dropped malformed reply: %s", exc)
        return out

    def declare_alive(self, service: str) -> None:
        self._name = service
        self._keep.append(self.session.liveliness().declare_token(self.keys.alive(service)))

    def alive(self, timeout: float = 1.0) -> list[str]:
        """Services whose liveliness token is present now."""
        names = []
        for reply in self.session.liveliness().get(self.keys.alive_any, timeout=timeout):
            if reply.ok is not None:
                names.append(str(reply.ok.key_expr).rsplit("/", 1)[-1])
        return sorted(set(names))

    def watch_alive(self, handler: Callable[[str, bool], None]) -> None:
        self._watchers.append(handler)
        if len(self._watchers) > 1:
            return  # one liveliness subscriber serves every watcher

        def on_token(sample: Any) -> None:
            """Runs on a zenoh thread: hand the event over, nothing else."""
            name = str(sample.key_expr).rsplit("/", 1)[-1]
            self.inbox.put(("alive", None, (name, sample.kind == zenoh.SampleKind.PUT), 0))

        self._keep.append(self.session.liveliness().declare_subscriber(self.keys.alive_any, on_token, history=True))

    def publish_raw(self, cls: type, payload: bytes) -> None:
        """Put arbitrary bytes on ``cls``'s key (fault-injection tests and tools)."""
        key = self.keys.publish_key(cls, self.user)
        self.session.put(key, payload, congestion_control=self._zenoh.CongestionControl.BLOCK)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for obj in reversed(self._keep):
            try:
                obj.undeclare()
            except Exception:  # already gone with a closing session
                pass
        self._keep.clear()
        if self.handoff is not None:
            self.handoff.leave(self)
        self.session.close()
        if self.inbox.journal is not None:
            self.inbox.journal.close()
        if self.trace:
            self._write_trace(Path(os.environ[TRACE_ENV]))

    def _write_trace(self, folder: Path) -> None:
        """The trace as JSON lines [kind, type, step, times...] (each payload's step decoded
        now, off the loop; -1 for one that does not decode)."""
        lines = []
        for kind, name, what, *times in self.trace or ():
            if kind in ("arrive", "deliver") and isinstance(what, bytes):  # else handed over in-process: the step
                try:
                    what = codec.decode(_TYPES[name], what).t
                except (codec.DecodeError, AttributeError, KeyError):
                    what = -1
            lines.append(json.dumps([kind, name, what, *times]))
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{self._name}-{os.getpid()}.trace").write_text("\n".join(lines) + "\n")

    def __enter__(self) -> ZenohBus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _payload_of(cls: type, sample: Any) -> bytes:
    """A sample's bytes; under ``keys.BY_USER``, re-encoded with ``user`` the key's last chunk
    (who the router let put it), whatever the sender wrote there. Bytes that do not decode
    pass as they are, to be counted as malformed where they are delivered."""
    payload: bytes = sample.payload.to_bytes()
    if cls not in USER_TYPES:
        return payload
    try:
        msg: Any = codec.decode(cls, payload)
    except codec.DecodeError:
        return payload
    user = str(sample.key_expr).rsplit("/", 1)[-1]
    return payload if msg.user == user else codec.encode(dataclasses.replace(msg, user=user))


REFUSED_FOR = 2.0
"""seconds a router must go on refusing sessions, its port open, before that is a refused login."""


def open_zenoh_bus(
    robot: str,
    zenoh_file: Path | str | None = None,
    connect: list[str] | None = None,
    wait: float = 0.0,
    inbox: int = 200_000,
    secure: Path | str | None = None,
    user: str = "observer",
    ahead: int | None = None,
    run: str = "",
    handoff: Handoff | None = None,
    login: str | None = None,
) -> ZenohBus:
    """A session from a config file and endpoints, retrying for ``wait`` seconds (a service
    may start before its router); an unreachable router is then a one-line ConfigError.
    With ``secure`` (a directory of ``curiobot secure init``) it logs in as ``login`` (default
    ``user``: a fleet's robot user, ``r1.tutor``, still puts as ``tutor``); a router that is
    there but refuses the login is a one-line ConfigError at once. ``ahead``, ``run`` and
    ``handoff``: the bus's step window, run and composed peers (``ZenohBus``)."""
    login = login or user
    deadline = time.monotonic() + wait
    refused_since: float | None = None
    while True:
        try:
            conf = zenoh_config(zenoh_file, connect=connect)
        except FileNotFoundError as exc:
            raise ConfigError(str(exc)) from None
        endpoints = connect or json.loads(conf.get_json("connect/endpoints"))
        if secure is not None:
            secure_client(conf, Path(secure), login, endpoints)
        try:
            return ZenohBus(Keys(robot), conf, inbox=inbox, user=user, ahead=ahead, run=run, handoff=handoff)
        except zenoh.ZError as exc:  # nothing listening there (yet), or a refused login
            where = ", ".join(endpoints) or str(zenoh_file or DEFAULT_ZENOH_CONFIG)
            now = time.monotonic()
            if not login_refused(endpoints):
                refused_since = None
            elif refused_since is None:
                refused_since = now
            # a router that is starting may accept connections before it takes sessions: a
            # refusal counts once it lasts REFUSED_FOR (or when there is no time to wait)
            if refused_since is not None and (now - refused_since >= REFUSED_FOR or now >= deadline):
                how = f"as user {login!r} with {Path(secure) / CREDENTIALS}" if secure else "without credentials"
                raise ConfigError(
                    f"the router at {where} refused this session {how}: wrong or missing credentials "
                    "(a secured set needs --secure DIR), or tcp/ where the router speaks tls/"
                ) from None
            if time.monotonic() < deadline:
                time.sleep(0.2)
                continue
            first = str(exc).split(" at ")[0]
            raise ConfigError(f"cannot reach zenoh ({where}): {first} — is the process set up (`make up`)?") from None
