"""The process set as supervisord runs it: which services in which programs (one service
each, or a composed group, ``up --compose``), for one robot or a fleet of them on one router
(``up --robots``: robot ``r1``'s programs are ``r1-world``, ``r1-fusion``, ...), the
supervisord configuration ``up`` writes, and the phases a set is stopped in (world first,
recorder and router last)."""

from __future__ import annotations

import logging
import re
import shlex
import subprocess
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from curiobot.commands.service import WRITE_FAILED
from curiobot.commands.supervisor import GONE, Supervisor, socket_for
from curiobot.registry import BY_NAME, SPECS, ServiceSpec, composition, named_in, program_name
from curiobot.shared.config import ConfigError, RunConfig

log = logging.getLogger("curiobot.up")


ROBOT_SEP = "-"
"""what joins a fleet's robot id and a program of it (``r1-world+fusion``); a service's name
holds none, so the last one splits them."""
FLEET_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,31}")
"""a fleet's robot id: a key chunk, a supervisord program's prefix and a user's (``r1.action``)."""


def robot_and_services(name: str) -> tuple[str, str]:
    """A program's name read back: its robot's id (empty: the set's one robot) and its services
    (``r1-world+fusion`` -> ("r1", "world+fusion"))."""
    robot, _, services = name.rpartition(ROBOT_SEP)
    return robot, services


@dataclass(frozen=True)
class Program:
    """One process of a set under supervisord: a service alone, or services composed, of the
    set's one robot (``robot`` empty) or of one robot of a fleet."""

    members: tuple[ServiceSpec, ...]
    robot: str = ""

    @property
    def services(self) -> str:
        """its services joined by ``+``, as ``curiobot service`` takes them."""
        return program_name(self.members)

    @property
    def name(self) -> str:
        """the program's name: its services, after its robot's id in a fleet (``r1-world``)."""
        return f"{self.robot}{ROBOT_SEP}{self.services}" if self.robot else self.services

    @property
    def priority(self) -> int:
        """a group starts at its last member's turn (a group with the world, which waits for
        every peer, after every other program)."""
        return max(s.priority for s in self.members)

    @property
    def drives_loop(self) -> bool:
        return any(s.drives_loop for s in self.members)

    @property
    def needs_bus(self) -> bool:
        return all(s.needs_bus for s in self.members)

    @property
    def serves_live(self) -> bool:
        return any(s.serves_live for s in self.members)

    @property
    def nice(self) -> bool:
        return all(s.nice for s in self.members)


def process_set(
    cfg: RunConfig, person_tutors: bool, compose: str | None = None, robots: Sequence[str] = ()
) -> list[Program]:
    """The programs of a set in start order (by priority; registry order among equals): each
    service alone, or with ``compose`` (``up --compose``) the groups it names, each group of
    the services this set has (a service the set does not run is left out of its group).
    With ``robots`` (a fleet), one router and every other program once for each robot."""
    replaced = person_tutors and not cfg.tutor.stand_in
    chosen = [s for s in SPECS if s.wanted(cfg) and not (replaced and s.person_may_replace)]
    groups = [tuple(s for s in g if s in chosen) for g in composition(compose)] if compose else []
    grouped = {s for g in groups for s in g}
    programs = [Program(g) for g in groups if g] + [Program((s,)) for s in chosen if s not in grouped]
    if robots:
        shared = [p for p in programs if not p.needs_bus]  # the router: one for the fleet
        own = [p for p in programs if p.needs_bus]
        programs = shared + [Program(p.members, robot) for robot in robots for p in own]
    return sorted(programs, key=lambda p: (p.priority, SPECS.index(p.members[0])))


def fleet_ids(text: str) -> list[str]:
    """The robots of ``up --robots``: a count (``3``: r0, r1, r2) or ids separated by commas
    (``alpha,beta``); a bad one is a one-line ConfigError."""
    text = text.strip()
    if text.isdigit():
        if not 1 <= int(text) <= MAX_FLEET:
            raise ConfigError(f"--robots {text}: a fleet has 1 to {MAX_FLEET} robots")
        return [f"r{i}" for i in range(int(text))]
    ids = [part.strip() for part in text.split(",")]
    for robot in ids:
        if not FLEET_ID.fullmatch(robot):
            raise ConfigError(
                f"--robots: robot id {robot!r} must be 1-32 letters, digits, '_' or '-', starting with a letter or digit"
            )
    if len(set(ids)) != len(ids):
        raise ConfigError(f"--robots {text!r} names a robot twice")
    if len(ids) > MAX_FLEET:
        raise ConfigError(f"--robots: a fleet has 1 to {MAX_FLEET} robots, not {len(ids)}")
    return ids


