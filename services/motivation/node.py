"""The motivation node: the generic loop, plus checkpoints of the learner.

The learner is saved into the run directory every ``every`` seconds (when it has
learned something since) and at exit; a restarted node resumes from that file. An
unusable file is logged and the learner starts afresh.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from curiobot.services.motivation.core import MotivationCore
from curiobot.services.motivation.learner import Learner, LearnerFileError
from curiobot.shared.bus import Bus
from curiobot.shared.files import replace_atomically
from curiobot.shared.node import Clock, Node, Service

log = logging.getLogger("curiobot.motivation")


def motivation_node(
    service: Service,
    bus: Bus,
    run_dir: Path | None,
    every: float = 2.0,
    clock: Clock = time.monotonic,
    resume_file: bool = True,
) -> Node:
    """``resume_file``: resume from the learner file (not when the journal's replay restores
    the whole core, exemplars since the last file included)."""
    node = Node(service.name, bus, service, clock=clock)
    if run_dir is not None:
        resume_and_checkpoint(service.core, node, run_dir / "motivation.npz", every, resume_file)
    return node


def resume_and_checkpoint(core: MotivationCore, node: Node, path: Path, every: float, resume: bool = True) -> None:
    if resume and path.exists():
        try:
            core.learner = Learner.load(path)
            log.info("motivation: resumed from %s (%d exemplars)", path, core.learner.exemplar_count)
        except LearnerFileError as exc:
            log.warning("motivation: checkpoint unusable, starting afresh: %s", exc)

    saved = {"steps": core.learner.steps}

    def checkpoint() -> None:
        if core.learner.steps != saved["steps"]:
            saved["steps"] = core.learner.steps
            replace_atomically(path, core.learner.save)  # a full disk keeps the last good checkpoint

    node.every(every, checkpoint)
    node.on_exit.append(checkpoint)
