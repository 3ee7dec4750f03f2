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
import importlib.util
import json
import os
import shlex
import signal
import socket
import subprocess
import sys
import time
import urllib.parse
import xmlrpc.client
from datetime import datetime
from pathlib import Path
from typing import Any

from supervisor.xmlrpc import SupervisorTransport

from curiobot import tracing
from curiobot.flags import (
    ENDPOINT_FILE,
    RUNS,
    SECURE_FILE,
    add_run_dir_flag,
    add_run_flags,
    add_zenoh_flags,
    open_bus,
    port_number,
    run_config,
    seconds,
    settings_of,
)
from curiobot.registry import ALWAYS_ALIVE, CLOCKS, SPECS, ServiceSpec
from curiobot.secure import secure_init
from curiobot.service import WRITE_FAILED
from curiobot.services.recorder.node import MergeFailed, finalise
from curiobot.shared import messages as m
from curiobot.shared.bus import TRACE_ENV
from curiobot.shared.config import ConfigError, RunConfig, toml_value
from curiobot.shared.secure import CREDENTIALS, read_credentials
from curiobot.watch import RunWatch


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("up", help="start the process set under supervision (Ctrl-C stops it)")
    add_run_flags(p, steps_help="end the run after this many steps (default: run until stopped)")
    p.set_defaults(condition=None)  # None here means interactive (see cmd_up)
    p.add_argument("--mode", choices=tuple(CLOCKS), default="realtime", help="world clock")
    p.add_argument("--port", type=port_number, default=7447, help="router port on 127.0.0.1")
    p.add_argument(
        "--tutor",
        choices=("person", "auto"),
        default=None,
        help="interactive condition: a person with `curiobot tutor` (realtime default) "
        "or the scripted tutor (lockstep default)",
    )
    p.add_argument(
        "--secure",
        nargs="?",
        const="secure",
        default=None,
        metavar="DIR",
        help="a secured set: every session logs in with the credentials in DIR (default ./secure, "
        "made on first use as by `curiobot secure init`), and each service may put only on its own keys",
    )
    p.add_argument("--run-dir", default=None, help="run directory (default: runs/<timestamp>-...)")
    p.add_argument("--progress-every", type=seconds, default=5.0, help="seconds between progress lines (default 5)")
    p.add_argument(
        "--view",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="a live Rerun view of the run: a native window with a display, else the web viewer on "
        "127.0.0.1 (its URL is printed); the .rrd is written as without it",
    )
    p.add_argument(
        "--trace",
        action="store_true",
        help="lockstep: every process traces its messages into RUN_DIR/trace, and at the end `up` "
        "prints where a step went (transport, callbacks, hand-off, handling, encoding, puts)",
    )
    p.set_defaults(func=cmd_up)
    p = sub.add_parser("status", help="which services are alive, the current step and steps/s")
    add_zenoh_flags(p)
    add_run_dir_flag(p)
    p.add_argument("--port", type=port_number, default=None, help="router port on 127.0.0.1 (default 7447)")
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


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def rerun_binary() -> str:
    """The rerun executable itself: the ``rerun`` script on PATH is a Python wrapper that runs
    it as a child, so terminating the wrapper would leave the viewer running."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin is not None:
        binary = Path(spec.origin).parent / "rerun"
        if binary.exists():
            return str(binary)
    return str(Path(sys.executable).parent / "rerun")


def start_viewer(grpc_url: str, run_dir: Path) -> tuple[subprocess.Popen, str]:
    """A Rerun viewer on the live stream: the native one when there is a display, else the
    web viewer served on 127.0.0.1. Where to look is also written to ``run_dir/view.json``."""
    rerun = rerun_binary()
    log = open(run_dir / "logs" / "viewer.log", "w")  # noqa: SIM115 (the viewer outlives this call)
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        cmd = [rerun, "--bind", "127.0.0.1", "--port", "auto", grpc_url]
        where = f"a Rerun window (or: {rerun} {grpc_url})"
    else:
        web = free_port()
        cmd = [rerun, "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web), grpc_url]
        where = f"http://127.0.0.1:{web}/?url={urllib.parse.quote(grpc_url, safe='')}"
    (run_dir / "view.json").write_text(json.dumps({"grpc": grpc_url, "viewer": where}) + "\n")
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT), where  # in up's group: killed with it


def port_free(port: int) -> bool:
    """Whether nothing listens on 127.0.0.1:port (a second set there would join the first's bus)."""
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def process_set(cfg: RunConfig, person_tutors: bool) -> list[ServiceSpec]:
    """The services of a set in start order (by priority; registry order among equals)."""
    chosen = [s for s in SPECS if s.wanted(cfg) and not (person_tutors and s.person_may_replace)]
    return sorted(chosen, key=lambda s: s.priority)


def supervisor_conf(
    run_dir: Path,
    specs: list[ServiceSpec],
    service_args: list[str],
    port: int,
    live_port: int | None = None,
    secure: Path | None = None,
) -> str:
    sock = _socket_for(run_dir)
    endpoint = f"tcp/127.0.0.1:{port}"
    py = sys.executable
    lines = [
        "[unix_http_server]",
        f"file={sock}",
        "",
        "[supervisord]",
        f"logfile={run_dir / 'logs' / 'supervisord.log'}",
        f"pidfile={run_dir / 'supervisord.pid'}",
        "nodaemon=true",
        "silent=true",
        f"childlogdir={run_dir / 'logs'}",
        "",
        "[rpcinterface:supervisor]",
        "supervisor.rpcinterface_factory = supervisor.rpcinterface:make_main_rpcinterface",
        "",
        "[supervisorctl]",
        f"serverurl=unix://{sock}",
        "",
    ]
    for spec in specs:
        if spec.needs_bus:
            cmd = (
                f"{py} -m curiobot service {spec.name} --connect {endpoint} --run-dir {run_dir} "
                f"{' '.join(service_args)}"
            )
        else:
            # --run-dir names the set on its command line too (leftover checks, cleanup)
            cmd = f"{py} -m curiobot service {spec.name} --listen {endpoint} --run-dir {run_dir}"
        if secure is not None:
            cmd += f" --secure {shlex.quote(str(secure))}"
        if spec.waits_for_peers:
            cmd += "".join(f" --wait-for {other.name}" for other in specs if other is not spec and other.holds_token)
        if spec.serves_live and live_port is not None:
            cmd += f" --live-port {live_port}"
        if spec.nice:
            # Off the loop's critical path; on 2 cores it must not steal the loop's CPU. It
            # catches up from its inbox and drains it before it stops.
            cmd = f"nice -n 10 {cmd}"
        lines += [
            f"[program:{spec.name}]",
            f"command={cmd}",
            f"directory={Path.cwd()}",
            f"priority={spec.priority}",
            "autostart=true",
            "autorestart=unexpected",
            f"exitcodes=0,{WRITE_FAILED}",
            "startsecs=0",
            "startretries=10",
            "stopsignal=TERM",
            "stopwaitsecs=5",
            "stopasgroup=true",
            "killasgroup=true",
            f"stdout_logfile={run_dir / 'logs' / (spec.name + '.log')}",
            "redirect_stderr=true",
            'environment=PYTHONUNBUFFERED="1"',
            "",
        ]
    return "\n".join(lines)


def rpc(run_dir: Path) -> xmlrpc.client.ServerProxy:
    transport = SupervisorTransport(None, None, f"unix://{_socket_for(run_dir)}")
    return xmlrpc.client.ServerProxy("http://127.0.0.1", transport=transport)


class _OutputThatMayClose:
    """stdout that outlives its reader: with `make up | tee log`, Ctrl-C kills tee too, and
    the next progress line would raise BrokenPipeError before the services were stopped and
    the recording merged. After the first broken write, output goes nowhere."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream

    def write(self, text: str) -> int:
        try:
            return int(self.stream.write(text))
        except (BrokenPipeError, ValueError):
            self._close()
            return len(text)

    def flush(self) -> None:
        try:
            self.stream.flush()
        except (BrokenPipeError, ValueError):
            self._close()

    def _close(self) -> None:
        self.stream = open(os.devnull, "w")  # noqa: SIM115 (for the rest of the process)
        try:
            os.dup2(self.stream.fileno(), 1)  # the interpreter's own flush at exit, too
        except OSError:
            pass

    def __getattr__(self, name: str) -> Any:
        return getattr(self.stream, name)


def cmd_up(args: argparse.Namespace) -> int:
    sys.stdout = _OutputThatMayClose(sys.stdout)
    # The default process set is the one a person can tutor: the interactive condition.
    cfg = run_config(args, condition="interactive")
    if args.trace and args.mode != "lockstep":
        raise ConfigError("--trace needs --mode lockstep (a real-time step waits for its clock, not for its messages)")
    if not port_free(args.port):
        raise ConfigError(f"port {args.port} on 127.0.0.1 is in use (another process set? `curiobot down`, or --port)")
    tutor = args.tutor or ("person" if args.mode == "realtime" else "auto")
    specs = process_set(cfg, person_tutors=tutor == "person")
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = Path(args.run_dir) if args.run_dir else RUNS / f"{stamp}-{cfg.scenario.name}-{cfg.condition}-s{cfg.seed}"
    run_dir = run_dir.resolve()
    (run_dir / "logs").mkdir(parents=True, exist_ok=True)
    service_args = [
        "--mode",
        args.mode,
        "--scenario",
        cfg.scenario.source or cfg.scenario.name,
        "--condition",
        cfg.condition,
        "--seed",
        str(cfg.seed),
    ]
    if args.steps:
        service_args += ["--steps", str(args.steps)]
    if args.world:
        service_args += ["--world", args.world]
    for overlay in args.config or ():
        service_args += ["--config", str(Path(overlay).resolve())]
    for key, value in settings_of(args).items():
        service_args += ["--set", shlex.quote(f"{key}={toml_value(value)}")]
    if cfg.condition == "interactive" and tutor == "person":
        # the hub takes a person's rewards as they come (no scripted verdict to wait for)
        person = run_dir / "person-tutor.toml"
        person.write_text("# written by `curiobot up --tutor person`\n[tutor]\nscripted = false\n")
        service_args += ["--config", str(person)]
    secure = None
    if args.secure is not None:
        secure = Path(args.secure).resolve()
        if not (secure / CREDENTIALS).exists():
            made = secure_init(secure, ["127.0.0.1", "localhost"])
            print(f"curiobot up: made the credentials of a secured set in {secure} ({len(made)} files)")
        read_credentials(secure)  # a malformed file fails here, before anything starts
        (run_dir / SECURE_FILE).write_text(f"{secure}\n")  # the tools log in with it
    if args.trace:  # every process started from here on inherits it (supervisord and the services)
        os.environ[TRACE_ENV] = str(run_dir / "trace")
    conf = run_dir / "supervisord.conf"
    live_port = free_port() if args.view else None
    conf.write_text(supervisor_conf(run_dir, specs, service_args, args.port, live_port, secure))
    (run_dir / ENDPOINT_FILE).write_text(f"tcp/127.0.0.1:{args.port}\n")  # tutor and status find the set here
    _point_current(run_dir)
    print(
        f"curiobot up: {cfg.scenario.name} / {cfg.condition} / seed {cfg.seed}, {args.mode}"
        + (f", {args.steps} steps" if args.steps else "")
    )
    print(f"  run directory  {run_dir}")
    print(f"  recording      {run_dir / 'recording.rrd'}  (view: rerun {run_dir / 'recording.rrd'})")
    print(f"  service logs   {run_dir / 'logs'}/")
    if cfg.condition == "interactive" and tutor == "person":
        print(
            f"  tutor          .venv/bin/curiobot tutor   (it finds this set; or --connect tcp/127.0.0.1:{args.port})"
        )
    viewer = None
    if live_port is not None:
        viewer, where = start_viewer(f"rerun+http://127.0.0.1:{live_port}/proxy", run_dir)
        print(f"  live view      {where}")
    print("  stop           Ctrl-C or `make down`", flush=True)
    # supervisord in a session of its own: a terminal's Ctrl-C reaches `up` (and make, tee),
    # and `up` stops the services itself, in parallel phases (supervisord's own shutdown
    # stops one program a tick, ~1 s each)
    sup = subprocess.Popen(
        [sys.executable, "-m", "supervisor.supervisord", "-c", str(conf)], cwd=Path.cwd(), start_new_session=True
    )
    watch = RunWatch(
        f"tcp/127.0.0.1:{args.port}", cfg.robot, every=args.progress_every, secure=str(secure) if secure else None
    )
    try:
        status = _watch(sup, run_dir, specs, watch)
    finally:
        if viewer is not None and viewer.poll() is None:
            viewer.terminate()
            viewer.wait(timeout=10)
    if args.trace:
        _print_breakdown(run_dir / "trace")
    return status


def _print_breakdown(folder: Path) -> None:
    """Where the run's steps went, from its trace (``curiobot.tracing``), also as breakdown.json."""
    try:
        breakdown = tracing.breakdown(tracing.load(folder))
    except ValueError as exc:
        print(f"curiobot up: no breakdown of the steps: {exc}", flush=True)
        return
    (folder / "breakdown.json").write_text(json.dumps(breakdown, indent=1) + "\n")
    for line in tracing.describe(breakdown):
        print(line, flush=True)


def _point_current(run_dir: Path) -> None:
    link = RUNS / "current"
    RUNS.mkdir(exist_ok=True)
    if link.is_symlink() or link.exists():
        link.unlink()
    link.symlink_to(run_dir)


def _write_failure(run_dir: Path, name: str) -> str:
    """The line in which a service said which file it could not write."""
    try:
        lines = (run_dir / "logs" / f"{name}.log").read_text(errors="replace").splitlines()
    except OSError:
        lines = []
    said = [line.split(" ERROR ", 1)[-1].split("; the service stops")[0] for line in lines if "cannot write" in line]
    return said[0] if said else f"{name} could not write its run directory {run_dir}"


def _watch(sup: subprocess.Popen, run_dir: Path, specs: list[ServiceSpec], watch: RunWatch) -> int:
    stopping = {"asked": False}
    status = 0

    def ask_stop(*_: object) -> None:
        stopping["asked"] = True

    signal.signal(signal.SIGINT, ask_stop)
    signal.signal(signal.SIGTERM, ask_stop)
    server = rpc(run_dir)
    try:
        while sup.poll() is None and not stopping["asked"]:
            time.sleep(0.3)
            watch.poll()
            info = _processes(server)
            if not info:
                continue
            failed = [n for n, p in info.items() if p["statename"] == "EXITED" and p["exitstatus"] == WRITE_FAILED]
            if failed:
                print(
                    f"curiobot up: error: {_write_failure(run_dir, failed[0])}; the set stops (what was written is kept)",
                    flush=True,
                )
                status = 1
                break
            clock = next((info[s.name] for s in specs if s.drives_loop and s.name in info), None)
            if clock and clock["statename"] == "EXITED" and clock["exitstatus"] == 0:
                _wait_exited(server, [s.name for s in specs if s.needs_bus and s.name in info], timeout=20)
                print("curiobot up: run complete", flush=True)
                break
    finally:
        print("curiobot up: stopping services", flush=True)
        try:
            watch.poll()
            _shutdown(sup, server)
        finally:
            watch.close()  # an open zenoh session would keep the interpreter from exiting
            try:
                recording = finalise(run_dir)
            except MergeFailed as exc:
                print(f"curiobot up: error: {exc}", flush=True)
                recording, status = None, 1
        summary = watch.summary()
        width = max(map(len, summary))
        for key, value in summary.items():
            print(f"  {key:<{width}}  {value}", flush=True)
        if recording is not None:
            print(f"curiobot up: recording {recording}", flush=True)
    return status


def _processes(server: xmlrpc.client.ServerProxy) -> dict[str, Any]:
    try:
        info: list[dict[str, Any]] = server.supervisor.getAllProcessInfo()  # type: ignore[assignment]
        return {p["name"]: p for p in info}
    except Exception:  # supervisord not up yet or already gone (socket, HTTP or RPC errors)
        return {}


def _wait_exited(server: xmlrpc.client.ServerProxy, names: list[str], timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        info = _processes(server)
        if all(info.get(n, {}).get("statename") in ("EXITED", "STOPPED", "FATAL") for n in names):
            return
        time.sleep(0.2)


def stop_phase(spec: ServiceSpec) -> int:
    """When a service stops (phases in order; a phase's services stop in parallel): the clock
    and the tutor first (no new steps), then the loop's services finish their last step, then
    the recorder drains its inbox and writes its footer, then the router."""
    if spec.drives_loop or spec.person_may_replace:
        return 0
    if spec.needs_bus and not spec.serves_live:
        return 1
    return 2 if spec.needs_bus else 3


def _shutdown(sup: subprocess.Popen, server: xmlrpc.client.ServerProxy) -> None:
    try:
        stop_all(server)
    except Exception:  # supervisord already gone (e.g. `curiobot down`) or not up yet
        pass
    try:
        sup.wait(timeout=15)
    except subprocess.TimeoutExpired:
        sup.terminate()
        sup.wait(timeout=5)


def stop_all(server: xmlrpc.client.ServerProxy) -> None:
    """Stop every service of a set in phases (``stop_phase``; a phase in parallel, asking
    supervisord not to wait), then supervisord; ~1-2 s where supervisord's own ordered stop
    takes a tick (~1 s) a program. A service that outlives ``stopwaitsecs`` is killed."""
    specs = [s for s in SPECS if s.name in _processes(server)]
    for phase in sorted({stop_phase(s) for s in specs}):
        info = _processes(server)
        names = [s.name for s in specs if stop_phase(s) == phase and s.name in info]
        pids = [info[n]["pid"] for n in names if info[n]["statename"] in ("RUNNING", "STARTING", "BACKOFF")]
        for name in names:
            try:
                server.supervisor.stopProcess(name, False)
            except xmlrpc.client.Fault:  # not running (exited, or never started)
                pass
        _wait_gone([p for p in pids if p], timeout=6.0)
    server.supervisor.shutdown()


def _wait_gone(pids: list[int], timeout: float) -> None:
    """Wait until these processes have exited (a zombie not yet reaped counts as gone)."""
    deadline = time.monotonic() + timeout
    while pids and time.monotonic() < deadline:
        pids = [p for p in pids if _alive(p)]
        time.sleep(0.02)


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def cmd_down(args: argparse.Namespace) -> int:
    run_dir = Path(args.run_dir) if args.run_dir else RUNS / "current"
    if not run_dir.exists():
        print(f"curiobot down: error: no run at {run_dir}", file=sys.stderr)
        return 2
    pid_file = run_dir.resolve() / "supervisord.pid"
    try:
        stop_all(rpc(run_dir.resolve()))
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
    if args.port and not args.connect:
        args.connect = [f"tcp/127.0.0.1:{args.port}"]
    seen: list[tuple[float, int]] = []
    with open_bus(args, args.robot or "p2dx", discover=True) as bus:
        bus.subscribe(m.Raw, lambda raw: seen.append((time.monotonic(), raw.t)))
        alive = bus.alive(timeout=1.0)
        deadline = time.monotonic() + args.window
        while time.monotonic() < deadline:
            bus.process(timeout=0.1)
    rate = None
    if len(seen) >= 2 and seen[-1][0] > seen[0][0]:
        rate = round((seen[-1][1] - seen[0][1]) / (seen[-1][0] - seen[0][0]), 1)
    missing = [s for s in ALWAYS_ALIVE if s not in alive]
    status = {"alive": alive, "missing": missing, "step": seen[-1][1] if seen else None, "steps_per_second": rate}
    if args.json:
        print(json.dumps(status))
    else:
        print(f"alive    {', '.join(alive) or '(none)'}")
        print(f"missing  {', '.join(missing) or '(none)'}")
        print(f"step     {status['step'] if seen else '(no world/raw seen)'}")
        print(f"steps/s  {rate if rate is not None else '-'}")
    return 0
