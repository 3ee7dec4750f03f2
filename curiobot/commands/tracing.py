"""Where a lock-step step goes, from the traces a process set writes with ``CURIOBOT_TRACE``.

Every ZenohBus of a process started with ``CURIOBOT_TRACE=FOLDER`` writes, when it closes,
the times of its messages (``curiobot.shared.bus.TRACE_ENV``): when each arrived (the zenoh
callback's start and end), when the loop delivered it (decode, journal, handlers) and when
each of its own went out (start, encoded, put). All are ``perf_counter_ns``, one clock for
every process of the host, so the six stages of a step line up across processes.

A step is a chain: raw(t) -> fusion -> percept(t) -> motivation -> learning(t) -> rewards ->
rewards(t) -> action -> motor(t) -> recorder -> recorded(t) -> world -> raw(t+1) (the world
steps on the later of motor(t) and recorded(t)). Each stage splits into consecutive parts:

- ``transport``: from the producer's put starting to the consumer's callback starting
  (zenoh's put, its client -> router -> client leg, and the wait for a thread to run the
  callback; measured from the put's start, since on a busy machine the message may arrive
  before the producer's put has returned);
- ``callback``: the bus's zenoh callback (copying the bytes out; the recorder journals and
  decodes there, and sends its acknowledgement from there);
- ``queue``: from the callback's end to the node loop taking the message from the inbox;
- ``handle``: from the loop taking it to the answer's publish starting (decode with the
  codec's checks, the journal, the core's work);
- ``encode``: the answer's codec (its put is the next stage's transport).

The parts follow each other along the step's critical path (a stage beside it, such as the
recorder's when motor(t) reaches the world after recorded(t), counts zero for that step), so
per step they add up to the step exactly; their means over the steps add up to the mean step.
"""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from curiobot import registry
from curiobot.shared.keys import TOPICS


def _type(suffix: str) -> str:
    return TOPICS[suffix].__name__


CHAIN: tuple[tuple[str, tuple[str, ...], str, int], ...] = tuple(
    (s.name, tuple(_type(k) for k in s.chain), _type(s.publishes[0]), int(s.drives_loop))
    for s in sorted((s for s in registry.SPECS if s.chain), key=lambda s: s.drives_loop)
)
"""(service, what of step t starts its stage (the later to arrive), what it answers, and that
answer's step after t), from the registry's ``chain``s in its order, the loop's driver last:
the world answers raw(t+1) on the later of motor(t) and recorded(t)."""
PRODUCER = {_type(k): s.name for s in registry.SPECS for k in s.publishes}
"""message type -> the service that publishes it."""
PARTS = ("transport", "callback", "queue", "handle", "encode")

Events = dict[tuple[str, str, int], list[int]]


def load(folder: Path) -> dict[str, Events]:
    """Each service's events by (kind, type, step): the first of each (a repeated step's
    later copies are left out)."""
    out: dict[str, Events] = {}
    for path in sorted(Path(folder).glob("*.trace")):
        service = path.name.rsplit("-", 1)[0]
        events = out.setdefault(service, {})
        for line in filter(None, path.read_text().splitlines()):  # a quiet service's trace may be empty
            kind, name, t, *times = json.loads(line)
            events.setdefault((kind, name, t), times)
    return out


def _stage(
    events: dict[str, Events], service: str, inputs: tuple[str, ...], cout: str, after: int, t: int
) -> tuple[dict[str, int], str] | None:
    """The parts of one stage of step t in ns and the input that released it, or None if a
    message of it is not traced."""
    mine = events.get(service, {})
    arrivals = [(mine[("arrive", c, t)], c) for c in inputs if ("arrive", c, t) in mine]
    if not arrivals:
        return None
    arrive, cin = max(arrivals)  # the later input releases the stage
    sent = events.get(PRODUCER[cin], {}).get(("publish", cin, t))
    deliver = mine.get(("deliver", cin, t))
    answer = mine.get(("publish", cout, t + after))
    if sent is None or deliver is None or answer is None:
        return None
    start = answer[0]
    callback_end = min(arrive[1], start)  # the recorder answers from its callback
    queue_end = max(callback_end, min(deliver[0], start))
    parts = {
        "transport": arrive[0] - sent[1],
        "callback": callback_end - arrive[0],
        "queue": queue_end - callback_end,
        "handle": start - queue_end,
        "encode": answer[1] - answer[0],
    }
    return parts, cin


def _critical(found: list[tuple[dict[str, int], str]]) -> list[dict[str, int]]:
    """The stages of one step on its critical path, the others as zeros: walking back from
    the world, a stage is on it when its answer is what released the next stage on it (when
    motor(t) reaches the world after recorded(t), the recorder's stage ran beside the path,
    not on it, and counting it would add up to more than the step)."""
    out: list[dict[str, int]] = []
    need = None
    for (_, _, cout, _), (parts, cin) in zip(reversed(CHAIN), reversed(found), strict=True):
        on_path = need is None or cout == need
        out.append(parts if on_path else dict.fromkeys(parts, 0))
        need = cin if on_path else need
    return out[::-1]


def breakdown(events: dict[str, Events], skip: float = 0.1) -> dict:
    """Mean ms of every part of every stage over the steps whose whole chain is traced,
    leaving out the first and last ``skip`` of the run (start-up, shutdown): per part summed
    over the stages (``parts``), per stage (``stages``), the mean and median step, and how
    many steps."""
    world = events.get("world", {})
    raws = sorted(t for (kind, name, t) in world if kind == "publish" and name == "Raw")
    if len(raws) < 3:
        raise ValueError("the trace holds fewer than three steps of the world")
    lo, hi = raws[int(len(raws) * skip)], raws[int(len(raws) * (1 - skip)) - 1]
    rows: dict[str, dict[str, list[int]]] = {s: {p: [] for p in PARTS} for s, *_ in CHAIN}
    steps: list[int] = []
    for t in range(lo, hi):
        found = [_stage(events, service, inputs, cout, after, t) for service, inputs, cout, after in CHAIN]
        if any(s is None for s in found) or ("publish", "Raw", t + 1) not in world:
            continue
        for (service, *_), parts in zip(CHAIN, _critical(found), strict=True):  # type: ignore[arg-type]
            for p, ns in parts.items():
                rows[service][p].append(ns)
        steps.append(world[("publish", "Raw", t + 1)][1] - world[("publish", "Raw", t)][1])  # put start to put start
    if not steps:
        raise ValueError("no step of the trace has its whole chain traced")

    def ms(ns: list[int]) -> float:
        return round(statistics.fmean(ns) / 1e6, 3)

    stages = {s: {p: ms(v) for p, v in parts.items()} for s, parts in rows.items()}
    return {
        "steps": len(steps),
        "step_ms_mean": ms(steps),
        "step_ms_median": round(statistics.median(steps) / 1e6, 3),
        "parts": {p: round(sum(stages[s][p] for s in stages), 3) for p in PARTS},
        "stages": stages,
    }


def describe(breakdown: dict) -> list[str]:
    """The breakdown in a few lines, as ``curiobot up --trace`` prints it."""
    parts = breakdown["parts"]
    sums = " + ".join(f"{name} {ms:.2f}" for name, ms in parts.items())
    stages = "  ".join(f"{name} {sum(p.values()):.2f}" for name, p in breakdown["stages"].items())
    return [
        f"curiobot up: where a step went (mean ms over {breakdown['steps']} steps; median step "
        f"{breakdown['step_ms_median']:.2f}):",
        f"  step {breakdown['step_ms_mean']:.2f} = {sums}",
        f"  by stage: {stages}",
    ]
