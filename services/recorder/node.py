"""The recorder's node: subscribe to everything, write the run's recording.

Each start of the recorder writes a new segment ``recording.part<N>.rrd``; ``curiobot up``
merges the segments into ``recording.rrd`` when the run ends (``finalise``). In a process
set the recorder journals what it receives as it arrives, and a restarted one replays its
journal into a new segment, so the recording holds every step it received exactly once.

So that the journal (~1 KB a step) and a restart's replay stay short, the recorder
checkpoints every few seconds: it sends everything it buffered, waits until its segment
is written (``rec.flush``), and saves its own state with the segment's length
(``curiobot.shared.checkpoint``); the journal then starts a new generation that keeps only
the records still waiting in its inbox. A restarted recorder cuts its last checkpoint's
segment back to that length (what came after is in the journal), drops later segments,
restores its state and replays the journal into the next segment (if an earlier start in
the run directory ended and merged its segments, the merged recording is taken back as the
checkpoint's segment: it holds what the exit checkpoint did). Without a usable
checkpoint it replays the whole journal: into a fresh recording when the journal is the
first generation (earlier segments go), else after the segments it has (a warning: steps
since the last checkpoint may then be recorded twice).
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from curiobot.services.recorder.recorder import Recorder
from curiobot.shared import checkpoint
from curiobot.shared.bus import Bus
from curiobot.shared.config import RunConfig
from curiobot.shared.journal import Journal
from curiobot.shared.node import Node

log = logging.getLogger("curiobot.recorder")
CHECKPOINT_EVERY = 2.0
"""seconds between the recorder's checkpoints (in a set that journals)."""
QUIET_FOOTER = "warn,re_log_encoding::rrd::file_sink=error"
"""Rerun's log filter in the recorder's process, unless RUST_LOG says otherwise."""
SEND_EVERY = 0.5
"""seconds at most between sends of what the recorder buffered: in real time a step takes
0.5 s, so 25 buffered steps would keep a live viewer 12 s behind."""


def segments(run_dir: Path) -> list[Path]:
    """The recording's segments in order (``recording.part<N>.rrd``)."""
    return sorted(run_dir.glob("recording.part*.rrd"), key=lambda p: int(p.stem.split("part")[1]))


def _number(segment: Path) -> int:
    return int(segment.stem.split("part")[1])


def recorder_node(
    cfg: RunConfig,
    bus: Bus,
    run_dir: Path | None,
    live_port: int | None = None,
    fresh: bool = False,
    acks: frozenset[type] | None = None,
) -> Node:
    """``live_port``: serve the stream live on 127.0.0.1 as well (``curiobot up --view``).
    ``fresh``: a restart, whose journal will be replayed (see the module docstring).
    ``acks``: the messages of a step, once all are in publish ``recorded(t)`` for the lock-step
    world (``Recorder.attach``; the registry's ``step_messages``)."""
    run_dir = run_dir or Path("runs") / "manual"
    journal: Journal | None = getattr(bus, "journal", None)
    path = run_dir / "recorder.ckpt"
    saved = _resume_segments(run_dir, path, journal, bus) if fresh else None
    parts = segments(run_dir)
    part = _number(parts[-1]) + 1 if parts else 0
    # a segment goes without Rerun's footer (its index stays in memory until the file closes),
    # and Rerun's warning of that once a segment would only worry: finalise writes the footer
    os.environ.setdefault("RUST_LOG", QUIET_FOOTER)
    recorder = Recorder(cfg, run_dir / f"recording.part{part}.rrd", live_port, footer=False)
    if saved is not None:
        recorder.restore_state(saved["state"])
    node = Node("recorder", bus)
    recorder.attach(bus, acks=acks)
    node.every(SEND_EVERY, recorder.send_pending)
    if journal is not None:
        _checkpoint_every(recorder, path, journal, bus, node)
    node.on_exit.append(recorder.close)
    return node


