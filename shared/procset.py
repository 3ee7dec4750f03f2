"""``curiobot up``, ``down`` and ``status``: the process set under supervisord.

``up`` writes a supervisord config into a fresh run directory (``runs/<run-id>/``,
a log file per service under ``logs/``), starts supervisord in the foreground and
watches it: a crashed service is restarted (autorestart on unexpected exits), the run
ends when the world says so (``--steps`` done or the goal reached), and Ctrl-C,
SIGTERM or ``curiobot down`` stops every service in order (world first, recorder and
router last) and shuts supervisord down.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import signal
import subprocess
import sys
import time
import xmlrpc.client
from datetime import datetime
from pathlib import Path

from shared.config import load_run_config

ROOT = Path(__file__).resolve().parent.parent
RUNS = ROOT / "runs"
# (name, priority): supervisord starts low priorities first and stops them last.
ORDER = (("router", 1), ("recorder", 5), ("motivation", 10), ("rewards", 10), ("fusion", 10),
         ("action", 12), ("tutor", 15), ("world", 20))


def register(sub: argparse._SubParsersAction) -> None:
    from shared.cli import add_run_flags, positive_int

    p = sub.add_parser("up", help="start the process set under supervision (Ctrl-C stops it)")
    add_run_flags(p, steps_help="end the run after this many steps (default: run until stopped)")
    p.set_defaults(condition=None)  # None here means interactive (see cmd_up)
    p.add_argument("--mode", choices=("realtime", "lockstep"), default="realtime", help="world clock")
    p.add_argument("--port", type=positive_int, default=7447, help="router port on 127.0.0.1")
    p.add_argument("--tutor", choices=("person", "auto"), default=None,
                   help="interactive condition: a person with `curiobot tutor` (realtime default) "
                        "or the scripted tutor (lockstep default)")
    p.add_argument("--run-dir", default=None, help="run directory (default: runs/<timestamp>-...)")
    p.set_defaults(func=cmd_up)
    p = sub.add_parser("status", help="which services are alive, the current step and steps/s")
    from shared.serve import add_zenoh_flags

    add_zenoh_flags(p)
    p.add_argument("--port", type=positive_int, default=None, help="router port on 127.0.0.1 (default 7447)")
    p.add_argument("--window", type=float, default=2.0, help="seconds to measure steps/s over")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_status)
    p = sub.add_parser("down", help="stop a running process set")
    p.add_argument("--run-dir", default=None, help="the run to stop (default: runs/current)")
    p.set_defaults(func=cmd_down)


def _socket_for(run_dir: Path) -> str:
    # unix socket paths are limited to ~100 bytes: keep it short, unique per run dir
    digest = hashlib.sha1(str(run_dir.resolve()).encode()).hexdigest()[:12]
    return f"/tmp/curiobot-{digest}.sock"


def supervisor_conf(run_dir: Path, names: list[str], service_args: list[str], port: int) -> str:
    sock = _socket_for(run_dir)
    endpoint = f"tcp/127.0.0.1:{port}"
    py = sys.executable
    lines = [
        "[unix_http_server]", f"file={sock}", "",
        "[supervisord]", f"logfile={run_dir / 'logs' / 'supervisord.log'}", f"pidfile={run_dir / 'supervisord.pid'}",
        "nodaemon=true", "silent=true", f"childlogdir={run_dir / 'logs'}", "",
        "[rpcinterface:supervisor]", "supervisor.rpcinterface_factory = supervisor.rpcinterface:make_main_rpcinterface", "",
        "[supervisorctl]", f"serverurl=unix://{sock}", "",
    ]
    for name, priority in ORDER:
        if name not in names:
            continue
        if name == "router":
            cmd = f"{py} -m shared.cli service router --listen {endpoint}"
        else:
            cmd = f"{py} -m shared.cli service {name} --connect {endpoint} --run-dir {run_dir} {' '.join(service_args)}"
        if name == "world":
            cmd += "".join(f" --wait-for {other}" for other in names if other not in ("world", "router"))
        if name == "recorder":
            # The recorder is off the loop's critical path; on 2 cores it must not steal the
            # loop's CPU. It catches up from its inbox and drains it before it stops.
            cmd = f"nice -n 10 {cmd}"
        lines += [
            f"[program:{name}]", f"command={cmd}", f"directory={ROOT}", f"priority={priority}",
            "autostart=true", "autorestart=unexpected", "exitcodes=0", "startsecs=0", "startretries=10",
            "stopsignal=TERM", "stopwaitsecs=5", "stopasgroup=true", "killasgroup=true",
            f"stdout_logfile={run_dir / 'logs' / (name + '.log')}", "redirect_stderr=true",
            "environment=PYTHONUNBUFFERED=\"1\"", "",
        ]
    return "\n".join(lines)


def rpc(run_dir: Path):
    from supervisor.xmlrpc import SupervisorTransport

    transport = SupervisorTransport(None, None, f"unix://{_socket_for(run_dir)}")
    return xmlrpc.client.ServerProxy("http://127.0.0.1", transport=transport)


def cmd_up(args: argparse.Namespace) -> int:
    # The default process set is the one a person can tutor: the interactive condition.
    cfg = load_run_config(args.config, scenario=args.scenario, condition=args.condition or "interactive",
                          seed=args.seed)
    tutor = args.tutor or ("person" if args.mode == "realtime" else "auto")
    names = [n for n, _ in ORDER if n != "tutor" or (cfg.condition == "interactive" and tutor == "auto")]
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = Path(args.run_dir) if args.run_dir else RUNS / f"{stamp}-{cfg.scenario.name}-{cfg.condition}-s{cfg.seed}"
    run_dir = run_dir.resolve()
    (run_dir / "logs").mkdir(parents=True, exist_ok=True)
    service_args = ["--mode", args.mode, "--scenario", cfg.scenario.name, "--condition", cfg.condition,
                    "--seed", str(cfg.seed)]
    if args.steps:
        service_args += ["--steps", str(args.steps)]
    if args.config:
        service_args += ["--config", str(Path(args.config).resolve())]
    conf = run_dir / "supervisord.conf"
    conf.write_text(supervisor_conf(run_dir, names, service_args, args.port))
    _point_current(run_dir)
    print(f"curiobot up: {cfg.scenario.name} / {cfg.condition} / seed {cfg.seed}, {args.mode}"
          + (f", {args.steps} steps" if args.steps else ""))
    print(f"  run directory  {run_dir}")
    print(f"  recording      {run_dir / 'recording.rrd'}  (view: rerun {run_dir / 'recording.rrd'})")
    print(f"  service logs   {run_dir / 'logs'}/")
    if cfg.condition == "interactive" and tutor == "person":
        print(f"  tutor          .venv/bin/curiobot tutor --connect tcp/127.0.0.1:{args.port}")
    print("  stop           Ctrl-C or `make down`", flush=True)
    sup = subprocess.Popen([sys.executable, "-m", "supervisor.supervisord", "-c", str(conf)], cwd=ROOT)
    return _watch(sup, run_dir)


def _point_current(run_dir: Path) -> None:
    link = RUNS / "current"
    RUNS.mkdir(exist_ok=True)
    if link.is_symlink() or link.exists():
        link.unlink()
    link.symlink_to(run_dir)


def _watch(sup: subprocess.Popen, run_dir: Path) -> int:
    stopping = {"asked": False}

    def ask_stop(*_: object) -> None:
        stopping["asked"] = True

    signal.signal(signal.SIGINT, ask_stop)
    signal.signal(signal.SIGTERM, ask_stop)
    server = rpc(run_dir)
    try:
        while sup.poll() is None and not stopping["asked"]:
            time.sleep(0.3)
            info = _processes(server)
            if not info:
                continue
            world = info.get("world")
            if world and world["statename"] == "EXITED" and world["exitstatus"] == 0:
                _wait_exited(server, [n for n in info if n != "router"], timeout=20)
                print("curiobot up: run complete", flush=True)
                break
    finally:
        print("curiobot up: stopping services", flush=True)
        _shutdown(sup, server)
        from services.recorder.node import finalise

        recording = finalise(run_dir)
        if recording is not None:
            print(f"curiobot up: recording {recording}", flush=True)
    return 0


def _processes(server) -> dict:
    try:
        return {p["name"]: p for p in server.supervisor.getAllProcessInfo()}
    except Exception:  # supervisord not up yet or already gone (socket, HTTP or RPC errors)
        return {}


def _wait_exited(server, names: list[str], timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        info = _processes(server)
        if all(info.get(n, {}).get("statename") in ("EXITED", "STOPPED", "FATAL") for n in names):
            return
        time.sleep(0.2)


def _shutdown(sup: subprocess.Popen, server) -> None:
    try:
        server.supervisor.stopAllProcesses()
        server.supervisor.shutdown()
    except Exception:  # already shut down (e.g. by `curiobot down`)
        pass
    try:
        sup.wait(timeout=15)
    except subprocess.TimeoutExpired:
        sup.terminate()
        sup.wait(timeout=5)


def cmd_down(args: argparse.Namespace) -> int:
    run_dir = Path(args.run_dir) if args.run_dir else RUNS / "current"
    if not run_dir.exists():
        print(f"curiobot down: error: no run at {run_dir}", file=sys.stderr)
        return 2
    pid_file = run_dir.resolve() / "supervisord.pid"
    try:
        server = rpc(run_dir.resolve())
        server.supervisor.stopAllProcesses()
        server.supervisor.shutdown()
    except Exception:  # nothing listening on the socket
        if pid_file.exists():
            try:
                os.kill(int(pid_file.read_text()), signal.SIGTERM)
            except (ProcessLookupError, ValueError):
                pass
        print(f"curiobot down: nothing running for {run_dir.resolve()}")
        return 0
    print(f"curiobot down: stopped {run_dir.resolve()}")
    return 0


def cmd_status(args: argparse.Namespace) -> int:
    import json

    from shared import messages as m
    from shared.keys import SERVICES
    from shared.serve import open_bus

    if args.port and not args.connect:
        args.connect = [f"tcp/127.0.0.1:{args.port}"]
    seen: list[tuple[float, int]] = []
    with open_bus(args, args.robot or "p2dx") as bus:
        bus.subscribe(m.Raw, lambda raw: seen.append((time.monotonic(), raw.t)))
        alive = bus.alive(timeout=1.0)
        deadline = time.monotonic() + args.window
        while time.monotonic() < deadline:
            bus.process(timeout=0.1)
    rate = None
    if len(seen) >= 2 and seen[-1][0] > seen[0][0]:
        rate = round((seen[-1][1] - seen[0][1]) / (seen[-1][0] - seen[0][0]), 1)
    status = {"alive": alive, "missing": [s for s in SERVICES if s not in alive],
              "step": seen[-1][1] if seen else None, "steps_per_second": rate}
    if args.json:
        print(json.dumps(status))
    else:
        print(f"alive    {', '.join(alive) or '(none)'}")
        print(f"missing  {', '.join(status['missing']) or '(none)'}")
        print(f"step     {status['step'] if seen else '(no world/raw seen)'}")
        print(f"steps/s  {rate if rate is not None else '-'}")
    return 0
