"""The process set as supervisord runs it: which services in which programs (one service
each, or a composed group, ``up --compose``), the supervisord configuration ``up`` writes,
and the phases a set is stopped in (world first, recorder and router last)."""

from __future__ import annotations

import logging
import shlex
import subprocess
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from curiobot.commands.service import WRITE_FAILED
from curiobot.commands.supervisor import GONE, Supervisor, socket_for
from curiobot.registry import BY_NAME, SPECS, ServiceSpec, composition, named_in, program_name
from curiobot.shared.config import RunConfig

log = logging.getLogger("curiobot.up")


@dataclass(frozen=True)
class Program:
    """One process of a set under supervisord: a service alone, or services composed."""

    members: tuple[ServiceSpec, ...]

    @property
    def name(self) -> str:
        """the program's name: its services joined by ``+`` (``curiobot service`` takes it)."""
        return program_name(self.members)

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


def process_set(cfg: RunConfig, person_tutors: bool, compose: str | None = None) -> list[Program]:
    """The programs of a set in start order (by priority; registry order among equals): each
    service alone, or with ``compose`` (``up --compose``) the groups it names, each group of
    the services this set has (a service the set does not run is left out of its group)."""
    replaced = person_tutors and not cfg.tutor.stand_in
    chosen = [s for s in SPECS if s.wanted(cfg) and not (replaced and s.person_may_replace)]
    groups = [tuple(s for s in g if s in chosen) for g in composition(compose)] if compose else []
    grouped = {s for g in groups for s in g}
    programs = [Program(g) for g in groups if g] + [Program((s,)) for s in chosen if s not in grouped]
    return sorted(programs, key=lambda p: (p.priority, SPECS.index(p.members[0])))


def supervisor_conf(
    run_dir: Path,
    specs: list[Program],
    service_args: list[str],
    port: int,
    live_port: int | None = None,
    secure: Path | None = None,
) -> str:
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
        if any(s.waits_for_peers for s in spec.members):
            # every other service of the set, composed with it or not, holds a token of its own
            peers = [s.name for p in specs for s in p.members if s.holds_token and not s.waits_for_peers]
            cmd += "".join(f" --wait-for {name}" for name in peers)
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


def stop_phases(names: Iterable[str]) -> list[list[str]]:
    """The programs of a set (``Program.name``) in the order they stop: a program's phase is
    its earliest service's (``stop_phase``; registry order within a phase)."""
    phase, first = {}, {}
    for name in names:
        members = [BY_NAME[n] for n in named_in(name) if n in BY_NAME]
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
