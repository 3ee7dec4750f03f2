"""The motivation node: the generic loop, plus checkpoints of the learner.

The core is saved into the run directory every ``every`` seconds (when it has learned
something since) and at exit; a restarted node resumes from that file and replays only
the journal's records since it. An unusable file is logged and the learner starts afresh.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from curiobot.services.motivation.core import MotivationCore
from curiobot.services.motivation.learner import Learner, LearnerFileError
from curiobot.shared.bus import Bus
from curiobot.shared.checkpoint import CheckpointError, new_generation, position, resume_position
from curiobot.shared.files import replace_atomically
from curiobot.shared.journal import Journal
from curiobot.shared.node import Clock, Node, Service

log = logging.getLogger("curiobot.motivation")


def motivation_node(
    service: Service,
    bus: Bus,
    run_dir: Path | None,
    every: float = 2.0,
    clock: Clock = time.monotonic,
) -> Node:
    """The generic node, checkpointing into ``run_dir/motivation.npz`` and resuming from it."""
    node = Node(service.name, bus, service, clock=clock)
    if run_dir is not None:
        resume_and_checkpoint(service.core, node, run_dir / "motivation.npz", every, getattr(bus, "journal", None))
    return node


def resume_and_checkpoint(
    core: MotivationCore, node: Node, path: Path, every: float, journal: Journal | None = None
) -> None:
    """Resume from the checkpoint, then checkpoint every ``every`` seconds and at exit. With
    the bus's ``journal``: a checkpoint is the whole core (learner and the step being
    joined), records which journal generation and how many of its records it holds, and
    then starts a new generation, so the journal keeps only what came since and a restart
    replays only that (a kill between the two leaves the old generation, whose records
    the checkpoint says to skip)."""
    if path.exists():
        try:
            learner, meta = Learner.load(path), Learner.read_meta(path)
            newest = resume_position(meta, journal, node.bus)
            if "core" in meta:
                core.restore(meta["core"])
            core.learner = learner
            log.info(
                "motivation: resumed from %s (%d exemplars; journal generation %d, %d records to replay,"
                " newest step %d)",
                path,
                core.learner.exemplar_count,
                journal.generation if journal else 0,
                (journal.count - journal.skip) if journal else 0,
                newest,
            )
        except (LearnerFileError, CheckpointError) as exc:
            log.warning("motivation: checkpoint unusable, starting afresh: %s", exc)

    saved = {"steps": core.learner.steps}

    def checkpoint() -> None:
        if core.learner.steps == saved["steps"]:
            return
        saved["steps"] = core.learner.steps
        meta: dict[str, object] = {"core": core.snapshot(), **position(journal, node.bus)}
        # a full disk keeps the last good checkpoint (and the journal it needs)
        replace_atomically(path, lambda tmp: core.learner.save(tmp, meta))
        if journal is not None:
            new_generation(journal, meta)

    node.every(every, checkpoint)
    node.on_exit.append(checkpoint)
