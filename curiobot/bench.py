"""Benchmarks: commands that print figures (``curiobot bench NAME``, ``make bench``).

One table, ``BENCHES``: the world with fusion, the learner, action selection, the whole
loop in one process, the process set over zenoh, the three-activity curiosity test and
what the services' checkpoints cost, and how far the live web viewer lags the robot. Each returns a flat dict of
figures; ``print_report`` shows it as a table. On a noisy machine compare ratios
measured in one run, not absolute numbers across runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import os
import queue
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from curiobot import registry, tracing
from curiobot.activities import bench_curiosity
from curiobot.exploration import bench_exploration
from curiobot.flags import nonnegative_float, positive_int, seed_int
from curiobot.load_bench import bench_flood, bench_recorder
from curiobot.processes import free_port
from curiobot.proctree import cpu_by_process, process_tree
from curiobot.runner import run
from curiobot.services.action.bench import bench_action
from curiobot.services.fusion.core import FusionCore
from curiobot.services.motivation.bench import bench_learner
from curiobot.services.recorder.recorder import Recorder
from curiobot.services.world.core import WorldCore
from curiobot.services.world.node import Checkpoint
from curiobot.session_bench import bench_demo, bench_liveview
from curiobot.shared import checkpoint, codec
from curiobot.shared import messages as m
from curiobot.shared.config import DEPLOY, FusionConfig, load_run_config
from curiobot.shared.journal import Journal
from curiobot.shared.layout import SENSOR_DIM
from curiobot.shared.lazy import lazy_import
from curiobot.shared.session import zenoh_config

if TYPE_CHECKING:
    import zenoh
else:
    zenoh = lazy_import("zenoh")  # the process set's (curiobot[set])


def bench_world(args: argparse.Namespace) -> dict:
    """World + fusion under uniformly random motor commands (full scenario).

    The headline is steps of one 0.1 s tick (Stage's step, what the simulator costs);
    the second figure is learning steps at the configured control period
    (``ticks_per_step`` ticks held, sensors read once at the end).
    """
    steps = args.steps or 20_000
    cfg = load_run_config(scenario="full")
    one_tick = _world_rate(dataclasses.replace(cfg.world, ticks_per_step=1), cfg.scenario, steps)
    held = _world_rate(cfg.world, cfg.scenario, max(1, steps // cfg.world.ticks_per_step))
    return {
        "steps": steps,
        "steps_per_second": round(one_tick["rate"], 1),
        "us_per_step": round(1e6 / one_tick["rate"], 1),
        "stalled_fraction": one_tick["stalled"],
        f"learning_steps_per_second_at_{cfg.world.ticks_per_step}_ticks": round(held["rate"], 1),
        "native_kernel": one_tick["native"],
    }


def _world_rate(world_cfg, scenario, steps: int) -> dict:
    world = WorldCore(world_cfg, scenario, 0)
    fusion = FusionCore(FusionConfig(world_cfg, scenario.goal_event))
    rng = np.random.default_rng(0)
    vmax, wmax = world_cfg.max_translational, world_cfg.max_rotational
    commands = [
        (float(v), float(w), g)
        for v, w, g in zip(
            rng.uniform(-vmax, vmax, steps),
            rng.uniform(-wmax, wmax, steps),
            rng.choice(["open", "none", "close"], steps),
        )
    ]
    fusion.fuse(world.reset())
    stalls = 0
    start = time.perf_counter()
    for v, w, g in commands:
        raw = world.step(v, w, g)
        fusion.fuse(raw)
        stalls += raw.stall
    elapsed = time.perf_counter() - start
    return {"rate": steps / elapsed, "stalled": round(stalls / steps, 3), "native": world._sonar_caster.native}


def bench_loop(args: argparse.Namespace) -> dict:
    """World, fusion, motivation, rewards and action in one process on the full scenario."""
    steps = args.steps or 10_000
    cfg = load_run_config(scenario="full", condition="extrinsic", seed=0)
    # keep going past the goal so every run measures the same number of steps
    cfg = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, end_at_goal=False))
    result = run(cfg, steps)
    s = result.summary()
    return {
        "steps": s["steps"],
        "seconds": s["wall_seconds"],
        "steps_per_second": s["steps_per_second"],
        "regions": s["regions"],
        "seconds_per_3000_steps": round(3000 * s["wall_seconds"] / s["steps"], 3),
    }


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


RING_KEY = "bench/ring"


def relay(endpoint: str, i: int, n: int, laps: int = 0, messages: bool = False, peers: tuple[int, ...] = ()) -> None:
    """One process of ``relay_ring``: receive ``bench/ring/<i>`` as a service
    receives (zenoh callback, queue, main thread) and publish it on ``bench/ring/<i+1>``. The
    last relay also takes every key of the ring, as the recorder takes every message of a
    step. Relay 0 (``laps`` > 0) sends the first message, times ``laps`` laps after a tenth
    as many to warm up and prints laps/s; the others print how many messages they passed on
    (the last, also how many it took on every key). ``messages``: the message is a Percept, which every
    relay decodes (with the codec's checks) and encodes again, and the last decodes all it
    takes on zenoh's thread, as the recorder does. ``peers``: every relay's port; the relays
    are zenoh peers, each listening on its own and connecting to all the others (no router)."""
    if peers:
        others = [f"tcp/127.0.0.1:{port}" for j, port in enumerate(peers) if j != i]
        conf = zenoh_config(mode="peer", listen=[f"tcp/127.0.0.1:{peers[i]}"], connect=others)
    else:
        conf = zenoh_config(connect=[endpoint])
    session = zenoh.open(conf)
    inbox: queue.Queue = queue.Queue()
    session.declare_subscriber(f"{RING_KEY}/{i}", lambda s: inbox.put(s.payload.to_bytes()))
    if i == n - 1:
        seen: queue.Queue = queue.Queue()

        def take(sample: Any) -> None:
            payload = sample.payload.to_bytes()
            if payload != b"stop":
                seen.put(codec.decode(m.Percept, payload) if messages else payload)

        session.declare_subscriber(f"{RING_KEY}/*", take)
    out = session.declare_publisher(f"{RING_KEY}/{(i + 1) % n}", congestion_control=zenoh.CongestionControl.BLOCK)
    print("ready", flush=True)
    if laps:
        warm = max(1, laps // 10)

        def lap(n: int, timeout: float) -> None:
            """Send message n round and wait for it (a stray from the start-up is passed over)."""
            if messages:
                out.put(codec.encode(m.Percept(t=n, s=(0.5,) * SENSOR_DIM, fiducial_x=0.25)))
                while codec.decode(m.Percept, inbox.get(timeout=timeout)).t != n:
                    pass
                return
            payload = n.to_bytes(8, "big") + b"x" * 192
            out.put(payload)
            while inbox.get(timeout=timeout) != payload:
                pass

        for attempt in range(100):  # until the ring is complete (declarations travel asynchronously)
            try:
                lap(attempt, timeout=0.5)
                break
            except queue.Empty:
                continue
        else:
            raise SystemExit("the ring did not close within 50 s")
        for k in range(100, 100 + warm + laps):
            if k == 100 + warm:
                start = time.perf_counter()
            lap(k, timeout=5)
        print(f"laps_per_second {laps / (time.perf_counter() - start)}", flush=True)
        out.put(b"stop")
    else:
        forwarded = 0
        while (payload := inbox.get()) != b"stop":
            out.put(codec.encode(codec.decode(m.Percept, payload)) if messages else payload)
            forwarded += 1
        if i < n - 1:
            out.put(payload)
            print(f"forwarded {forwarded}", flush=True)
        else:
            print(f"forwarded {forwarded} seen {seen.qsize()}", flush=True)
    session.close()


@dataclasses.dataclass(frozen=True)
class Ring:
    """One ring's figures: laps/s, and what the other relays counted."""

    laps_per_second: float
    forwarded: tuple[int, ...]
    """messages each of relays 1..hops-1 passed on (the start-up's strays and warm-up included)."""
    seen: int
    """messages the last relay took on every key of the ring."""


def relay_ring(hops: int, laps: int = 3000, messages: bool = False, peers: bool = False) -> Ring:
    """Laps/s of a message passed round a ring of ``hops`` processes through a router
    process, each receiving as a service does and doing nothing else: the transport's
    ceiling for the set's shape on this machine under its own load (the round trip is two
    sessions alone). ``peers``: the relays are peers connected to each other, no router
    (a deployment the set does not offer: what fewer hops would allow)."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    ports = tuple(free_port() for _ in range(hops)) if peers else ()
    router_code = (
        "import time, zenoh; from curiobot.shared.session import zenoh_config; from curiobot.shared.config import DEPLOY\n"
        f"s = zenoh.open(zenoh_config(DEPLOY / 'zenoh' / 'router.json5', listen=['{endpoint}']))\n"
        "print('ready', flush=True); time.sleep(3600)"
    )
    procs = [] if peers else [subprocess.Popen([sys.executable, "-c", router_code], stdout=subprocess.PIPE, text=True)]

    def line(proc: subprocess.Popen) -> str:
        assert proc.stdout is not None
        return proc.stdout.readline()

    try:
        if procs:
            line(procs[0])  # the router is up
        for i in [*range(1, hops), 0]:
            args = f"{endpoint!r}, {i}, {hops}, {laps if i == 0 else 0}, {messages}, {ports}"
            code = f"from curiobot.bench import relay; relay({args})"
            procs.append(subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True))
            if i:
                line(procs[-1])
        driver = procs[-1]
        lines = [line(driver) for _ in range(2)]
        driver.wait(timeout=120)
        if driver.returncode != 0 or not lines[1].startswith("laps_per_second"):
            raise RuntimeError(f"the relay ring failed (relay 0 exited {driver.returncode})")
        counts = [proc.communicate(timeout=30)[0].split() for proc in procs[-hops:-1]]  # relays 1..hops-1
        return Ring(float(lines[1].split()[1]), tuple(int(c[1]) for c in counts), int(counts[-1][3]))
    finally:
        for proc in procs:
            proc.kill()
            proc.wait()


def bench_zenoh(args: argparse.Namespace) -> dict:
    """Lock-step steps/s of the real process set, and the zenoh round trip measured in the same run.

    Each step crosses six sequential hops (raw, percept, learning, rewards, motor, and the
    recorder's recorded(t) after motor), each a client -> router -> client leg, i.e. half a
    measured round trip: the ceiling is 1 / (6 · rtt / 2) steps/s before any computation.
    The ring (``relay_ring``) is the same six hops between six processes that do
    nothing but pass the message on: what the transport allows under its own load, so
    ``fraction_of_ring`` is the share the services' work leaves. The rate comes from a run
    with no trace; where a step goes from a second, half as long, traced
    (``curiobot.tracing``): ``part_ms_*`` is each part summed over the six stages (they add
    up to ``traced_step_ms``), ``stage_ms_*`` each stage whole; ``transport_hop_ms_loaded``
    the parts a round trip is made of, a hop, against ``transport_hop_ms_idle``.
    ``cpu_ms_*`` is what a step costs each process in CPU (the untraced run);
    ``cpu_bound_steps_per_second`` the rate that CPU would allow spread over every core
    with no wait at all: no change in how the processes wait for each other can pass it,
    only less work. The set is secured, as ``up`` is by default (logins, the router's
    access-control list); ``*_insecure`` is the same untraced run with ``--insecure``, and
    ``secured_cpu_ratio`` what the security costs in CPU a step.
    ``zenoh_rtt_ms_between_processes`` is a round trip between two client processes
    through a router process (a ring of two, the mean of 3,000 laps; its second relay also
    takes both keys, as every ring's last relay does, which may lengthen it a little).
    """
    steps = args.steps or 3000
    hops = 6  # raw -> percept -> learning -> rewards -> motor -> recorded, each through the router
    rtt_before = zenoh_round_trip(free_port())
    rate, _, cpu = _lockstep_set(steps, trace=False)
    rate_open, _, cpu_open = _lockstep_set(steps, trace=False, insecure=True)
    _, traced, _ = _lockstep_set(max(steps // 2, 200), trace=True)
    rtt_after = zenoh_round_trip(free_port())
    ring = relay_ring(hops).laps_per_second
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
    round_trip_parts = parts["transport"] + parts["callback"] + parts["queue"] + parts["put"]
    return {
        "steps": steps,
        "lockstep_steps_per_second": round(rate, 1),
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


def _lockstep_set(steps: int, trace: bool, insecure: bool = False) -> tuple[float, dict | None, dict[str, float]]:
    """Run ``curiobot up --mode lockstep`` for ``steps`` (full scenario, intrinsic; secured
    unless ``insecure``): its
    steady-state steps/s, with ``trace`` where its steps went (``curiobot.tracing``), and
    the CPU milliseconds a step each of its processes spent meanwhile (``cpu_by_process``)."""
    port = free_port()
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        command = ["up", "--mode", "lockstep", "--steps", str(steps), "--port", str(port)]
        command += ["--run-dir", str(run_dir), "--scenario", "full", "--condition", "intrinsic"]
        command += ["--trace"] if trace else []
        command += ["--insecure"] if insecure else []
        proc = subprocess.Popen(
            [sys.executable, "-m", "curiobot", *command], stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT
        )
        checkpoint, marks = Checkpoint(run_dir / "world.json"), []
        tree: dict[int, str] = {}  # the set's processes, found once it is in its steady state
        while proc.poll() is None:
            snap = checkpoint.load()
            if snap is not None and snap["t"] >= steps // 10:
                tree = tree or process_tree(proc.pid)
                marks.append((time.perf_counter(), snap["t"], cpu_by_process(tree)))
            time.sleep(0.05)
        breakdown = tracing.breakdown(tracing.load(run_dir / "trace")) if trace else None
    # steady state: from step 10% to the first sight of the last step (start-up and the
    # shutdown after the last step excluded)
    if marks:
        last = marks[-1][1]
        marks = marks[: next(i for i, mark in enumerate(marks) if mark[1] == last) + 1]
    if len(marks) < 2:
        return 0.0, breakdown, {}
    (start, first, cpu_first), (end, final, cpu_final) = marks[0], marks[-1]
    cpu = {name: 1e3 * (cpu_final[name] - cpu_first[name]) / (final - first) for name in cpu_final if name in cpu_first}
    return (final - first) / (end - start), breakdown, cpu


def bench_checkpoint(args: argparse.Namespace) -> dict:
    """What a checkpoint of each core costs after ``steps`` steps of full, interactive (the
    scripted tutor): bytes and milliseconds (median of 5, pickling and writing the file by
    rename and starting a new journal generation; motivation: the learner's file), against
    the 2 s period at which a running set takes them."""
    steps = args.steps or 10_000
    cfg = load_run_config(scenario="full", condition="interactive", seed=0)
    cfg = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, end_at_goal=False))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        recorder = Recorder(cfg, folder / "recording.part0.rrd")
        result = run(cfg, steps, observers=(recorder.attach,))
        out: dict[str, float | int] = {"steps": result.tally.steps, "regions": result.summary()["regions"]}

        def save_recorder() -> None:  # as its node does: send the batch, wait for the file, then the state
            length = recorder.sync()
            checkpoint.save(recorder, folder / "recorder.ckpt", Journal(folder / "recorder.bin"), segment_bytes=length)

        out["recorder_ms"] = round(1000 * _median_seconds(save_recorder), 2)
        out["recorder_bytes"] = (folder / "recorder.ckpt").stat().st_size
        recorder.close()
        for name, service in result.services.items():
            core = service.core
            if registry.spec(name).checkpoints:
                path = folder / f"{name}.ckpt"
                save = functools.partial(checkpoint.save, core, path, Journal(folder / f"{name}.bin"))
            elif hasattr(core, "learner"):  # the learner's own file, as its node writes it
                path = folder / f"{name}.npz"
                save = functools.partial(core.learner.save, path, {"core": core.snapshot()})
            else:
                continue
            out[f"{name}_ms"] = round(1000 * _median_seconds(save), 2)
            out[f"{name}_bytes"] = path.stat().st_size
    # each service checkpoints in its own process: the largest cost is the largest pause
    out["largest_share_of_period"] = round(max(v for k, v in out.items() if k.endswith("_ms")) / 2000, 4)
    return out


def bench_stop(args: argparse.Namespace) -> dict:
    """Ctrl-C to a running real-time set (``make up``'s, without the live view): seconds from
    the SIGINT to ``up``'s exit, five times, each after ``steps`` steps (default 20), and where
    the median run's stop went (``up``'s log: the services' phases, supervisord, the watch,
    the recording's merge), the set secured as ``up`` is by default."""
    steps, times, parts = args.steps or 20, [], []
    for _ in range(5):
        with tempfile.TemporaryDirectory() as tmp:
            run_dir = Path(tmp) / "run"
            command = [sys.executable, "-m", "curiobot", "up", "--mode", "realtime", "--port", str(free_port())]
            proc = subprocess.Popen(
                [*command, "--run-dir", str(run_dir)],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
            world = Checkpoint(run_dir / "world.json")
            while proc.poll() is None and (world.load() or {"t": -1})["t"] < steps:
                time.sleep(0.05)
            start = time.monotonic()
            proc.send_signal(signal.SIGINT)
            proc.wait()
            times.append(time.monotonic() - start)
            said = [line for line in (run_dir / "logs" / "up.log").read_text().splitlines() if "stopped in" in line]
            parts.append(said[-1].split("stopped in ", 1)[1] if said else "")
    order = sorted(range(len(times)), key=times.__getitem__)
    return {
        "runs": len(times),
        "stop_s_min": round(min(times), 2),
        "stop_s_median": round(statistics.median(times), 2),
        "stop_s_max": round(max(times), 2),
        "median_run_inside_up": parts[order[len(order) // 2]],
    }


def _median_seconds(fn: Callable[[], object], repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


BENCHES: dict[str, Callable[[argparse.Namespace], dict]] = {
    "world": bench_world,
    "learner": bench_learner,
    "action": bench_action,
    "loop": bench_loop,
    "zenoh": bench_zenoh,
    "curiosity": bench_curiosity,
    "checkpoint": bench_checkpoint,
    "stop": bench_stop,
    "recorder": bench_recorder,
    "flood": bench_flood,
    "liveview": bench_liveview,
    "demo": bench_demo,
    "exploration": bench_exploration,
}


def print_report(name: str, figures: dict) -> None:
    print(f"bench {name}")
    width = max(map(len, figures))
    for key, value in figures.items():
        print(f"  {key:<{width}}  {value}")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="benchmarks: print figures (steps/s, costs)")
    p.add_argument("name", choices=[*BENCHES, "all"], help="what to measure")
    p.add_argument("--steps", type=positive_int, default=None, help="steps to measure over (bench-specific default)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.add_argument("--seeds", type=positive_int, default=None, help="exploration: seeds a cell (10)")
    p.add_argument("--first-seed", type=seed_int, default=None, help="exploration: the first seed (0)")
    p.add_argument("--weight", type=nonnegative_float, default=None, help="exploration: the bonuses' weight (1.0)")
    p.add_argument("--workers", type=positive_int, default=None, help="exploration: processes (2)")
    p.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    names = list(BENCHES) if args.name == "all" else [args.name]
    if args.name == "all" and shutil.which("chromium") is None:
        names.remove("liveview")  # the one that needs a browser: `bench all` runs on a bare machine
        print("bench liveview: left out (no chromium on PATH; Debian: apt-get install chromium)", file=sys.stderr)
    if args.name == "all":
        names.remove("exploration")  # research, not speed: 60 PPO runs, half an hour here
        print("bench exploration: left out of all (60 PPO runs, ~30 min): curiobot bench exploration", file=sys.stderr)
    results = {}
    for name in names:
        results[name] = BENCHES[name](args)
        if not args.json:
            print_report(name, results[name])
    if args.json:
        print(json.dumps(results if args.name == "all" else results[args.name]))
    return 0
