"""Checkpoints that keep a service's journal short: the whole core, then a new journal generation.

A journalled service (``curiobot.shared.journal``) comes back from kill -9 by replaying
every input it has handled, so its journal, and a restart's replay, grow with the run:
~3 KB a step across the set, gigabytes in an hour of lock-step. A service whose core is
plain Python state (fusion, the reward hub, action, the scripted tutor) is therefore
snapshotted whole every few seconds between deliveries: the core's attributes, pickled,
with the journal generation and how many of its records the snapshot holds, written
beside the journal by rename. The journal then starts a new generation, so it holds only
what came since. A restart restores the core and replays only those records: the
service is in the state of a never-killed one (a kill between the snapshot and the new
generation leaves the old generation, whose records the snapshot says to skip).

The file is the service's own, written and read only by it in its run directory (pickle
runs code on loading: a run directory is as trusted as the program). A file of another
core, or of a core whose attributes have changed since (another version), is refused
with a warning, and the service rebuilds what its journal still holds.
"""

from __future__ import annotations

import logging
import pickle
from pathlib import Path
from typing import Any

from .files import replace_atomically
from .journal import Journal
from .node import Node

log = logging.getLogger("curiobot.checkpoint")
MAGIC = b"curiobot core checkpoint 1\n"


class CheckpointError(Exception):
    """A checkpoint that cannot be restored (the message says why)."""


def _kind(core: Any) -> str:
    return f"{type(core).__module__}.{type(core).__qualname__}"


def position(journal: Journal | None, bus: object = None) -> dict[str, int]:
    """What a checkpoint records beside a core: the journal generation and how many of its
    records the core has handled, and the bus's newest step (its step window's anchor)."""
    out = {"newest": getattr(bus, "newest", -1)}
    if journal is not None:
        out |= {"journal_generation": journal.generation, "journal_records": journal.count}
    return out


def resume_position(saved: dict[str, Any], journal: Journal | None, bus: object = None) -> int:
    """The other half: tell ``journal`` which of its records the checkpoint holds (the same
    generation: killed before the new one began) and restore the bus's step window, so it
    holds from the first message on; returns the newest step. CheckpointError, before
    anything changes, if the checkpoint belongs to neither this generation nor the last."""
    if journal is not None and "journal_generation" in saved:
        generation, records = int(saved["journal_generation"]), int(saved["journal_records"])
        if generation not in (journal.generation, journal.generation - 1):
            raise CheckpointError(
                f"the checkpoint holds journal generation {generation}, the journal is at {journal.generation}"
            )
        journal.skip = records if generation == journal.generation else 0
    newest = int(saved.get("newest", -1))
    if hasattr(bus, "resume_clock"):  # ZenohBus
        bus.resume_clock(newest)
    return newest


def save(core: Any, path: Path, journal: Journal, bus: object = None) -> None:
    """Snapshot ``core`` with its ``position``, then start a new journal generation (a full
    disk keeps the last good checkpoint and its journal)."""
    saved = {"core": _kind(core), "state": vars(core), **position(journal, bus)}
    data = MAGIC + pickle.dumps(saved, protocol=pickle.HIGHEST_PROTOCOL)
    replace_atomically(path, lambda tmp: tmp.write_bytes(data))
    journal.reset(journal.generation + 1)


def load(core: Any, path: Path, journal: Journal, bus: object = None) -> int:
    """Restore ``core`` from ``path`` and its position (``resume_position``); returns the
    newest step. CheckpointError if the file is not this core's."""
    data = path.read_bytes()
    if not data.startswith(MAGIC):
        raise CheckpointError(f"{path} is not a curiobot core checkpoint")
    try:
        saved = pickle.loads(data[len(MAGIC) :])
        kind, state = saved["core"], saved["state"]
    except Exception as exc:  # whatever a damaged pickle raises
        raise CheckpointError(f"{path} cannot be read: {exc}") from exc
    if kind != _kind(core):
        raise CheckpointError(f"{path} holds a {kind}, not a {_kind(core)}")
    if set(state) != set(vars(core)):
        raise CheckpointError(f"{path} was written by another version of {kind} (its attributes differ)")
    newest = resume_position(saved, journal, bus)
    vars(core).update(state)
    return newest


def resume_and_checkpoint(name: str, core: Any, node: Node, path: Path, journal: Journal, every: float = 2.0) -> None:
    """Resume ``core`` from ``path`` if it exists, then checkpoint it every ``every`` seconds
    (when it has handled something since) and at exit."""
    bus = node.bus
    if path.exists():
        try:
            newest = load(core, path, journal, bus)
            log.info(
                "%s: resumed from %s (journal generation %d, %d records to replay, newest step %d)",
                name,
                path,
                journal.generation,
                journal.count - journal.skip,
                newest,
            )
        except CheckpointError as exc:
            log.warning("%s: checkpoint refused, rebuilding from the journal alone: %s", name, exc)

    def checkpoint() -> None:
        if journal.count > journal.skip:  # something handled since the last checkpoint
            save(core, path, journal, bus)

    node.every(every, checkpoint)
    node.on_exit.append(checkpoint)
