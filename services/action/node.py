"""The action node: the generic loop, plus the region table from the motivation node.

On start it asks for the whole region table (a late joiner knows no region yet), and
again whenever its mirror meets a region id it cannot place: after a motivation
restart the ids may not match its own.
"""

from __future__ import annotations

import logging
import time

from curiobot.services.action.core import ActionCore
from curiobot.shared import messages as m
from curiobot.shared.bus import Bus
from curiobot.shared.node import Clock, Node, Service

log = logging.getLogger("curiobot.action")


def action_node(service: Service, bus: Bus, clock: Clock = time.monotonic, ask: bool = True) -> Node:
    """``ask``: load the table on start (not when the journal's replay restores the mirror)."""
    node = Node(service.name, bus, service, clock=clock)
    core: ActionCore = service.core
    if ask:
        load_regions(core, bus)

    def reload_if_stale(msg: m.Learning) -> None:
        # after a motivation restart its region ids may not match the mirror's
        if core.mirror.stale:
            load_regions(core, bus)

    bus.subscribe(m.Learning, reload_if_stale)
    return node


def load_regions(core: ActionCore, bus: Bus) -> bool:
    """Replace the mirror with the motivation node's table; whether one answered."""
    for table in bus.query(m.RegionTable, timeout=1.0):
        log.info("action: loaded %d regions from the motivation node", len(table.regions))
        bus.inject(table)  # to the core's own input (journalled like one)
        return True
    return False
