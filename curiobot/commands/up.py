"""``curiobot up``, ``down`` and ``status``: the process set under supervisord.

``up`` writes a supervisord config into a fresh run directory (``runs/<run-id>/``,
a log file per service under ``logs/``), starts supervisord in the foreground and
watches it: a crashed service is restarted (autorestart on unexpected exits), the run
ends when the world says so (``--steps`` done or the goal reached), and Ctrl-C,
SIGTERM or ``curiobot down`` stops every service in order (world first, recorder and
router last) and shuts supervisord down.

``up --robots N`` (or ids, ``alpha,beta``) starts a fleet on one router: each robot has its
own keys (``curiobot/<robot>/...``), seed (the run's seed plus its index), programs
(``r1-world``, ...), run directory (``RUN_DIR/<robot>/``, laid out as a one-robot run's:
logs, checkpoints, journals, recording, summary) and, secured, its own users, who may put
on its robot's keys alone. The run is complete when every robot's world has ended.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import secrets
import select
import shlex
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Any

from curiobot.commands import tracing
from curiobot.commands.flags import (
    ENDPOINT_FILE,
    RUN_FILE,
    RUN_SECURE_DIR,
    RUNS,
    SECURE_FILE,
    add_run_dir_flag,
    add_run_flags,
    add_zenoh_flags,
    fleet_of,
    open_bus,
    port_number,
    robot_of,
    run_config,
    running_set_run,
    seconds,
    settings_of,
)
from curiobot.commands.ports import PortGuard, free_port, port_free
from curiobot.commands.procset import (
    ROUTER,
    STOP_PARTS,
    Program,
    fleet_ids,
    process_set,
    reap,
    robot_and_services,
    stop_phases,
    supervisor_conf,
    wait_exited,
)
from curiobot.commands.secure import LOCAL, add_users, secure_init
from curiobot.commands.service import WRITE_FAILED, exit_now
from curiobot.commands.supervisor import UP_PID_FILE, Supervisor, alive, end, wait_gone
from curiobot.commands.viewer import start_viewer
from curiobot.commands.watch import RunWatch
from curiobot.registry import ALWAYS_ALIVE, CLOCKS, SPECS, USERS, fleet_users
from curiobot.services.recorder.node import MergeFailed, finalise
from curiobot.services.world.snapshot import Checkpoint
from curiobot.shared import messages as m
from curiobot.shared.bus import TRACE_ENV
from curiobot.shared.config import DEPLOY, ConfigError, RunConfig
from curiobot.shared.lazy import require
from curiobot.shared.loading import toml_value
from curiobot.shared.secure import CREDENTIALS, read_credentials

log = logging.getLogger("curiobot.up")
SUMMARY_FILE = "summary.json"
"""the end-of-run summary that ``up`` prints, also kept in the run directory."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("up", help="start the process set under supervision (Ctrl-C stops it)")
    add_run_flags(p, steps_help="end the run after this many steps (default: run until stopped)")
    p.set_defaults(condition=None)  # None here means interactive (see cmd_up)
    p.add_argument("--mode", choices=tuple(CLOCKS), default="realtime", help="world clock")
    p.add_argument("--port", type=port_number, default=7447, help="router port on 127.0.0.1")
    p.add_argument(
        "--compose",
        default=None,
        metavar="GROUPS",
        help="run services together in one process each group, handing the loop's messages over "
        "in-process: groups joined by + and separated by commas (world+fusion,motivation+rewards+action), "
        "or 'host' for every service but the router and the recorder in one (default: a process a service)",
    )
    p.add_argument(
        "--robots",
        default=None,
        metavar="N|IDS",
        help="a fleet on one router: N robots (r0 ... rN-1) or ids separated by commas, each with its "
        "own keys, seed (--seed plus its index), run directory RUN_DIR/<robot>, recording and, "
        "secured, users (default: one robot, p2dx)",
    )
    p.add_argument(
        "--view-robot",
        default=None,
        metavar="ID",
        help="--view of a fleet: the robot shown live (default: the first)",
    )
    p.add_argument(
        "--stand-in",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="with a person tutor: the scripted tutor (deploy/overlays/stand-in-tutor.toml) rewards "
        "the robot until the person's first reward, then falls silent (default: on in real time)",
    )
    p.add_argument(
        "--tutor",
        choices=("person", "auto"),
        default=None,
        help="interactive condition: a person with `curiobot tutor` (realtime default) "
        "or the scripted tutor (lockstep default)",
    )
    access = p.add_mutually_exclusive_group()
    access.add_argument(
        "--secure",
        default=None,
        metavar="DIR",
        help="log every session in with the credentials in DIR (made on first use as by `curiobot "
        "secure init`; default: RUN_DIR/credentials, made for the run); a set is secured either way",
    )
    access.add_argument(
        "--insecure",
        action="store_true",
        help="an open set: no logins, anyone who reaches the router's port may publish on every key",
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
        "--web-port",
        type=port_number,
        default=None,
        help="--view without a display: the web viewer's port on 127.0.0.1 (default: a free one)",
    )
    p.add_argument(
        "--grpc-port",
        type=port_number,
        default=None,
        help="--view: the port on 127.0.0.1 the recorder serves the live stream on (default: a free one)",
    )
    p.add_argument(
        "--trace",
        action="store_true",
        help="lockstep: every process traces its messages into RUN_DIR/trace, and at the end `up` "
        "prints where a step went (transport, callbacks, hand-off, handling, encoding, puts)",
    )
    p.add_argument(
        "--detach",
        action="store_true",
        help="leave the set running in the background once it has started (its progress in "
        "RUN_DIR/logs/up.out); `curiobot down` stops it",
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
    require("zenoh", "supervisor", "rerun")  # the set, and its recorder
    sys.stdout = _OutputThatMayClose(sys.stdout)
    stop = StopRequest()
    # The default process set is the one a person can tutor: the interactive condition.
    cfg = run_config(args, condition="interactive")
    if args.trace and args.mode != "lockstep":
        raise ConfigError("--trace needs --mode lockstep (a real-time step waits for its clock, not for its messages)")
    if not port_free(args.port):
        raise ConfigError(f"port {args.port} on 127.0.0.1 is in use (another process set? `curiobot down`, or --port)")
    for flag, port in (("--web-port", args.web_port), ("--grpc-port", args.grpc_port)):
        if port is not None and not args.view:
            raise ConfigError(f"{flag} is a port of the live view: it needs --view")
        if port is not None and (port == args.port or not port_free(port)):
            raise ConfigError(f"{flag} {port}: the port on 127.0.0.1 is in use")
    tutor = args.tutor or ("person" if args.mode == "realtime" else "auto")
    stand_in = args.stand_in if args.stand_in is not None else args.mode == "realtime"
    if cfg.condition == "interactive" and tutor == "person" and stand_in:
        # the scripted tutor stands in until the person's first key press (its settings first,
        # so the person's own overlays win)
        args.config = [str(DEPLOY / "overlays" / "stand-in-tutor.toml"), *(args.config or ())]
        cfg = run_config(args, condition="interactive")
    robots = fleet_ids(args.robots) if args.robots is not None else []
    if robots and args.trace:
        raise ConfigError("--trace follows one robot's steps: it cannot be given with --robots")
    if args.view_robot is not None and (not robots or not args.view):
        raise ConfigError("--view-robot chooses the robot of a fleet's live view: it needs --robots and --view")
    if args.view_robot is not None and args.view_robot not in robots:
        raise ConfigError(f"--view-robot {args.view_robot!r} is not in the fleet ({', '.join(robots)})")
    specs = process_set(cfg, person_tutors=tutor == "person", compose=args.compose, robots=robots)
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    fleet = f"-{len(robots)}robots" if robots else ""
    run_dir = (
        Path(args.run_dir) if args.run_dir else RUNS / f"{stamp}-{cfg.scenario.name}-{cfg.condition}-s{cfg.seed}{fleet}"
    )
    run_dir = run_dir.resolve()
    (run_dir / "logs").mkdir(parents=True, exist_ok=True)
    # each robot's run directory (the set's own for its one robot) and seed
    own = {r: run_dir / r for r in robots} if robots else {"": run_dir}
    seeds = {r: cfg.seed + i for i, r in enumerate(own)}
    for folder in own.values():
        (folder / "logs").mkdir(parents=True, exist_ok=True)
    if args.detach:
        return _detach(args, run_dir, stop)
    handler = logging.FileHandler(run_dir / "logs" / "up.log")
    handler.setFormatter(logging.Formatter("%(asctime)s up %(levelname)s %(message)s"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    secure = _secure(args, run_dir, robots)
    if args.trace:  # every process started from here on inherits it (supervisord and the services)
        os.environ[TRACE_ENV] = str(run_dir / "trace")
    live_port = (args.grpc_port or free_port()) if args.view else None
    live_robot = args.view_robot or (robots[0] if robots else "")
    conf = run_dir / "supervisord.conf"
    flags = {r: _service_args(args, cfg, tutor, folder, seeds[r]) for r, folder in own.items()}
    conf.write_text(supervisor_conf(run_dir, specs, flags, args.port, live_port, secure, live_robot))
    run = {"scenario": cfg.scenario.source or cfg.scenario.name, "condition": cfg.condition, "seed": cfg.seed}
    # run_id: the token every control message of this run carries (a stale or forged stop of
    # another run stops nothing); not a draw of the run itself, which the seed alone decides
    run_id = secrets.token_hex(8)
    about = {**run, "mode": args.mode, "steps": args.steps, "run_id": run_id}
    for folder in {run_dir, *own.values()}:  # tutor, topic and status find the set (or a robot of it) here
        (folder / ENDPOINT_FILE).write_text(f"tcp/127.0.0.1:{args.port}\n")
        if secure is not None:
            (folder / SECURE_FILE).write_text(f"{secure}\n")
    (run_dir / RUN_FILE).write_text(json.dumps(about | ({"robots": robots} if robots else {})) + "\n")
    for robot, folder in own.items():
        if robot:
            (folder / RUN_FILE).write_text(json.dumps(about | {"seed": seeds[robot], "robot": robot}) + "\n")
    _banner(args, cfg, tutor, run_dir, secure, specs, seeds if robots else {})
    viewer = None
    if live_port is not None:
        viewer, lines = start_viewer(live_port, own[live_robot], args.web_port)
        if robots:  # which robot of the fleet it shows
            lines[0] += f"  (robot {live_robot})"
        print("\n".join(lines))
    print("  stop           Ctrl-C or `make down`", flush=True)
    try:
        if stop.asked:  # stopped while it started: nothing runs yet
            print(f"curiobot up: stopped before the set started ({stop.asked})", flush=True)
            return 130
        status = _run_set(args, cfg, run_dir, specs, secure, conf, stop, own)
    finally:
        if viewer is not None:
            viewer.terminate()  # its own ^C may have ended it already: then this does nothing
            reap(viewer)
    if args.trace:
        _print_breakdown(run_dir / "trace")
    exit_now(status)  # everything is said and written: no interpreter teardown to wait for


def _run_set(
    args: argparse.Namespace,
    cfg: RunConfig,
    run_dir: Path,
    specs: list[Program],
    secure: Path | None,
    conf: Path,
    stop: StopRequest,
    own: dict[str, Path],
) -> int:
    """Start supervisord and the dead-man beside it, watch the set (each robot of a fleet,
    ``own``: its run directory by id), stop it."""
    # supervisord in a session of its own: a terminal's Ctrl-C reaches `up` (and make, tee),
    # and `up` stops the services itself, in parallel phases (supervisord's own shutdown
    # stops one program a tick, ~1 s each)
    sup = subprocess.Popen(
        [sys.executable, "-m", "supervisor.supervisord", "-c", str(conf)], cwd=Path.cwd(), start_new_session=True
    )
    (run_dir / UP_PID_FILE).write_text(f"{os.getpid()} {_start_time(os.getpid())}\n")
    with open(run_dir / "logs" / "deadman.log", "ab") as deadman_log:
        deadman = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "curiobot.commands.supervisor",
                "deadman",
                str(os.getpid()),
                str(sup.pid),
                str(run_dir),
            ],
            stdin=subprocess.DEVNULL,
            stdout=deadman_log,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # neither the terminal's ^C nor up's own end reaches it
        )
    watches = {
        robot: RunWatch(
            f"tcp/127.0.0.1:{args.port}",
            robot or cfg.robot,
            every=args.progress_every,
            secure=str(secure) if secure else None,
            label=robot,
        )
        for robot in own
    }
    try:
        return _watch(sup, run_dir, specs, watches, stop, own)
    finally:
        reap(deadman)  # it sees supervisord gone and exits


def _service_args(args: argparse.Namespace, cfg: RunConfig, tutor: str, run_dir: Path, seed: int) -> list[str]:
    """The flags every service of a robot is started with: the run's configuration, whole,
    with the robot's ``seed`` (a fleet's robots each their own)."""
    service_args = [
        "--mode",
        args.mode,
        "--scenario",
        cfg.scenario.source or cfg.scenario.name,
        "--condition",
        cfg.condition,
        "--seed",
        str(seed),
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
    return service_args


def _secure(args: argparse.Namespace, run_dir: Path, robots: list[str]) -> Path | None:
    """The credentials of the set (made on first use), or None with ``--insecure``. Made for
    the run in its own directory, they need no certificates: the set listens on loopback only.
    A fleet's have each robot's own users (``registry.fleet_users``), added to a ``--secure``
    directory that lacks them."""
    if args.insecure:
        return None
    secure = Path(args.secure).resolve() if args.secure else run_dir / RUN_SECURE_DIR
    users = fleet_users(robots) if robots else USERS
    if not (secure / CREDENTIALS).exists():
        made = secure_init(secure, LOCAL, certificates=args.secure is not None, users=users)
        if args.secure:
            print(f"curiobot up: made the credentials of a secured set in {secure} ({len(made)} files)")
    elif added := add_users(secure, users):
        print(f"curiobot up: added {len(added)} users to {secure / CREDENTIALS} ({added[0]} ... {added[-1]})")
    read_credentials(secure)  # a malformed file fails here, before anything starts
    return secure


def _banner(
    args: argparse.Namespace,
    cfg: RunConfig,
    tutor: str,
    run_dir: Path,
    secure: Path | None,
    specs: list[Program],
    fleet: dict[str, int],
) -> None:
    seeds = f"seeds {min(fleet.values())}-{max(fleet.values())}" if fleet else f"seed {cfg.seed}"
    print(
        f"curiobot up: {cfg.scenario.name} / {cfg.condition} / {seeds}, {args.mode}"
        + (f", {args.steps} steps" if args.steps else "")
        + (f", {len(fleet)} robots" if fleet else "")
    )
    print(f"  run directory  {run_dir}")
    if fleet:
        listed = ", ".join(f"{r} (seed {s})" for r, s in fleet.items())
        print(f"  robots         {listed}: each in {run_dir}/<robot>/, its keys under curiobot/<robot>/")
    if secure is None:
        print(f"  access         OPEN (--insecure): anyone who reaches 127.0.0.1:{args.port} may publish on every key")
    else:
        print(f"  access         secured: every session logs in, each user puts only on its own keys ({secure})")
    where = f"{run_dir}/<robot>" if fleet else str(run_dir)
    print(f"  recording      {where}/recording.rrd  (view: rerun {where}/recording.rrd)")
    print(f"  service logs   {where}/logs/")
    if args.compose:
        shown = [p.name for p in specs if not fleet or p.robot in ("", next(iter(fleet)))]
        more = f", ... ({len(specs)} in all)" if fleet else ""
        print(f"  processes      {', '.join(shown)}{more}  (--compose: a group's services in one process)")
    if cfg.condition == "interactive" and tutor == "person":
        choose = " --robot ID" if fleet else ""
        print(
            f"  tutor          .venv/bin/curiobot tutor{choose}   (it finds this set; or --connect tcp/127.0.0.1:{args.port})"
        )


def _detach(args: argparse.Namespace, run_dir: Path, stop: StopRequest) -> int:
    """``up --detach``: the same ``up`` in a session of its own (its output in
    ``logs/up.out``), left running once its set has started; ``curiobot down`` stops it."""
    argv = [a for a in args.argv if a != "--detach"]
    out = run_dir / "logs" / "up.out"
    with open(out, "wb") as sink:
        child = subprocess.Popen(
            [sys.executable, "-m", "curiobot", *argv, "--run-dir", str(run_dir)],
            stdin=subprocess.DEVNULL,
            stdout=sink,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    link, deadline = Supervisor(run_dir), time.monotonic() + 60
    while child.poll() is None and link.processes() is None and not stop.asked:
        if time.monotonic() > deadline:
            print(f"curiobot up: the detached set has not started in 60 s; see {out}", flush=True)
            return 1
        time.sleep(0.2)
    if stop.asked:
        child.terminate()
        reap(child, timeout=30)
        return 130
    print(out.read_text(errors="replace"), end="", flush=True)
    if child.poll() is not None:
        return int(child.returncode or 1)
    print(f"curiobot up: detached (pid {child.pid}); progress in {out}; `curiobot down` stops it", flush=True)
    return 0


def _print_breakdown(folder: Path) -> None:
    """Where the run's steps went, from its trace (``curiobot.commands.tracing``), also as breakdown.json."""
    try:
        breakdown = tracing.breakdown(tracing.load(folder))
    except ValueError as exc:
        print(f"curiobot up: no breakdown of the steps: {exc}", flush=True)
        return
    (folder / "breakdown.json").write_text(json.dumps(breakdown, indent=1) + "\n")
    for line in tracing.describe(breakdown):
        print(line, flush=True)


def _point_current(run_dir: Path) -> None:
    """``runs/current`` -> this run, replaced in one rename (a reader never finds it missing)."""
    RUNS.mkdir(exist_ok=True)
    new = RUNS / f".current-{os.getpid()}"
    new.unlink(missing_ok=True)
    new.symlink_to(run_dir)
    new.replace(RUNS / "current")


def _write_failure(run_dir: Path, name: str) -> str:
    """The line in which a service said which file it could not write (a fleet's program
    ``r1-world`` in ``r1/logs/world.log``)."""
    robot, services = robot_and_services(name)
    try:
        lines = (run_dir / robot / "logs" / f"{services}.log").read_text(errors="replace").splitlines()
    except OSError:
        lines = []
    said = [line.split(" ERROR ", 1)[-1].split("; the service stops")[0] for line in lines if "cannot write" in line]
    return said[0] if said else f"{name} could not write its run directory {run_dir}"


class StopRequest:
    """Ctrl-C and SIGTERM, taken from the start of ``up``: a stop while the set starts ends
    the start (no traceback, nothing left running), a stop while it runs ends the run, and a
    second one while it stops changes nothing (the stop is already on its way)."""

    def __init__(self) -> None:
        self.asked: str | None = None
        self._wake, wakeup = os.pipe()
        os.set_blocking(wakeup, False)
        signal.set_wakeup_fd(wakeup)  # a signal ends `wait` at once, not at its timeout
        signal.signal(signal.SIGINT, self._ask)
        signal.signal(signal.SIGTERM, self._ask)

    def _ask(self, signum: int, _frame: object) -> None:
        self.asked = self.asked or signal.Signals(signum).name

    def wait(self, seconds: float) -> None:
        """Sleep ``seconds``, or less when a signal comes."""
        if select.select([self._wake], [], [], seconds)[0]:
            os.read(self._wake, 512)


def _watch(
    sup: subprocess.Popen,
    run_dir: Path,
    specs: list[Program],
    watches: dict[str, RunWatch],
    stop: StopRequest,
    own: dict[str, Path],
) -> int:
    link = Supervisor(run_dir)
    status, ended, started, deaf = 0, "stopped", False, False
    guard = PortGuard(int(next(iter(watches.values())).endpoint.rsplit(":", 1)[1]))
    clocks = [s.name for s in specs if s.drives_loop]  # a world a robot
    try:
        while sup.poll() is None and not stop.asked:
            stop.wait(0.3)
            for watch in watches.values():
                watch.poll()
            info = link.processes()
            if info is None:
                if started and link.failures >= 10 and not deaf:  # ~3 s: say so, once (logs/up.log has each)
                    print(f"curiobot up: supervisord does not answer; see {run_dir / 'logs' / 'up.log'}", flush=True)
                    deaf = True
                continue
            if not started:
                _point_current(run_dir)  # only a set that has started is the current one
                started = True
            taken = guard.check(info.get(ROUTER), time.monotonic())
            if taken:
                log.error("%s; the set stops", taken)
                print(f"curiobot up: error: {taken}; the set stops", flush=True)
                status, ended = 1, "port taken"
                break
            failed = [n for n, p in info.items() if p["statename"] == "EXITED" and p["exitstatus"] == WRITE_FAILED]
            if failed:
                print(
                    f"curiobot up: error: {_write_failure(run_dir, failed[0])}; the set stops (what was written is kept)",
                    flush=True,
                )
                status, ended = 1, "write failed"
                break
            done = [c for c in clocks if info.get(c, {}).get("statename") == "EXITED" and info[c]["exitstatus"] == 0]
            if clocks and len(done) == len(clocks):  # every robot's world has ended its run
                wait_exited(link, [s.name for s in specs if s.needs_bus and s.name in info], timeout=20)
                print("curiobot up: run complete", flush=True)
                ended = "complete"
                break
        else:
            if sup.poll() is not None:
                print(f"curiobot up: error: supervisord exited ({sup.returncode}); the set stops", flush=True)
                status, ended = 1, "supervisord exited"
    finally:
        print("curiobot up: stopping services" + (f" ({stop.asked})" if stop.asked else ""), flush=True)
        marks = [time.monotonic()]
        for watch in watches.values():
            watch.poll()
        end(sup.pid, link, stop_phases(s.name for s in specs))
        marks.append(time.monotonic())
        reap(sup)
        marks.append(time.monotonic())
        for watch in watches.values():
            watch.close()  # an open zenoh session would keep the interpreter from exiting
        marks.append(time.monotonic())
        recordings: dict[str, Path | None] = {}
        for robot, folder in own.items():
            try:
                recordings[robot] = finalise(folder)
            except MergeFailed as exc:
                print(f"curiobot up: error: {exc}", flush=True)
                recordings[robot], status = None, 1
        marks.append(time.monotonic())
        parts = ", ".join(f"{w} {b - a:.2f} s" for w, a, b in zip(STOP_PARTS, marks, marks[1:]))
        log.info("stopped in %.2f s: %s", marks[-1] - marks[0], parts)
        summaries = {}
        for robot, folder in own.items():
            summaries[robot] = _from_world(watches[robot].summary(), folder)
            record = {"ended": ended, "status": status, **summaries[robot], "recording": _path(recordings[robot])}
            (folder / SUMMARY_FILE).write_text(json.dumps(record, indent=1) + "\n")
        if "" in own:  # one robot: its summary is the set's
            for line in _table({"": summaries[""]}):
                print(line, flush=True)
            if recordings[""] is not None:
                print(f"curiobot up: recording {recordings['']}", flush=True)
        else:
            fleet = {
                "ended": ended,
                "status": status,
                "robots": {r: {**summaries[r], "recording": _path(recordings[r])} for r in own},
            }
            (run_dir / SUMMARY_FILE).write_text(json.dumps(fleet, indent=1) + "\n")
            for line in _table(summaries):
                print(line, flush=True)
            print(f"curiobot up: recordings {run_dir}/<robot>/recording.rrd", flush=True)
        print(f"curiobot up: summary {run_dir / SUMMARY_FILE}", flush=True)
    return status


def _path(path: Path | None) -> str | None:
    return str(path) if path is not None else None


def _table(summaries: dict[str, dict[str, object]]) -> list[str]:
    """The summary's lines: a key and its value a line, and in a fleet a column a robot."""
    keys = list(next(iter(summaries.values())))
    width = max(map(len, keys))
    if list(summaries) == [""]:
        return [f"  {key:<{width}}  {value}" for key, value in summaries[""].items()]
    cols = {r: max(len(r), *(len(str(s.get(k))) for k in keys)) for r, s in summaries.items()}
    lines = ["  " + " " * width + "".join(f"  {r:>{cols[r]}}" for r in summaries)]
    for key in keys:
        lines.append(f"  {key:<{width}}" + "".join(f"  {str(s.get(key)):>{cols[r]}}" for r, s in summaries.items()))
    return lines


def _from_world(summary: dict[str, object], run_dir: Path) -> dict[str, object]:
    """The watch's counts, with the steps and the goal as the world's own state has them (its
    checkpoint, written by the world alone): what the watch heard cannot overrule it."""
    world = Checkpoint(run_dir / "world.json").load()
    if world is None:
        return summary
    own = {"steps": int(world["t"]), "goal_reached": bool(world.get("goal_reached", False))}
    differ = {k: (summary.get(k), v) for k, v in own.items() if summary.get(k) != v}
    if differ:
        log.warning("the watch heard %s; the world's own state wins", differ)
        if not own["goal_reached"]:
            summary = {**summary, "goal_step": None}
    return {**summary, **own}


def _owner(run_dir: Path) -> int | None:
    """The pid of the ``up`` that runs this set, if it still runs (its pid and start time, so
    a reused pid is not taken for it)."""
    try:
        pid, started = (int(v) for v in (run_dir / UP_PID_FILE).read_text().split())
    except (OSError, ValueError):
        return None
    return pid if alive(pid) and _start_time(pid) == started else None


def _start_time(pid: int) -> int | None:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19])
    except (OSError, IndexError, ValueError):
        return None


def cmd_down(args: argparse.Namespace) -> int:
    """Stop a set: ask its ``up`` (it stops the set and merges the recording as on Ctrl-C);
    with no ``up`` (killed, or the dead-man's call), stop it here and merge the recording."""
    run_dir = Path(args.run_dir) if args.run_dir else RUNS / "current"
    if not run_dir.exists():
        print(f"curiobot down: error: no run at {run_dir}", file=sys.stderr)
        return 2
    run_dir = run_dir.resolve()
    up = _owner(run_dir)
    if up is not None:
        os.kill(up, signal.SIGTERM)
        if wait_gone([up], timeout=60):
            print(f"curiobot down: error: up (pid {up}) is still stopping {run_dir}", file=sys.stderr)
            return 1
        print(f"curiobot down: stopped {run_dir}")
        return 0
    try:
        sup_pid = int((run_dir / "supervisord.pid").read_text())
    except (OSError, ValueError):
        sup_pid = None
    if sup_pid is None or not alive(sup_pid):
        print(f"curiobot down: nothing running for {run_dir}")
        return 0
    link = Supervisor(run_dir)
    end(sup_pid, link, stop_phases(link.processes() or [s.name for s in SPECS]))
    robots = running_set_run(run_dir).get("robots") or []  # a fleet: a recording a robot
    said = []
    for folder in [run_dir / str(r) for r in robots] or [run_dir]:
        try:
            recording = finalise(folder)
        except MergeFailed as exc:
            print(f"curiobot down: error: {exc}", file=sys.stderr)
            return 1
        said += [str(recording)] if recording else []
    print(f"curiobot down: stopped {run_dir}" + (f"; recording {', '.join(said)}" if said else ""))
    return 0


def cmd_status(args: argparse.Namespace) -> int:
    """Which services of the set are alive, its step and steps/s; in a fleet (``up --robots``)
    every robot's, or --robot's alone."""
    if args.port and not args.connect:
        args.connect = [f"tcp/127.0.0.1:{args.port}"]
    fleet = fleet_of(args) if not args.robot else []
    robots = fleet or [robot_of(args)]
    seen: dict[str, list[tuple[float, int]]] = {r: [] for r in robots}
    buses = []
    try:
        for robot in robots:  # a session a robot: a bus has one robot's keys
            buses.append(bus := open_bus(args, robot, discover=True))
            bus.subscribe(m.Raw, _marker(seen[robot]))
        alive = {r: bus.alive(timeout=1.0) for r, bus in zip(robots, buses, strict=True)}
        deadline = time.monotonic() + args.window
        while time.monotonic() < deadline:
            for bus in buses:
                bus.process(timeout=0.1 / len(buses))
    finally:
        for bus in buses:
            bus.close()
    report = {r: _status(alive[r], seen[r]) for r in robots}
    if args.json:
        print(json.dumps({"robots": report} if fleet else report[robots[0]]))
        return 0
    for robot in robots:
        status = report[robot]
        if fleet:
            print(f"robot    {robot}")
        print(f"alive    {', '.join(status['alive']) or '(none)'}")
        print(f"missing  {', '.join(status['missing']) or '(none)'}")
        print(f"step     {status['step'] if status['step'] is not None else '(no world/raw seen)'}")
        print(f"steps/s  {status['steps_per_second'] if status['steps_per_second'] is not None else '-'}")
    return 0


def _marker(marks: list[tuple[float, int]]) -> Callable[[m.Raw], None]:
    """A handler that notes when each raw reading came and its step."""
    return lambda raw: marks.append((time.monotonic(), raw.t))


def _status(alive: list[str], seen: list[tuple[float, int]]) -> dict[str, Any]:
    rate = None
    if len(seen) >= 2 and seen[-1][0] > seen[0][0]:
        rate = round((seen[-1][1] - seen[0][1]) / (seen[-1][0] - seen[0][0]), 1)
    missing = [s for s in ALWAYS_ALIVE if s not in alive]
    return {"alive": alive, "missing": missing, "step": seen[-1][1] if seen else None, "steps_per_second": rate}
