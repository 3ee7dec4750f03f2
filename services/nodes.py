"""Nodes of the services that need no clock of their own: fusion, motivation, rewards, action.

Each is the generic node loop around its core. Two additions for restarts: the
motivation node checkpoints its learner into the run directory (every
``checkpoint_every`` seconds and at exit) and resumes from it; the action node asks for
the region table on start, and again whenever its mirror meets a region it cannot place.
"""

from __future__ import annotations

import logging
from pathlib import Path

from shared import messages as m
from shared.bus import ZenohBus
from shared.config import RunConfig
from shared.node import Node
from shared.wiring import build

log = logging.getLogger("curiobot.nodes")


def service_node(name: str, cfg: RunConfig, bus: ZenohBus, run_dir: Path | None, checkpoint_every: float = 2.0) -> Node:
    service = build(name, cfg)
    node = Node(name, bus, service)
    if name == "motivation" and run_dir is not None:
        _resume_and_checkpoint(service.core, node, run_dir / "motivation.npz", checkpoint_every)
    if name == "action":
        _load_regions(service.core, bus)
        # After a motivation restart its region ids may not match ours: reload the table.
        bus.subscribe(m.Learning, lambda msg: service.core.mirror.stale and _load_regions(service.core, bus))
    return node


def _load_regions(core, bus: ZenohBus) -> None:
    for table in bus.query(m.RegionTable, timeout=1.0):
        log.info("action: loaded %d regions from the motivation node", len(table.regions))
        core.on_regions(table)


def _resume_and_checkpoint(core, node: Node, path: Path, every: float) -> None:
    from services.motivation.learner import Learner, LearnerFileError

    if path.exists():
        try:
            core.learner = Learner.load(path)
            log.info("motivation: resumed from %s (%d exemplars)", path, core.learner.exemplar_count)
        except LearnerFileError as exc:
            log.warning("motivation: checkpoint unusable, starting afresh: %s", exc)

    saved = {"steps": core.learner.steps}

    def checkpoint() -> None:
        if core.learner.steps != saved["steps"]:
            saved["steps"] = core.learner.steps
            tmp = path.with_suffix(".tmp.npz")
            core.learner.save(tmp)
            tmp.replace(path)

    node.every(every, checkpoint)
    node.on_exit.append(checkpoint)
