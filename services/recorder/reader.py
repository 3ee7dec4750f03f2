"""Reading a curiobot .rrd offline (no running system): ``rerun.chunk.RrdReader``.

``load(path)`` gathers, per entity, the (step, value) rows the recorder wrote, and
``summarise`` turns them into the figures ``curiobot report`` prints.
"""

from __future__ import annotations

import re
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from curiobot.services.recorder import entities as E
from curiobot.shared.lazy import require

_COMPONENTS = ("scalars", "positions", "text", "strips")


class RecordingError(ValueError):
    """The file is missing or not a readable Rerun recording."""


@dataclass
class Recording:
    path: Path
    scalars: dict[str, list[tuple[int, list[float]]]] = field(default_factory=lambda: defaultdict(list))
    points: dict[str, list[tuple[int, list[list[float]]]]] = field(default_factory=lambda: defaultdict(list))
    texts: list[tuple[int, str]] = field(default_factory=list)
    strips: dict[str, list[list[list[float]]]] = field(default_factory=dict)
    entities: set[str] = field(default_factory=set)

    def series(self, entity: str, index: int = 0) -> tuple[list[int], list[float]]:
        rows = sorted(self.scalars.get(entity, []))
        return [t for t, _ in rows], [v[index] for _, v in rows]


def load(path: str | Path) -> Recording:
    require("rerun")  # curiobot[viz]
    from rerun.chunk import RrdReader  # heavy (~0.3 s): only reading a recording needs rerun

    path = Path(path)
    if not path.exists():
        raise RecordingError(f"{path}: no such file")
    try:
        reader = RrdReader(path)
        chunks = list(reader.stream())
    except Exception as exc:  # the reader raises several kinds on a foreign or damaged file
        raise RecordingError(f"{path}: not a readable Rerun recording ({exc})") from None
    rec = Recording(path)
    for chunk in chunks:
        entity = str(chunk.entity_path).lstrip("/")
        rec.entities.add(entity)
        batch = chunk.to_record_batch()
        wanted = [n for n in batch.schema.names if n == "step" or n.split(":")[-1] in _COMPONENTS]
        cols = {name: batch.column(name).to_pylist() for name in wanted}
        steps = cols.get("step")
        for name, values in cols.items():
            if name.endswith("Scalars:scalars") and steps is not None:
                rec.scalars[entity] += [(t, v) for t, v in zip(steps, values) if v is not None]
            elif name.endswith("Points2D:positions") and steps is not None:
                rec.points[entity] += [(t, v) for t, v in zip(steps, values) if v is not None]
            elif name.endswith("TextLog:text") and steps is not None:
                rec.texts += [(t, v[0] if isinstance(v, list) else v) for t, v in zip(steps, values) if v]
            elif name.endswith("LineStrips2D:strips") and values:
                last = [v for v in values if v]
                if last:
                    rec.strips[entity] = last[-1]
    rec.texts.sort()
    return rec


def splits_at(rec: Recording) -> list[int]:
    """The steps at which a region split."""
    return [t for t, text in rec.texts if text.startswith(E.SPLIT_PREFIX)]


def summarise(rec: Recording) -> dict:
    """What ``curiobot report`` prints. ``leaf_regions``: regions at the end (the tree's leaves,
    as ``curiobot run`` counts them); ``regions_with_history``: every region that learnt at some
    time, split parents included; ``cells_with_history``: the same per (region, motor bin)."""
    robot = sorted(rec.points.get(E.ROBOT, []))
    steps = robot[-1][0] if robot else 0
    goal_steps = [int(m.group(1)) for _, text in rec.texts if (m := re.search(r"goal reached at step (\d+)", text))]
    splits = [text for _, text in rec.texts if text.startswith(E.SPLIT_PREFIX)]
    counts = rec.scalars.get(E.REGION_COUNT, [])
    rewards = {}
    for entity, rows in rec.scalars.items():
        if entity.startswith(E.REWARD_EVENTS + "/"):
            kind = entity.rsplit("/", 1)[1]
            rewards[kind] = {"events": len(rows), "total": round(sum(v[0] for _, v in rows), 6)}
    cells = {tuple(e[len(E.LP) + 1 :].split("/")) for e in rec.scalars if e.startswith(E.LP + "/")}
    regions_logged = {c[0] for c in cells}
    sent = [text for _, text in rec.texts if text.startswith("tutor ")]
    credited = len(rec.scalars.get(E.TUTOR_CREDITED, []))
    refused = sum(text.startswith(E.REFUSED_PREFIX) for _, text in rec.texts)
    return {
        "recording": str(rec.path),
        "steps": steps,
        "goal_reached": bool(goal_steps),
        "goal_step": goal_steps[0] if goal_steps else None,
        "collisions": len(rec.scalars.get(E.COLLISION, [])),
        "grips": rewards.get("grip", {}).get("events", 0),
        "leaf_regions": int(max(v[0] for _, v in counts)) if counts else 1,
        "splits": len(splits),
        "regions_with_history": len(regions_logged),
        "cells_with_history": len(cells),
        "rewards": rewards,
        "tutor_rewards_sent": len(sent),
        "tutor_rewards_received": credited + refused,
        "tutor_rewards_credited": credited,
        "tutor_rewards_refused": refused,
        "entities": len(rec.entities),
    }
