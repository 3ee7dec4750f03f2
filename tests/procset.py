"""Helpers to drive a real process set (`curiobot up`) from tests."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

from curiobot.commands.supervisor import Supervisor
from curiobot.services.world.snapshot import Checkpoint
from curiobot.shared.bus import ZenohBus, open_zenoh_bus
from tests.conftest import CURIOBOT, ROOT, free_port


class ProcessSet:
    def __init__(self, tmp: Path, *args: str, run_dir: Path | None = None, env: dict[str, str] | None = None) -> None:
        self.port = free_port()
        self.run_dir = run_dir or tmp / "run"
        self.log_path = tmp / "up.out"
        self.log = open(self.log_path, "w")
        self.proc = subprocess.Popen(
            [*CURIOBOT, "up", "--port", str(self.port), "--run-dir", str(self.run_dir), *args],
            cwd=ROOT,
            stdout=self.log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            env={**os.environ, **env} if env else None,
        )

    @property
    def endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.port}"

    @property
    def secure(self) -> Path | None:
        """The set's credentials (a default ``up`` makes them in its run directory; None when
        it runs ``--insecure``)."""
        written = self.run_dir / "secure"
        return Path(written.read_text().strip()) if written.exists() else None

    def bus(self, user: str = "observer", wait: float = 15.0) -> ZenohBus:
        """A session to the set's router, logged in as ``user`` when the set is secured."""
        deadline = time.monotonic() + wait
        while not (self.run_dir / "endpoint").exists() and time.monotonic() < deadline:
            time.sleep(0.1)  # up writes it once the credentials are in place
        return open_zenoh_bus("p2dx", connect=[self.endpoint], wait=wait, secure=self.secure, user=user)

    def step(self) -> int:
        snap = Checkpoint(self.run_dir / "world.json").load()
        return snap["t"] if snap else -1

    def wait_step(self, t: int, timeout: float = 60) -> None:
        deadline = time.monotonic() + timeout
        while self.step() < t:
            assert self.proc.poll() is None, self.output()
            assert time.monotonic() < deadline, f"step {self.step()} < {t} after {timeout} s\n{self.output()}"
            time.sleep(0.1)

    def pid_of(self, name: str) -> int:
        return Supervisor(self.run_dir).call("getProcessInfo", name)["pid"]

    def wait(self, timeout: float = 120) -> int:
        try:
            return self.proc.wait(timeout=timeout)
        finally:
            self.log.flush()

    def output(self) -> str:
        self.log.flush()
        return self.log_path.read_text()

    def kill(self) -> None:
        """Kill a set still running (a test that did not see it end). supervisord's programs run
        in process groups of their own, so every process naming this run directory goes too;
        a set that ended by itself is left alone, for the tests' leftover checks."""
        if self.proc.poll() is not None:
            return
        os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait()
        for pid in pids_mentioning(str(self.run_dir)):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def fast_realtime_set(tmp: Path, *args: str) -> ProcessSet:
    """A real-time set at 10 steps/s of wall time (one tick a step): reach_goal, random, 150 steps."""
    fast = tmp / "fast.toml"
    fast.write_text("[world]\nticks_per_step = 1\n")
    options = ("--mode", "realtime", "--steps", "150", "--scenario", "reach_goal", "--condition", "random")
    return ProcessSet(tmp, *options, "--config", str(fast), *args)


def view_processes_after_the_run(grpc_url: str) -> list[str]:
    """Viewers of that live stream still running (``up`` must stop the one it started)."""
    port = grpc_url.rsplit(":", 1)[1].split("/")[0]
    return [c for c in leftover_processes("--serve-web") if port in c]


def _live_processes(marker: str) -> list[tuple[int, str]]:
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmd = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            state = (proc / "stat").read_text().split()[2]
        except OSError:
            continue
        if marker in cmd and state != "Z":
            found.append((int(proc.name), cmd))
    return found


def pids_mentioning(marker: str) -> list[int]:
    return [pid for pid, _ in _live_processes(marker) if pid != os.getpid()]


def leftover_processes(marker: str) -> list[str]:
    """Command lines of live processes that mention ``marker`` (the run directory)."""
    return [cmd for _, cmd in _live_processes(marker)]
