"""The recorder's node: subscribe to everything, write ``<run-dir>/recording.rrd``."""

from __future__ import annotations

from pathlib import Path

from shared.bus import ZenohBus
from shared.config import RunConfig
from shared.node import Node
from services.recorder.recorder import Recorder


def recorder_node(cfg: RunConfig, bus: ZenohBus, run_dir: Path | None) -> Node:
    run_dir = run_dir or Path("runs") / "manual"
    recorder = Recorder(cfg, run_dir / "recording.rrd")
    node = Node("recorder", bus)
    recorder.attach(bus)
    node.on_exit.append(recorder.close)
    return node
