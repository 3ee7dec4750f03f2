"""What /proc says about a running set's processes: which they are (``process_tree``), the
CPU each has spent (``cpu_by_process``) and the memory it holds (``resident_mb``). Linux
only: elsewhere the tree is empty. Only their own /proc files are read, so sampling a
running set costs it little."""

from __future__ import annotations

import os
from pathlib import Path


def process_tree(root: int) -> dict[int, str]:
    """``root`` and every process below it, by pid, named: a service by its name (the
    router too), supervisord, ``up`` for the rest (the progress line's watcher). From
    /proc, so Linux only; {} elsewhere."""
    proc = Path("/proc")
    if not (proc / "self" / "stat").exists():
        return {}
    parents, names = {}, {}
    for entry in proc.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            argv = (entry / "cmdline").read_bytes().decode(errors="replace").split("\0")
        except OSError:  # gone meanwhile
            continue
        pid = int(entry.name)
        parents[pid] = int(stat[1])
        if "service" in argv and argv.index("service") + 1 < len(argv):
            names[pid] = argv[argv.index("service") + 1]
        else:
            names[pid] = "supervisord" if any("supervisord" in arg for arg in argv) else "up"
    tree = {}
    for pid in names:
        at = pid
        while at not in (root, 0, 1) and at in parents:
            at = parents[at]
        if at == root:
            tree[pid] = names[pid]
    return tree


def cpu_by_process(tree: dict[int, str]) -> dict[str, float]:
    """CPU seconds (user + system, all threads) of the processes of a ``process_tree``, by
    name; one that has gone counts no more. Only their own /proc files are read, so
    sampling a running set costs it little."""
    tick = os.sysconf("SC_CLK_TCK")
    out: dict[str, float] = {}
    for pid, name in tree.items():
        try:
            stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[name] = out.get(name, 0.0) + (int(stat[11]) + int(stat[12])) / tick
    return out


def resident_mb(pid: int) -> float | None:
    """A process's resident memory in MB (``VmRSS``), or None once it has gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None
