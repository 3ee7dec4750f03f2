"""The recorder's node: subscribe to everything, write the run's recording.

Each start of the recorder writes a new segment ``recording.part<N>.rrd``; ``curiobot up``
merges the segments into ``recording.rrd`` when the run ends (``finalise``). In a process
set the recorder journals what it receives, and a restarted one replays its journal into
a fresh segment (its predecessor's go), so the recording holds every step it received
exactly once.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from curiobot.services.recorder.recorder import Recorder
from curiobot.shared.bus import Bus
from curiobot.shared.config import RunConfig
from curiobot.shared.node import Node


def recorder_node(
    cfg: RunConfig,
    bus: Bus,
    run_dir: Path | None,
    live_port: int | None = None,
    fresh: bool = False,
    acks: bool = False,
) -> Node:
    """``live_port``: serve the stream live on 127.0.0.1 as well (``curiobot up --view``).
    ``fresh``: the journal's replay will record everything again, so earlier segments go
    (each step is in the recording exactly once). ``acks``: publish ``recorded(t)`` for the
    lock-step world (``Recorder.attach``)."""
    run_dir = run_dir or Path("runs") / "manual"
    if fresh:
        for old in run_dir.glob("recording.part*.rrd"):
            old.unlink()
    part = len(list(run_dir.glob("recording.part*.rrd")))
    recorder = Recorder(cfg, run_dir / f"recording.part{part}.rrd", live_port)
    node = Node("recorder", bus)
    recorder.attach(bus, acks=acks)
    node.on_exit.append(recorder.close)
    return node


class MergeFailed(Exception):
    """The segments could not be merged (e.g. a full disk); the message says what is kept."""


def finalise(run_dir: Path) -> Path | None:
    """Merge the segments into ``recording.rrd`` with the rerun CLI (also repairs a killed
    recorder's segment, which lacks its footer). Returns the recording, or None."""
    parts = sorted(run_dir.glob("recording.part*.rrd"), key=lambda p: int(p.stem.split("part")[1]))
    if not parts:
        return None
    out = run_dir / "recording.rrd"
    rerun = Path(sys.executable).parent / "rerun"
    tmp = run_dir / "recording.merging.rrd"
    done = subprocess.run(
        [str(rerun), "rrd", "merge", *map(str, parts), "-o", str(tmp)], capture_output=True, text=True
    )
    if done.returncode != 0:
        tmp.unlink(missing_ok=True)
        said = [line for line in done.stderr.strip().splitlines() if line.startswith("Error")] or ["(no reason given)"]
        kept = ", ".join(p.name for p in parts)
        raise MergeFailed(f"rerun rrd merge: {said[-1]}; the recording's segments are kept ({kept})")
    tmp.replace(out)
    for p in parts:
        p.unlink()
    return out
