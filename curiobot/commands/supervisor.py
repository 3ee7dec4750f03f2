"""The link between ``curiobot up`` and its set's supervisord, and the set's dead-man.

supervisord's XML-RPC socket appears some time after the process starts, and an xmlrpc
``ServerProxy`` whose first request failed stays in ``Request-sent`` for good (every later
call raises ``CannotSendRequest``). So ``Supervisor`` opens a fresh connection for every
call, with a timeout, waits for the socket before its first call, and logs every failed
call instead of swallowing it: a late socket, a failed call or a slow machine cannot wedge
the watch or the stop.

The dead-man (``python -m curiobot.commands.supervisor deadman UP_PID SUPERVISORD_PID RUN_DIR``) is a
small process of its own session that ``up`` starts beside supervisord: when ``up`` dies
(kill -9 included) it becomes ``curiobot down`` for the run, which stops the set in the
phases ``up`` would have and merges the recording; when supervisord ends first (the set
stopped), it exits. While it waits it has imported only the standard library and
supervisor's transport (~24 MB, no CPU: it blocks on the two processes' pidfds).
"""

from __future__ import annotations

import hashlib
import http.client
import logging
import os
import select
import signal
import socket
import sys
import time
import xmlrpc.client
from pathlib import Path
from typing import Any

from curiobot.shared.lazy import require

try:
    from supervisor.xmlrpc import SupervisorTransport, UnixStreamHTTPConnection
except ModuleNotFoundError:  # the process set's (curiobot[set]): a Supervisor says so when made
    SupervisorTransport = UnixStreamHTTPConnection = object

log = logging.getLogger("curiobot.up")
UP_PID_FILE = "up.pid"
"""the pid of the ``up`` that owns the set, for ``curiobot down``."""
GONE = ("EXITED", "STOPPED", "FATAL")
"""supervisord's states of a program that no longer runs."""


class SupervisorError(Exception):
    """A call to supervisord that did not get an answer (no socket yet, gone, or timed out)."""


def socket_for(run_dir: Path) -> str:
    """The set's supervisord socket: unix socket paths are limited to ~100 bytes, so a short
    path unique to the run directory."""
    digest = hashlib.sha1(str(run_dir.resolve()).encode()).hexdigest()[:12]
    return f"/tmp/curiobot-{digest}.sock"


class _Connection(UnixStreamHTTPConnection):
    """supervisor's unix-socket connection, with a timeout: a supervisord that is stopped
    (SIGSTOP) or swamped cannot hold a call for ever."""

    def connect(self) -> None:
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.settimeout(self.timeout if isinstance(self.timeout, float | int) else None)
        self.sock.connect(self.socketfile)


class _Transport(SupervisorTransport):
    def __init__(self, path: str, timeout: float) -> None:
        super().__init__(None, None, f"unix://{path}")

        def connection() -> _Connection:
            conn = _Connection("localhost", timeout=timeout)
            conn.socketfile = path
            return conn

        self._get_connection = connection


class Supervisor:
    """Calls to one set's supervisord, each on its own connection (see the module's docstring)."""

    def __init__(self, run_dir: Path, timeout: float = 5.0) -> None:
        require("supervisor")
        self.path = socket_for(run_dir)
        self.timeout = timeout
        self.failures = 0
        """calls that got no answer since the last one that did (logged, not swallowed)."""
        self._said: str | None = None

    def call(self, method: str, *args: Any) -> Any:
        """``supervisor.<method>(*args)``; ``SupervisorError`` when no answer came.
        A ``xmlrpc.client.Fault`` (supervisord answered: e.g. not running) passes through."""
        transport = _Transport(self.path, self.timeout)
        proxy = xmlrpc.client.ServerProxy("http://127.0.0.1", transport=transport)
        try:
            answer = getattr(proxy.supervisor, method)(*args)
        except xmlrpc.client.Fault:
            raise
        except (OSError, http.client.HTTPException, xmlrpc.client.Error) as exc:
            self.failures += 1
            said = f"supervisor.{method}: {type(exc).__name__}: {exc}"
            if said != self._said:  # each new kind of failure once, not a line every poll
                log.warning("%s (failure %d in a row)", said, self.failures)
                self._said = said
            raise SupervisorError(said) from exc
        finally:
            transport.close()
        if self.failures:
            log.info("supervisord answers again after %d failed calls", self.failures)
        self.failures, self._said = 0, None
        return answer

    def ready(self) -> bool:
        """Whether supervisord's socket exists and it answers."""
        if not os.path.exists(self.path):
            return False
        try:
            self.call("getState")
        except SupervisorError:
            return False
        return True

    def processes(self) -> dict[str, dict[str, Any]] | None:
        """Every program's info by name; None when supervisord does not answer (logged)."""
        if not os.path.exists(self.path):
            return None
        try:
            info: list[dict[str, Any]] = self.call("getAllProcessInfo")
        except SupervisorError:
            return None
        return {p["name"]: p for p in info}

    def stop(self, phases: list[list[str]], wait: float = 6.0) -> None:
        """Stop the set's programs phase by phase (a phase's programs in parallel, supervisord
        not waiting for them; the next phase once they are gone), then supervisord itself.
        ~1-2 s where supervisord's own ordered stop takes a tick (~1 s) a program. Failed
        calls are logged and the stop goes on: it never raises."""
        for names in phases:
            began = time.monotonic()
            info = self.processes() or {}
            pids = [info[n]["pid"] for n in names if n in info and info[n]["statename"] not in GONE]
            for name in names:
                try:
                    self.call("stopProcess", name, False)
                except xmlrpc.client.Fault:  # not running (exited, or never started)
                    pass
                except SupervisorError:
                    break  # logged; supervisord is gone or deaf: the caller ends it by its pid
            left = wait_gone([p for p in pids if p], timeout=wait)
            self._await_reaped(names, timeout=1.0)
            log.info(
                "stopped %s in %.2f s%s", ", ".join(names), time.monotonic() - began, f"; {left} left" * bool(left)
            )
        try:
            self.call("shutdown")
        except (SupervisorError, xmlrpc.client.Fault):
            pass  # logged (or already shutting down)

    def _await_reaped(self, names: list[str], timeout: float) -> None:
        """Wait until supervisord has reaped these programs too: one it has not reaped when it
        is told to shut down costs a tick of its loop (~1 s) more."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            info = self.processes()
            if info is None or all(info.get(n, {}).get("statename", "STOPPED") in GONE for n in names):
                return
            time.sleep(0.02)


def alive(pid: int) -> bool:
    """Whether the process runs (a zombie not yet reaped counts as gone)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def wait_gone(pids: list[int], timeout: float) -> list[int]:
    """Wait until these processes have exited; those still running at the timeout."""
    deadline = time.monotonic() + timeout
    while pids and time.monotonic() < deadline:
        pids = [p for p in pids if alive(p)]
        if pids:
            time.sleep(0.02)
    return [p for p in pids if alive(p)]


