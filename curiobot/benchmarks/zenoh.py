"""``curiobot bench zenoh``: the lock-step set's rate and CPU a step against what zenoh allows.

The transport measured three ways in the same run: a round trip between two sessions in one
process (``zenoh_round_trip``), rings of relay processes that do nothing but pass a message on
(``relay_ring``, the relays in ``curiobot.benchmarks.relays``), and the set itself
(``lockstep_set``), untraced, insecure, traced and composed (``up --compose host``), against
the CPU the same loop costs in one process (``inprocess_cpu_ms``).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import queue
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

from curiobot.benchmarks.decoding import steady_messages
from curiobot.commands import tracing
from curiobot.commands.ports import free_port
from curiobot.commands.proctree import cpu_by_process, process_tree, resident_mb
from curiobot.runner import run
from curiobot.services.recorder.recorder import Recorder
from curiobot.services.world.snapshot import Checkpoint
from curiobot.shared import codec
from curiobot.shared import messages as m
from curiobot.shared.bus import LocalBus
from curiobot.shared.config import DEPLOY
from curiobot.shared.lazy import lazy_import
from curiobot.shared.loading import load_run_config
from curiobot.shared.session import zenoh_config

if TYPE_CHECKING:
    import zenoh
else:
    zenoh = lazy_import("zenoh")  # the process set's (curiobot[set])


def zenoh_round_trip(port: int, pings: int = 2000) -> float:
    """Median ms of a message there and back between two client sessions via a router
    (each side a Python callback and a queue, as the services receive), all three in this
    one process: no process is woken on the way (``relay_ring(2)`` is the same between
    processes)."""
    router = zenoh.open(zenoh_config(DEPLOY / "zenoh" / "router.json5", listen=[f"tcp/127.0.0.1:{port}"]))
    a = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]))
    b = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]))
    try:
        back: queue.Queue = queue.Queue()
        pong = b.declare_publisher("bench/pong", congestion_control=zenoh.CongestionControl.BLOCK)
        forward: queue.Queue = queue.Queue()
        b.declare_subscriber("bench/ping", lambda s: forward.put(s.payload.to_bytes()))
        a.declare_subscriber("bench/pong", lambda s: back.put(time.perf_counter()))
        ping = a.declare_publisher("bench/ping", congestion_control=zenoh.CongestionControl.BLOCK)
        time.sleep(0.5)
        rtts = []
        for _ in range(pings):
            start = time.perf_counter()
            ping.put(b"x" * 200)
            pong.put(forward.get(timeout=5))
            rtts.append(back.get(timeout=5) - start)
        return 1e3 * statistics.median(rtts)
    finally:
        for s in (a, b, router):
            s.close()


@dataclasses.dataclass(frozen=True)
class Ring:
    """One ring's figures: laps/s, and what the other relays counted."""

    laps_per_second: float
    forwarded: tuple[int, ...]
    """messages each of relays 1..hops-1 passed on (the start-up's strays and warm-up included)."""
    seen: int
    """messages the last relay took on every key of the ring."""
    cpu_us_per_lap: dict[str, float]
    """CPU microseconds a timed lap cost each process (all its threads), ``router`` and
    ``relay<i>``: a middle relay's is one message taken as a service takes it and one put."""

    def hop_cpu_us(self) -> tuple[float | None, float | None]:
        """(a middle relay's CPU a lap, the router's a message it routes), the median over
        the relays that neither start the ring nor take every key; None without them."""
        hops = len(self.forwarded) + 1
        middle = [self.cpu_us_per_lap[f"relay{i}"] for i in range(1, hops - 1) if f"relay{i}" in self.cpu_us_per_lap]
        router = self.cpu_us_per_lap.get("router")
        return (statistics.median(middle) if middle else None, router / hops if router is not None else None)


