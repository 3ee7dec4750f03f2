"""The recorder's node: subscribe to everything, write the run's recording.

Each start of the recorder writes a new segment ``recording.part<N>.rrd`` (a
restarted recorder must not overwrite what its predecessor wrote); ``curiobot up``
merges the segments into ``recording.rrd`` when the run ends (``finalise``).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from services.recorder.recorder import Recorder
from shared.bus import Bus
from shared.config import RunConfig
from shared.node import Node


def recorder_node(cfg: RunConfig, bus: Bus, run_dir: Path | None, live_port: int | None = None) -> Node:
    """``live_port``: serve the stream live on 127.0.0.1 as well (``curiobot up --view``)."""
    run_dir = run_dir or Path("runs") / "manual"
    part = len(list(run_dir.glob("recording.part*.rrd")))
    recorder = Recorder(cfg, run_dir / f"recording.part{part}.rrd", live_port)
    node = Node("recorder", bus)
    recorder.attach(bus)
    node.on_exit.append(recorder.close)
    return node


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
        raise RuntimeError(f"rerun rrd merge failed: {done.stderr.strip()[-500:]}")
    tmp.replace(out)
    for p in parts:
        p.unlink()
    return out
