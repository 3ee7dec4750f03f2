"""``curiobot bench loop`` and ``curiobot bench zenoh``: the whole loop, in one process and over zenoh."""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

from shared.config import load_run_config


def bench_loop(args) -> dict:
    """World, fusion, motivation, rewards and action in one process on the full scenario."""
    import dataclasses

    from shared.runner import run

    steps = args.steps or 10_000
    cfg = load_run_config(scenario="full", condition="extrinsic", seed=0)
    # keep going past the goal so every run measures the same number of steps
    cfg = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, end_at_goal=False))
    result = run(cfg, steps)
    s = result.summary()
    return {"steps": s["steps"], "seconds": s["wall_seconds"], "steps_per_second": s["steps_per_second"],
            "regions": s["regions"], "seconds_per_3000_steps": round(3000 * s["wall_seconds"] / s["steps"], 3)}


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def zenoh_round_trip(port: int, pings: int = 500) -> float:
    """Median ms of a message there and back between two client sessions via a router."""
    import statistics

    import zenoh

    from shared.bus import zenoh_config

    router = zenoh.open(zenoh_config(Path(__file__).parent.parent / "deploy/zenoh/router.json5",
                                     listen=[f"tcp/127.0.0.1:{port}"]))
    a = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]))
    b = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]))
    try:
        import queue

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


def bench_zenoh(args) -> dict:
    """Lock-step steps/s of the real process set, and the zenoh round trip measured in the same run.

    Each step crosses five sequential hops (raw, percept, learning, rewards, motor), each
    a client -> router -> client leg, i.e. half a measured round trip: the floor is
    1 / (5 · rtt / 2) steps/s before any computation.
    """
    steps = args.steps or 3000
    port = _free_port()
    rtt = zenoh_round_trip(_free_port())
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        proc = subprocess.Popen([sys.executable, "-m", "shared.cli", "up", "--mode", "lockstep", "--steps", str(steps),
                                 "--port", str(port), "--run-dir", str(run_dir), "--scenario", "full",
                                 "--condition", "intrinsic"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        from services.world.node import Checkpoint

        checkpoint, marks = Checkpoint(run_dir / "world.json"), []
        while proc.poll() is None:
            snap = checkpoint.load()
            if snap is not None:
                marks.append((time.perf_counter(), snap["t"]))
            time.sleep(0.05)
        proc.wait()
    # steady state: from step 10% to the first sight of the last step (start-up and the
    # shutdown after the last step excluded)
    marks = [m for m in marks if m[1] >= steps // 10]
    if marks:
        last = marks[-1][1]
        marks = marks[: next(i for i, m in enumerate(marks) if m[1] == last) + 1]
    rate = (marks[-1][1] - marks[0][1]) / (marks[-1][0] - marks[0][0]) if len(marks) > 1 else 0.0
    hops = 5  # raw -> percept -> learning -> rewards -> motor, each through the router
    return {"steps": steps, "lockstep_steps_per_second": round(rate, 1), "zenoh_rtt_ms": round(rtt, 3),
            "ceiling_steps_per_second": round(1e3 / (hops * rtt / 2), 1) if rtt else None,
            "hops_per_step": hops}