def relay_ring(hops: int, laps: int = 3000, messages: bool = False, peers: bool = False) -> Ring:
    """Laps/s of a message passed round a ring of ``hops`` processes through a router
    process, each receiving as a service does and doing nothing else: the transport's
    ceiling for the set's shape on this machine under its own load (the round trip is two
    sessions alone). ``peers``: the relays are peers connected to each other, no router
    (a deployment the set does not offer: what fewer hops would allow)."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    ports = tuple(free_port() for _ in range(hops)) if peers else ()
    relays = [sys.executable, "-m", "curiobot.benchmarks.relays"]
    procs = [] if peers else [subprocess.Popen([*relays, "router", endpoint], stdout=subprocess.PIPE, text=True)]
    names = [] if peers else ["router"]

    def line(proc: subprocess.Popen) -> str:
        assert proc.stdout is not None
        return proc.stdout.readline()

    try:
        if procs:
            line(procs[0])  # the router is up
        for i in [*range(1, hops), 0]:
            args = [endpoint, str(i), str(hops), "--laps", str(laps if i == 0 else 0)]
            args += ["--messages"] if messages else []
            args += ["--peers", ",".join(map(str, ports))] if ports else []
            stdin = subprocess.PIPE if i == 0 else None
            procs.append(subprocess.Popen([*relays, "relay", *args], stdin=stdin, stdout=subprocess.PIPE, text=True))
            names.append(f"relay{i}")
            if i:
                line(procs[-1])
        driver = procs[-1]
        tree = {proc.pid: name for proc, name in zip(procs, names, strict=True)}
        lines = [line(driver) for _ in range(2)]  # ready, timing
        before = cpu_by_process(tree)
        lines.append(line(driver))
        after = cpu_by_process(tree)
        assert driver.stdin is not None
        driver.stdin.write("stop\n")
        driver.stdin.flush()
        driver.wait(timeout=120)
        if driver.returncode != 0 or not lines[2].startswith("laps_per_second"):
            raise RuntimeError(f"the relay ring failed (relay 0 exited {driver.returncode})")
        counts = [proc.communicate(timeout=30)[0].split() for proc in procs[-hops:-1]]  # relays 1..hops-1
        cpu = {name: 1e6 * (after[name] - before[name]) / laps for name in after if name in before}
        return Ring(float(lines[2].split()[1]), tuple(int(c[1]) for c in counts), int(counts[-1][3]), cpu)
    finally:
        for proc in procs:
            proc.kill()
            proc.wait()


COMPOSED_HOPS = 6
"""what a lock-step step of ``up --compose host`` must send over zenoh, each a hop of the
ring (a put, a route, a take): raw, percept, learning, rewards and motor from the composed
process to the recorder, which every message reaches, and recorded(t) back to the world
(the logs' counts agree: over 500 steps the recorder took 2,506 and put 501)."""


def bench_zenoh(args: argparse.Namespace) -> dict:
    """Lock-step steps/s of the real process set, and the zenoh round trip measured in the same run.

    Each step crosses six sequential hops (raw, percept, learning, rewards, motor, and the
    recorder's recorded(t) after motor), each a client -> router -> client leg, i.e. half a
    measured round trip: the ceiling is 1 / (6 · rtt / 2) steps/s before any computation.
    The ring (``relay_ring``) is the same six hops between six processes that do
    nothing but pass the message on: what the transport allows under its own load, so
    ``fraction_of_ring`` is the share the services' work leaves. The rate comes from a run
    with no trace; where a step goes from a second, half as long, traced
    (``curiobot.commands.tracing``): ``part_ms_*`` is each part summed over the six stages (they add
    up to ``traced_step_ms``), ``stage_ms_*`` each stage whole; ``transport_hop_ms_loaded``
    the parts a round trip is made of, a hop, against ``transport_hop_ms_idle``.
    ``cpu_ms_*`` is what a step costs each process in CPU (the untraced run);
    ``cpu_bound_steps_per_second`` the rate that CPU would allow spread over every core
    with no wait at all: no change in how the processes wait for each other can pass it,
    only less work. The set is secured, as ``up`` is by default (logins, the router's
    access-control list); ``*_insecure`` is the same untraced run with ``--insecure``, and
    ``secured_cpu_ratio`` what the security costs in CPU a step.
    ``ring_cpu_us_per_hop_relay`` is the CPU a middle relay of the ring spends a lap (one
    message taken as a service takes it, one put), ``ring_cpu_us_per_message_router`` the
    router's a message it routes: the transport's own cost of a message, which no change in
    the services can take off. ``composed_floor_cpu_ms_per_step`` is the least a composed
    step can cost on this machine: the loop's CPU a step, the recorder's own work
    (``recording_cpu_ms_per_step``: the same steps' messages decoded, handled and written to
    a recording in one process), ``COMPOSED_HOPS`` hops at those figures and ``up``'s watcher
    as the composed set spent it, with no journal, hand-off, acknowledgement or checkpoint;
    ``composed_floor_ratio_to_inprocess`` that against the loop.
    ``zenoh_rtt_ms_between_processes`` is a round trip between two client processes
    through a router process (a ring of two, the mean of 3,000 laps; its second relay also
    takes both keys, as every ring's last relay does, which may lengthen it a little).
    ``inprocess_cpu_ms_per_step`` is the CPU a step of the same loop costs in one process
    (``curiobot run``: no transport, no recorder), the median of three runs, one before the
    sets, one between the split and the composed, one after them (``*_runs``: this machine
    moved that figure by up to 40% within one bench run); ``cpu_ratio_to_inprocess`` the set's CPU a
    step against it, split (a process a service) and ``*_composed`` with ``--compose host``
    (the loop's services in one process, beside the router and the recorder), whose
    ``cpu_ms_composed_*`` are by process. ``rss_mb_*`` is the resident memory of the set's
    processes together at the end of the steady state (one robot).
    """
    steps = args.steps or 3000
    hops = 6  # raw -> percept -> learning -> rewards -> motor -> recorded, each through the router
    rtt_before = zenoh_round_trip(free_port())
    loops = [inprocess_cpu_ms(steps)]
    split = lockstep_set(steps, trace=False)
    rate, cpu = split.rate, split.cpu
    loops.append(inprocess_cpu_ms(steps))
    composed = lockstep_set(steps, trace=False, compose="host")
    loops.append(inprocess_cpu_ms(steps))
    inprocess = statistics.median(loops)
    recording = recording_cpu_ms(steps)
    opened = lockstep_set(steps, trace=False, insecure=True)
    rate_open, cpu_open = opened.rate, opened.cpu
    traced = lockstep_set(max(steps // 2, 200), trace=True).breakdown
    rtt_after = zenoh_round_trip(free_port())
    ring_run = relay_ring(hops)
    ring = ring_run.laps_per_second
    hop_us, routed_us = ring_run.hop_cpu_us()
    rtt_processes = 1e3 / relay_ring(2).laps_per_second  # a round trip between client processes
    codec_ring = relay_ring(hops, messages=True).laps_per_second
    peer_ring = relay_ring(hops, peers=True).laps_per_second
    rtt = statistics.median([rtt_before, rtt_after])  # the transport before and after the runs
    ceiling = 1e3 / (hops * rtt / 2) if rtt else None
    assert traced is not None
    parts = traced["parts"]
    total_cpu = sum(cpu.values())
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    cpu_bound = 1e3 * cores / total_cpu if total_cpu else None
    round_trip_parts = parts["transport"] + parts["callback"] + parts["queue"]
    composed_cpu = sum(composed.cpu.values())
    # the least a composed step can cost here: the loop's own work and the recorder's, the hops
    # it must make (at the ring's CPU a hop and a routed message) and up's watcher as measured
    floor = None
    if hop_us is not None and routed_us is not None:
        floor = inprocess + recording + COMPOSED_HOPS * (hop_us + routed_us) / 1e3 + composed.cpu.get("up", 0.0)
    return {
        "steps": steps,
        "lockstep_steps_per_second": round(rate, 1),
        "lockstep_steps_per_second_composed": round(composed.rate, 1),
        "inprocess_cpu_ms_per_step": round(inprocess, 3),
        "inprocess_cpu_ms_per_step_runs": [round(ms, 3) for ms in loops],
        "cpu_ratio_to_inprocess": round(total_cpu / inprocess, 2) if inprocess else None,
        "cpu_ms_per_step_composed": round(composed_cpu, 3),
        "cpu_ratio_to_inprocess_composed": round(composed_cpu / inprocess, 2) if inprocess else None,
        **{f"cpu_ms_composed_{name}": round(ms, 3) for name, ms in sorted(composed.cpu.items())},
        "recording_cpu_ms_per_step": round(recording, 3),
        "composed_floor_cpu_ms_per_step": round(floor, 3) if floor is not None else None,
        "composed_floor_ratio_to_inprocess": round(floor / inprocess, 2) if floor is not None and inprocess else None,
        "rss_mb_split": round(split.rss_mb, 1),
        "rss_mb_composed": round(composed.rss_mb, 1),
        "lockstep_steps_per_second_insecure": round(rate_open, 1),
        "cpu_ms_per_step_insecure": round(sum(cpu_open.values()), 3),
        "secured_cpu_ratio": round(total_cpu / sum(cpu_open.values()), 3) if cpu_open else None,
        "zenoh_rtt_ms": round(rtt, 3),
        "zenoh_rtt_ms_before_after": [round(rtt_before, 3), round(rtt_after, 3)],
        "ceiling_steps_per_second": round(ceiling, 1) if ceiling else None,
        "fraction_of_ceiling": round(rate / ceiling, 2) if ceiling else None,
        "hops_per_step": hops,
        "zenoh_rtt_ms_between_processes": round(rtt_processes, 3),
        "fraction_of_ceiling_between_processes": round(rate * hops * rtt_processes / 2e3, 2),
        "ring_steps_per_second": round(ring, 1),
        "ring_fraction_of_ceiling": round(ring / ceiling, 2) if ceiling else None,
        "fraction_of_ring": round(rate / ring, 2),
        # what one message costs in CPU where the transport alone decides it: a process that takes
        # it as a service does (zenoh's callback, a queue, its loop) and puts one, and the router
        "ring_cpu_us_per_hop_relay": round(hop_us, 1) if hop_us is not None else None,
        "ring_cpu_us_per_message_router": round(routed_us, 1) if routed_us is not None else None,
        "ring_with_codec_steps_per_second": round(codec_ring, 1),
        "ring_of_peers_steps_per_second": round(peer_ring, 1),
        "traced_step_ms": traced["step_ms_mean"],
        **{f"part_ms_{part}": ms for part, ms in parts.items()},
        # what the round trip is made of (legs, puts, callbacks, queues), a hop in the running
        # set, against half a round trip on the idle machine; and the fraction of the ceiling
        # a set whose services did no work (no handling, no encoding) would reach
        "transport_hop_ms_loaded": round(round_trip_parts / hops, 3),
        "transport_hop_ms_idle": round(rtt / 2, 3),
        "fraction_of_ceiling_without_work": round(hops * rtt / 2 / round_trip_parts, 2) if round_trip_parts else None,
        **{f"stage_ms_{name}": round(sum(stage.values()), 3) for name, stage in traced["stages"].items()},
        # the CPU a step costs, by process, in the untraced run; spread perfectly over every
        # core with no wait at all, it would allow cpu_bound_steps_per_second
        **{f"cpu_ms_{name}": round(ms, 3) for name, ms in sorted(cpu.items())},
        "cpu_ms_per_step": round(total_cpu, 3),
        "cores": cores,
        "cpu_bound_steps_per_second": round(cpu_bound, 1) if cpu_bound else None,
        "cpu_bound_fraction_of_ceiling": round(cpu_bound / ceiling, 2) if cpu_bound and ceiling else None,
    }


def inprocess_cpu_ms(steps: int) -> float:
    """CPU milliseconds a step of the loop in this one process (``curiobot run``, full
    scenario, intrinsic, the set's default seed): what distribution multiplies. Over the
    sets' own steady state, from step ``steps // 10`` to the last (``lockstep_set``): a step
    over the learner's first, small memory costs less than a later one."""
    cfg = load_run_config(scenario="full", condition="intrinsic")
    first = steps // 10
    marks: list[float] = []

    def mark(bus: LocalBus) -> None:
        bus.subscribe(m.Raw, lambda raw: marks.append(time.process_time()) if raw.t == first else None)

    result = run(cfg, steps, observers=(mark,))
    end = time.process_time()
    last = result.summary()["steps"]
    return 1e3 * (end - marks[0]) / (last - first) if marks and last > first else 0.0


def recording_cpu_ms(steps: int) -> float:
    """CPU milliseconds a step of the recorder's own work, in this one process: the loop's
    messages over the sets' steady state (from step ``steps // 10``, as ``inprocess_cpu_ms``),
    each decoded from its bytes as the recorder takes it, handled and sent to a recording,
    Rerun's threads included and the file written to its end; no transport, no journal."""
    cfg = load_run_config(scenario="full", condition="intrinsic")
    taken = [(type(msg), codec.encode(msg)) for msg in steady_messages(steps, Recorder.RECORDED)]
    recorded = sum(cls is m.Raw for cls, _ in taken)
    with tempfile.TemporaryDirectory() as tmp:
        recorder = Recorder(cfg, Path(tmp) / "recording.rrd")
        bus = LocalBus()
        recorder.attach(bus)
        start = time.process_time()
        for cls, data in taken:
            bus.publish(codec.decode(cls, data))
            bus.process()
        recorder.close()
        spent = time.process_time() - start
    return 1e3 * spent / recorded if recorded else 0.0


@dataclasses.dataclass(frozen=True)
class SetRun:
    """One lock-step set's figures (``lockstep_set``)."""

    rate: float
    """steady-state steps/s."""
    breakdown: dict | None
    """where a step went, when traced (``curiobot.commands.tracing``)."""
    cpu: dict[str, float]
    """CPU milliseconds a step, by process (``cpu_by_process``)."""
    rss_mb: float
    """the resident memory of every process of the set together, at the last sample."""


def lockstep_set(
    steps: int, trace: bool, insecure: bool = False, compose: str | None = None, extra: tuple[str, ...] = ()
) -> SetRun:
    """Run ``curiobot up --mode lockstep`` for ``steps`` (full scenario, intrinsic; secured
    unless ``insecure``; ``compose``: ``up --compose``; ``extra``: more flags of ``up``): its
    steady-state steps/s, with ``trace`` where its steps went (``curiobot.commands.tracing``),
    the CPU milliseconds a step each of its processes spent meanwhile (``cpu_by_process``) and
    their resident memory."""
    port = free_port()
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        command = ["up", "--mode", "lockstep", "--steps", str(steps), "--port", str(port)]
        command += ["--run-dir", str(run_dir), "--scenario", "full", "--condition", "intrinsic"]
        command += ["--trace"] if trace else []
        command += ["--insecure"] if insecure else []
        command += ["--compose", compose] if compose else []
        command += list(extra)
        proc = subprocess.Popen(
            [sys.executable, "-m", "curiobot", *command], stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT
        )
        checkpoint, marks = Checkpoint(run_dir / "world.json"), []
        tree: dict[int, str] = {}  # the set's processes, found once it is in its steady state
        rss = 0.0
        while proc.poll() is None:
            snap = checkpoint.load()
            if snap is not None and snap["t"] >= steps // 10:
                tree = tree or process_tree(proc.pid)
                marks.append((time.perf_counter(), snap["t"], cpu_by_process(tree)))
                if snap["t"] < steps:
                    rss = sum(mb for pid in tree if (mb := resident_mb(pid)) is not None) or rss
            time.sleep(0.05)
        breakdown = tracing.breakdown(tracing.load(run_dir / "trace")) if trace else None
    # steady state: from step 10% to the first sight of the last step (start-up and the
    # shutdown after the last step excluded)
    if marks:
        last = marks[-1][1]
        marks = marks[: next(i for i, mark in enumerate(marks) if mark[1] == last) + 1]
    if len(marks) < 2:
        return SetRun(0.0, breakdown, {}, rss)
    (start, first, cpu_first), (end, final, cpu_final) = marks[0], marks[-1]
    cpu = {name: 1e3 * (cpu_final[name] - cpu_first[name]) / (final - first) for name in cpu_final if name in cpu_first}
    return SetRun((final - first) / (end - start), breakdown, cpu, rss)
