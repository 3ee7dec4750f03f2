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

A core with parts that are not state (the recorder's open recording) says what its state is
(``checkpoint_state`` / ``restore_state``, its names in ``STATE``), and a service journalling
on arrival keeps, in its new generation, the records still waiting in its inbox
(``position`` counts only those it has handled).

The file is the service's own, written and read only by it in its run directory (pickle
runs code on loading: a run directory is as trusted as the program). A file of another
core, or of a core whose attributes have changed since (another version), is refused
with a warning, and the service rebuilds what its journal still holds.
"""

from __future__ import annotations

import logging
import pickle
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .files import replace_atomically
from .journal import Journal
from .node import Node

if TYPE_CHECKING:
    from .bus import Bus

log = logging.getLogger("curiobot.checkpoint")
MAGIC = b"curiobot core checkpoint 1\n"


class CheckpointError(Exception):
    """A checkpoint that cannot be restored (the message says why)."""


def _kind(core: Any) -> str:
    cls = core if isinstance(core, type) else type(core)
    return f"{cls.__module__}.{cls.__qualname__}"


def position(journal: Journal | None, bus: Bus | None = None) -> dict[str, int]:
    """What a checkpoint records beside a core: the journal generation and how many of its
    records the core has handled (all of them, unless the bus journals on arrival: then
    those up to the last it delivered), and the bus's newest step (its step window's anchor)."""
    out = {"newest": bus.newest if bus is not None else -1}
    if journal is not None:
        upto = bus.handled_upto if bus is not None else None
        records = journal.count if upto is None else journal.handled(upto)
        out |= {"journal_generation": journal.generation, "journal_records": records}
    return out


def new_generation(journal: Journal, saved: dict[str, Any]) -> None:
    """After writing a checkpoint with ``position``: start the journal's next generation,
    keeping the records the checkpoint does not hold (a recorder's inbox backlog)."""
    journal.reset(journal.generation + 1, keep_after=int(saved["journal_records"]))


def resume_position(saved: dict[str, Any], journal: Journal | None, bus: Bus | None = None) -> int:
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
    if bus is not None:
        bus.resume_clock(newest)
    return newest


def _state(core: Any) -> dict[str, Any]:
    """What of ``core`` a checkpoint holds: its ``checkpoint_state()`` if it has one (a core
    with parts that are not state, such as the recorder's open recording), else its attributes."""
    method = getattr(core, "checkpoint_state", None)
    state: dict[str, Any] = method() if method is not None else vars(core)
    return state


def save(core: Any, path: Path, journal: Journal, bus: Bus | None = None, **extra: Any) -> None:
    """Snapshot ``core`` with its ``position`` (and ``extra``, read back by ``read``), then
    start a new journal generation (a full disk keeps the last good checkpoint and its journal)."""
    saved = {"core": _kind(core), "state": _state(core), **position(journal, bus), **extra}
    data = MAGIC + pickle.dumps(saved, protocol=pickle.HIGHEST_PROTOCOL)
    replace_atomically(path, lambda tmp: tmp.write_bytes(data))
    new_generation(journal, saved)


def read(path: Path, core: Any) -> dict[str, Any]:
    """The checkpoint at ``path``, checked to be ``core``'s (its kind and its state's names;
    ``core`` may be a class with ``STATE``, the names its ``checkpoint_state`` gives), not
    yet restored. CheckpointError if it is not."""
    data = path.read_bytes()
    if not data.startswith(MAGIC):
        raise CheckpointError(f"{path} is not a curiobot core checkpoint")
    try:
        saved = pickle.loads(data[len(MAGIC) :])
        kind, state = saved["core"], saved["state"]
    except Exception as exc:  # whatever a damaged pickle raises
        raise CheckpointError(f"{path} cannot be read: {exc}") from exc
    want = _kind(core)
    if kind != want:
        raise CheckpointError(f"{path} holds a {kind}, not a {want}")
    names = set(getattr(core, "STATE", ())) if isinstance(core, type) else set(_state(core))
    if set(state) != names:
        raise CheckpointError(f"{path} was written by another version of {kind} (its attributes differ)")
    return dict(saved)


def restore(core: Any, saved: dict[str, Any], journal: Journal, bus: Bus | None = None) -> int:
    """Put a checkpoint ``read`` back into ``core`` and its position (``resume_position``);
    returns the newest step."""
    newest = resume_position(saved, journal, bus)
    method = getattr(core, "restore_state", None)
    if method is not None:
        method(saved["state"])
    else:
        vars(core).update(saved["state"])
    return newest


def load(core: Any, path: Path, journal: Journal, bus: Bus | None = None) -> int:
    """Restore ``core`` from ``path`` and its position (``resume_position``); returns the
    newest step. CheckpointError if the file is not this core's."""
    return restore(core, read(path, core), journal, bus)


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
