"""``curiobot tutor auto`` / ``curiobot service tutor``: the scripted tutor as a node."""

from __future__ import annotations

from shared.bus import ZenohBus
from shared.config import RunConfig
from shared.node import Node
from shared.wiring import build


def scripted_tutor_node(cfg: RunConfig, bus: ZenohBus) -> Node:
    return Node("tutor", bus, build("tutor", cfg))
