"""Ports and who holds them: a free port, whether one is free, and the guard that notices
another process taking a set's port while it runs (``up``)."""

from __future__ import annotations

import itertools
import os
import socket
from pathlib import Path
from typing import Any

LISTEN_SPAN = 8000
"""ports below the kernel's ephemeral range that ``free_port`` chooses among."""
_drawn = itertools.count()


def _ephemeral_low() -> int:
    """The first port of the kernel's range for outgoing connections (Linux; 32768 elsewhere)."""
    try:
        return int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return 32768


def free_port() -> int:
    """A port on 127.0.0.1 that nothing listens on, for a listener started later. It lies below
    the kernel's ephemeral range: a port the kernel handed out (``bind(0)``) may meanwhile
    become the source port of some session's outgoing connection, and the listener then
    fails with "address in use" (the peer ring of ``bench zenoh`` did). Successive calls in a
    process give different ports, so several listeners can be chosen before any binds."""
    low = _ephemeral_low() - LISTEN_SPAN
    if low < 1024:  # no room below the ephemeral range: let the kernel choose
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            return int(s.getsockname()[1])
    start = os.getpid() * 7919
    for _ in range(LISTEN_SPAN):
        port = low + (start + next(_drawn)) % LISTEN_SPAN
        if port_free(port):
            return port
    raise OSError(f"no free port in {low}..{low + LISTEN_SPAN - 1}")


def port_free(port: int) -> bool:
    """Whether nothing listens on 127.0.0.1:port (a second set there would join the first's bus)."""
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


HELD_FOR = 2.0
"""seconds another process may hold the router's port, the router not listening, before
``up`` stops the set (a router restarting listens again well within them)."""


def listeners(port: int) -> set[int]:
    """The pids of the processes listening on TCP ``port`` (any address), from /proc
    (Linux; an empty set elsewhere or for what this user may not see)."""
    inodes = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            cols = row.split()
            if len(cols) > 9 and cols[3] == "0A" and int(cols[1].rsplit(":", 1)[1], 16) == port:
                inodes.add(f"socket:[{cols[9]}]")
    pids: set[int] = set()
    if not inodes:
        return pids
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            if any(os.readlink(fd) in inodes for fd in (proc / "fd").iterdir()):
                pids.add(int(proc.name))
        except OSError:  # gone meanwhile, or not ours to read
            continue
    return pids


class PortGuard:
    """Who holds the router's port: once the router has died, any local process may take the
    port before the router is back (milliseconds are enough), and the real router can then
    never listen again. ``check`` says so, in one line, once that has lasted ``HELD_FOR``.
    It looks only while the router it last saw listening is not the one running."""

    def __init__(self, port: int) -> None:
        self.port = port
        self._listening = 0
        """the router's pid last seen listening on the port (0: none yet)."""
        self._since: float | None = None

    def check(self, router: dict[str, Any] | None, now: float) -> str | None:
        pid = int(router["pid"]) if router and router.get("statename") == "RUNNING" else 0
        if pid and pid == self._listening:
            return None
        holders = listeners(self.port) - {os.getpid()}
        if not holders or pid in holders:
            self._listening = pid if pid in holders else self._listening
            self._since = None
            return None
        self._since = self._since if self._since is not None else now
        if now - self._since < HELD_FOR:
            return None
        who = ", ".join(f"pid {p} ({command_of(p)})" for p in sorted(holders))
        return (
            f"the router's port 127.0.0.1:{self.port} is held by another process, {who}, and the router cannot listen"
        )


def command_of(pid: int) -> str:
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return "?"
    return " ".join(a.decode(errors="replace") for a in argv if a)[:80] or "?"