def _resume_segments(run_dir: Path, path: Path, journal: Journal | None, bus: Bus) -> dict[str, Any] | None:
    """Make the segments what the restart's replay continues: the checkpoint's segment cut
    back to its length and later ones gone (returns the checkpoint), or, without one, none
    when the journal holds the whole run."""
    saved = None
    merged = run_dir / "recording.rrd"
    if journal is not None and path.exists():
        try:
            saved = checkpoint.read(path, Recorder)
            segment = run_dir / f"recording.part{int(saved['segment'])}.rrd"
            length = int(saved["segment_bytes"])
            if segment.exists():
                if segment.stat().st_size < length:
                    raise checkpoint.CheckpointError(f"{segment.name} is shorter than the checkpoint's {length} bytes")
                cut = f"{segment.name} cut back to {length} bytes"
            elif merged.exists():  # an earlier start's end merged its segments, the checkpoint's among them
                cut = f"{merged.name} taken back as {segment.name}"
            else:
                raise checkpoint.CheckpointError(f"neither {segment.name} nor {merged.name} is there")
            newest = checkpoint.resume_position(saved, journal, bus)
        except checkpoint.CheckpointError as exc:
            log.warning("recorder: checkpoint refused, replaying the journal alone: %s", exc)
            saved = None
    if saved is not None:
        for later in segments(run_dir):
            if _number(later) > int(saved["segment"]):
                later.unlink()
        if segment.exists():
            os.truncate(segment, length)  # what came after is in the journal
        else:  # the merged recording holds exactly what the last checkpoint did (taken at the end)
            merged.replace(segment)
        log.info(
            "recorder: resumed from %s (journal generation %d, %d records to replay, %s, newest step %d)",
            path,
            journal.generation if journal else 0,
            journal.count - journal.skip if journal else 0,
            cut,
            newest,
        )
        return saved
    if journal is None or journal.generation == 0:
        for old in segments(run_dir):  # the journal's replay records everything again
            old.unlink()
    else:
        log.warning(
            "recorder: no usable checkpoint for journal generation %d: the segments are kept and the journal "
            "replayed after them (steps since the last checkpoint may be recorded twice)",
            journal.generation,
        )
    return None


def _checkpoint_every(recorder: Recorder, path: Path, journal: Journal, bus: Bus, node: Node) -> None:
    """Checkpoint the recorder every ``CHECKPOINT_EVERY`` seconds when it has handled
    something since, and before it closes."""
    last = [getattr(bus, "handled_upto", 0)]

    def save() -> None:
        upto = getattr(bus, "handled_upto", 0)
        if upto == last[0] or recorder.closed:
            return
        try:
            length = recorder.sync()
        except RuntimeError as exc:  # not written in time (a slow disk): try again next period
            log.warning("recorder: checkpoint put off, the recording was not written in time: %s", exc)
            return
        last[0] = upto
        checkpoint.save(recorder, path, journal, bus, segment=_number(recorder.path), segment_bytes=length)

    node.every(CHECKPOINT_EVERY, save)
    node.on_exit.append(save)


class MergeFailed(Exception):
    """The segments could not be merged (e.g. a full disk); the message says what is kept."""


def finalise(run_dir: Path) -> Path | None:
    """Merge the segments into ``recording.rrd`` with the rerun CLI, compacted (``rerun rrd
    optimize``: what the recorder sent a flush at a time, often a row a chunk in real time,
    becomes a few chunks per entity, so a viewer loads the whole run at once) and with Rerun's
    footer, the index every segment goes without (the recorder's memory would grow by it);
    it also takes a killed recorder's segment, cut short. Returns the recording, or None."""
    parts = segments(run_dir)
    if not parts:
        return None
    out = run_dir / "recording.rrd"
    rerun = Path(sys.executable).parent / "rerun"
    tmp = run_dir / f"recording.merging-{os.getpid()}.rrd"  # its own: never two merges into one file
    done = subprocess.run(
        [str(rerun), "rrd", "optimize", *map(str, parts), "-o", str(tmp)], capture_output=True, text=True
    )
    if done.returncode != 0:
        tmp.unlink(missing_ok=True)
        said = [line for line in done.stderr.strip().splitlines() if line.startswith("Error")] or ["(no reason given)"]
        kept = ", ".join(p.name for p in parts)
        raise MergeFailed(f"rerun rrd optimize: {said[-1]}; the recording's segments are kept ({kept})")
    tmp.replace(out)
    for p in parts:
        p.unlink()
    return out