def end(sup_pid: int, link: Supervisor, phases: list[list[str]], wait: float = 10.0) -> None:
    """Stop the set and see supervisord gone: the phased stop, then supervisord's own
    SIGTERM, then SIGKILL of it and of every program it still had (their groups). A
    supervisord that does not answer yet has started no program (it opens its socket
    first): its SIGTERM ends it at once."""
    info = link.processes()
    if info is None:
        log.info("supervisord %d does not answer (yet): SIGTERM", sup_pid)
        _signal(sup_pid, signal.SIGTERM)
    else:
        link.stop(phases)
    if not wait_gone([sup_pid], wait):
        return
    log.warning("supervisord %d did not stop in %.0f s: SIGTERM", sup_pid, wait)
    _signal(sup_pid, signal.SIGTERM)
    if not wait_gone([sup_pid], 5.0):
        return
    log.warning("supervisord %d did not stop on SIGTERM: SIGKILL, with its programs", sup_pid)
    programs = [p["pid"] for p in (link.processes() or info or {}).values() if p["pid"]]
    for pid in [sup_pid, *programs]:
        _signal(pid, signal.SIGKILL, group=pid != sup_pid)


def _signal(pid: int, sig: int, group: bool = False) -> None:
    try:
        os.killpg(pid, sig) if group else os.kill(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _wait_either(up_pid: int, sup_pid: int) -> bool:
    """Block until ``up`` or supervisord ends; True when ``up`` went first."""
    try:
        fds = {os.pidfd_open(up_pid): True, os.pidfd_open(sup_pid): False}
    except (ProcessLookupError, AttributeError, OSError):
        fds = {}
    if fds:
        ready, _, _ = select.select(list(fds), [], [])
        return fds[ready[0]] and alive(sup_pid)
    while alive(up_pid) and alive(sup_pid):  # no pidfd (an old kernel): poll
        time.sleep(0.25)
    return not alive(up_pid) and alive(sup_pid)


def deadman(up_pid: int, sup_pid: int, run_dir: Path) -> int:
    """Wait for ``up`` or supervisord to end; if ``up`` went first, become ``curiobot down``
    for the run (the phased stop and the merge of the recording, as ``up`` would have)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # its own session; still, a stray ^C is not a stop
    if not _wait_either(up_pid, sup_pid):
        return 0
    log.warning("up (pid %d) is gone while its set runs: the dead-man stops the set", up_pid)
    logging.shutdown()
    down = [sys.executable, "-m", "curiobot", "down", "--run-dir", str(run_dir)]
    os.execv(sys.executable, down)  # the program's imports are paid only now, not while it waits


def main(argv: list[str]) -> int:
    if len(argv) != 4 or argv[0] != "deadman":
        print("usage: python -m curiobot.commands.supervisor deadman UP_PID SUPERVISORD_PID RUN_DIR", file=sys.stderr)
        return 2
    run_dir = Path(argv[3])
    logging.basicConfig(
        filename=run_dir / "logs" / "deadman.log", level=logging.INFO, format="%(asctime)s deadman %(message)s"
    )
    return deadman(int(argv[1]), int(argv[2]), run_dir)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