MAX_FLEET = 64
"""the most robots ``up --robots`` starts on one router (each is several processes)."""


def supervisor_conf(
    run_dir: Path,
    specs: list[Program],
    service_args: Mapping[str, list[str]],
    port: int,
    live_port: int | None = None,
    secure: Path | None = None,
    live_robot: str = "",
) -> str:
    """supervisord's configuration of the set: ``service_args`` the flags of every service of
    a robot, by its id (``""``: the set's one robot); a fleet's robot ``r1``'s services run in
    ``run_dir/r1`` (their logs in its ``logs/``); the recorder of ``live_robot`` serves ``live_port``."""
    endpoint = f"tcp/127.0.0.1:{port}"
    py = sys.executable
    lines = [
        "[unix_http_server]",
        f"file={socket_for(run_dir)}",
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
        f"serverurl=unix://{socket_for(run_dir)}",
        "",
    ]
    for spec in specs:
        own = run_dir / spec.robot if spec.robot else run_dir  # a fleet's robot: its own run directory
        if spec.needs_bus:
            robot = f" --robot {spec.robot}" if spec.robot else ""
            cmd = (
                f"{py} -m curiobot service {spec.services} --connect {endpoint} --run-dir {own}{robot} "
                f"{' '.join(service_args[spec.robot])}"
            )
        else:
            # --run-dir names the set on its command line too (leftover checks, cleanup)
            cmd = f"{py} -m curiobot service {spec.services} --listen {endpoint} --run-dir {run_dir}"
        if secure is not None:
            cmd += f" --secure {shlex.quote(str(secure))}"
        if any(s.waits_for_peers for s in spec.members):
            # every other service of its robot, composed with it or not, holds a token of its own
            mates = [p for p in specs if p.robot == spec.robot]
            peers = [s.name for p in mates for s in p.members if s.holds_token and not s.waits_for_peers]
            cmd += "".join(f" --wait-for {name}" for name in peers)
        if spec.serves_live and live_port is not None and spec.robot == live_robot:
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
            f"stdout_logfile={own / 'logs' / (spec.services + '.log')}",
            "redirect_stderr=true",
            'environment=PYTHONUNBUFFERED="1"',
            "",
        ]
    return "\n".join(lines)


def stop_phases(names: Iterable[str]) -> list[list[str]]:
    """The programs of a set (``Program.name``) in the order they stop: a program's phase is
    its earliest service's (``stop_phase``; registry order within a phase, a fleet's robots
    together in each)."""
    phase, first = {}, {}
    for name in names:
        members = [BY_NAME[n] for n in named_in(robot_and_services(name)[1]) if n in BY_NAME]
        if members:
            phase[name] = min(stop_phase(s) for s in members)
            first[name] = min(SPECS.index(s) for s in members)
    order = sorted(phase, key=first.__getitem__)
    return [[n for n in order if phase[n] == p] for p in sorted(set(phase.values()))]


ROUTER = next(s.name for s in SPECS if not s.needs_bus)  # never composed (``ServiceSpec.alone``)
"""the set's program that listens on the port: the one service with no session of its own."""


STOP_PARTS = ("services", "supervisord", "watch", "recording")
"""what ``up``'s stop spends its time on, in order (logged in ``logs/up.log``)."""


def reap(proc: subprocess.Popen, timeout: float = 5.0) -> None:
    """Wait for a child that was asked to stop; terminate, then kill, one that does not."""
    for finish in (None, proc.terminate, proc.kill):
        if finish is not None:
            finish()
        try:
            proc.wait(timeout=timeout)
            return
        except subprocess.TimeoutExpired:
            log.warning("pid %d did not exit in %.0f s", proc.pid, timeout)


def wait_exited(link: Supervisor, names: list[str], timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        info = link.processes() or {}
        if all(info.get(n, {}).get("statename") in GONE for n in names):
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
