"""The service list: which core each service runs and which messages reach which method.

The same wiring binds the cores to a LocalBus (one process: ``curiobot run``,
experiments, tests) and, one service per process, to a ZenohBus (``curiobot up``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from services.action.conditions import condition
from services.action.core import ActionCore
from services.fusion.core import FusionConfig, FusionCore
from services.motivation.core import MotivationCore
from services.rewards.core import RewardsCore
from services.tutor.scripted import ScriptedTutor
from services.world.core import WorldCore
from shared import messages as m
from shared.bus import Bus
from shared.config import RunConfig
from shared.seeding import service_seeds

LOOP = ("world", "fusion", "motivation", "rewards", "action")
"""the services of the learning loop, in data-flow order."""


@dataclass
class Service:
    name: str
    core: Any
    inputs: dict[type, Callable[[Any], list]]
    answers: dict[type, Callable[[], object]] = field(default_factory=dict)


def services_for(cfg: RunConfig) -> tuple[str, ...]:
    """The loop, plus the scripted tutor in the interactive condition."""
    return LOOP + (("tutor",) if cfg.condition == "interactive" else ())


def build(name: str, cfg: RunConfig) -> Service:
    seeds = service_seeds(cfg.seed)
    if name == "world":
        core = WorldCore(cfg.world, cfg.scenario, seeds["world"])
        return Service(name, core, {m.Motor: core.on_motor})
    if name == "fusion":
        core = FusionCore(FusionConfig(cfg.world, cfg.scenario.goal_event))
        return Service(name, core, {m.Raw: core.on_raw})
    if name == "motivation":
        core = MotivationCore(cfg.motivation, cfg.world, cfg.seed)
        return Service(name, core, {m.Percept: core.on_percept, m.Motor: core.on_motor},
                       answers={m.RegionTable: core.region_table})
    if name == "rewards":
        core = RewardsCore(cfg.rewards)
        return Service(name, core, {m.Percept: core.on_percept, m.Learning: core.on_learning,
                                    m.TutorReward: core.on_tutor})
    if name == "action":
        core = ActionCore(cfg.action, cfg.world, cfg.scenario, condition(cfg.condition, cfg.rewards), seeds["action"])
        return Service(name, core, {m.Percept: core.on_percept, m.Learning: core.on_learning,
                                    m.Rewards: core.on_rewards, m.RegionTable: core.on_regions})
    if name == "tutor":
        core = ScriptedTutor(cfg.tutor, seeds["tutor"])
        return Service(name, core, {m.Raw: core.on_raw})
    raise ValueError(f"unknown service {name!r}")


def bind(bus: Bus, service: Service, skip: tuple[type, ...] = ()) -> None:
    """Subscribe each input to its method and publish whatever the method returns."""
    for cls, method in service.inputs.items():
        if cls in skip:
            continue

        def handle(msg: Any, method: Callable = method) -> None:
            for out in method(msg):
                bus.publish(out)

        bus.subscribe(cls, handle)
