"""THE service registry: one spec per service, in loop order.

Everything that needs to know which services exist reads ``SPECS``: ``curiobot
service NAME`` (which node to run), ``up``/``down``/``status`` (the process set, its
start order, who waits for whom), the in-process runner (which cores to bind),
seeding (each seeded service draws the next child of ``SeedSequence(seed).spawn``,
in this order — keep it, or every documented result changes) and the contract tests.
No other file lists the services or branches on a service's name.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from curiobot.services.action.conditions import condition
from curiobot.services.action.core import ActionCore
from curiobot.services.action.node import action_node
from curiobot.services.fusion.core import FusionCore
from curiobot.services.motivation.core import MotivationCore
from curiobot.services.motivation.node import motivation_node
from curiobot.services.motivation.progress import progress_for
from curiobot.services.recorder.node import recorder_node
from curiobot.services.rewards.core import RewardsCore
from curiobot.services.tutor.scripted import ScriptedTutor
from curiobot.services.world.clocks import Lockstep, Realtime, WorldClock
from curiobot.services.world.core import WorldCore
from curiobot.services.world.node import WorldNode
from curiobot.shared import messages as m
from curiobot.shared.bins import motor_bins
from curiobot.shared.bus import Bus
from curiobot.shared.config import ConfigError, FusionConfig, RunConfig
from curiobot.shared.keys import PER_STEP, TOPICS, flood_limits
from curiobot.shared.node import Node, Service
from curiobot.shared.router import run_router
from curiobot.shared.secure import OBSERVER, access_control, read_credentials, robot_user
from curiobot.shared.seeding import service_seeds

Seeds = dict[str, np.random.SeedSequence]


class Runnable(Protocol):
    def run(self) -> int: ...


@dataclass(frozen=True)
class NodeContext:
    """What a service's node may need beyond its core (from the command line)."""

    cfg: RunConfig
    bus: Bus | None
    run_dir: Path | None = None
    mode: str = "lockstep"
    steps: int | None = None
    wait_for: tuple[str, ...] = ()
    zenoh_file: str | None = None
    listen: tuple[str, ...] | None = None
    live_port: int | None = None
    """serve the recording live on 127.0.0.1:live_port (the service that ``serves_live``)."""
    resumed: bool = False
    """a restart: the service's journal will be replayed into it before it runs."""
    secure: Path | None = None
    """a secured deployment's directory (``curiobot secure init``): logins, ACL, TLS."""


@dataclass(frozen=True)
class ServiceSpec:
    """One service: how to build its core, how to run it as a process, its part in a set."""

    name: str
    node: Callable[[Service | None, NodeContext], Runnable]
    """the service as a process: the generic node or the service's own (``services/NAME/node.py``)."""
    build: Callable[[RunConfig, Seeds], Service] | None = None
    """the core and its inputs/answers; None for the router and the recorder (no loop core)."""
    priority: int = 10
    """supervisord start order (low first); ``up`` stops a set in ``commands.procset.stop_phase`` order."""
    seeded: bool = False
    """draws a child seed sequence, in registry order."""
    in_loop: bool = False
    """bound in the in-process runner (the recorder joins it as an observer instead)."""
    drives_loop: bool = False
    """the clock of the loop: the runner applies its inputs itself, so the run can end."""
    waits_for_peers: bool = False
    """in a process set, starts the loop only once every other service is alive."""
    nice: bool = False
    """off the loop's critical path: runs at a lower CPU priority in a process set."""
    holds_token: bool = True
    """declares the liveliness token alive/<name> (``curiobot status``)."""
    when: Callable[[RunConfig], bool] | None = None
    """part of a run only when this holds (None: always)."""
    person_may_replace: bool = False
    """``up --tutor person`` leaves it out: a person at ``curiobot tutor`` takes its place
    (unless it stands in for the person until their first reward, ``[tutor] stand_in``)."""
    needs_bus: bool = True
    """opens a client session of the router (the router itself does not)."""
    serves_live: bool = False
    """streams what it records to live viewers (``up --view``)."""
    journals: bool = True
    """journals every input in a process set and replays the journal on restart
    (``curiobot.shared.journal``); the world checkpoints its own state instead."""
    checkpoints: bool = False
    """snapshots its whole core every 2 s into ``<run dir>/<name>.ckpt`` and starts a new
    journal generation, so the journal and a restart's replay stay short
    (``curiobot.shared.checkpoint``; motivation checkpoints its learner, and the recorder its
    state with its segment's length, their own way, in their nodes)."""
    acks_steps: bool = False
    """publishes ``recorded(t)``; a lock-step world that waited for it at the start steps past
    t only with it (the recorder: no step lost to a kill)."""
    journals_arrivals: bool = False
    """journals a message as it arrives, not as it is handled: an observer that needs no
    order and whose inbox backlog must outlive a kill (the recorder)."""
    publishes: tuple[str, ...] = ()
    """the key suffixes (``curiobot.shared.keys.TOPICS``) it puts on: in a secured set the
    router's access-control list lets its user put there and nowhere else."""
    answers_on: tuple[str, ...] = ()
    """the key suffixes it answers queries on (declares a queryable, replies)."""
    steps_when: Callable[[RunConfig], bool] | None = None
    """its ``PER_STEP`` keys are put once every step only when this holds (None: always): the
    scripted tutor's verdict, only while it judges every step."""
    alone: str = ""
    """why it never shares a process with other services (``up --compose``, as the refusal
    says it); empty: it may (``curiobot.shared.handoff``)."""
    chain: tuple[str, ...] = ()
    """on a lock-step step's critical path: the key suffixes of step t whose later arrival
    starts its answer (its first ``publishes``; the loop's driver answers step t + 1), as
    ``curiobot.commands.tracing`` splits a step; empty: beside the path."""

    def wanted(self, cfg: RunConfig) -> bool:
        return self.when is None or self.when(cfg)

    @property
    def composable(self) -> bool:
        return not self.alone


def _world(cfg: RunConfig, seeds: Seeds) -> Service:
    core = WorldCore(cfg.world, cfg.scenario, seeds["world"])
    return Service("world", core, {m.Motor: core.on_motor})


def _fusion(cfg: RunConfig, seeds: Seeds) -> Service:
    core = FusionCore(FusionConfig.of(cfg))
    return Service("fusion", core, {m.Raw: core.on_raw})


def _motivation(cfg: RunConfig, seeds: Seeds) -> Service:
    # The learner is seeded with the run seed itself (its slot in the spawn order is kept).
    core = MotivationCore(cfg.motivation, cfg.world, cfg.seed)
    return Service(
        "motivation",
        core,
        {m.Percept: core.on_percept, m.Motor: core.on_motor},
        answers={m.RegionTable: core.region_table},
    )


def _rewards(cfg: RunConfig, seeds: Seeds) -> Service:
    core = RewardsCore(cfg.rewards, cfg.world, judged=cfg.judged)
    inputs: dict[type, Callable[[Any], list[Any]]] = {
        m.Percept: core.on_percept,
        m.Learning: core.on_learning,
        m.Motor: core.on_motor,
        m.TutorReward: core.on_tutor,
        m.TutorSeen: core.on_tutor_seen,
    }
    return Service("rewards", core, inputs, counts=lambda: {f"tutor_{k}": v for k, v in core.tutor_counts.items()})


def _action(cfg: RunConfig, seeds: Seeds) -> Service:
    valuation = condition(cfg.condition, cfg.rewards)
    prior = progress_for(cfg.motivation.progress).prior  # what a never-visited cell is worth
    core = ActionCore(
        cfg.action, cfg.world, cfg.scenario, valuation, seeds["action"], motor_bins(cfg.motivation), prior
    )
    return Service(
        "action",
        core,
        {
            m.Percept: core.on_percept,
            m.Learning: core.on_learning,
            m.Rewards: core.on_rewards,
            m.RegionTable: core.on_regions,
        },
    )


def _tutor(cfg: RunConfig, seeds: Seeds) -> Service:
    core = ScriptedTutor(cfg.tutor, seeds["tutor"])
    inputs: dict[type, Callable[[Any], list[Any]]] = {m.Raw: core.on_raw}
    if cfg.tutor.stand_in:  # it listens for the person who takes over
        inputs[m.TutorReward] = core.on_tutor
    return Service("tutor", core, inputs)


CLOCKS: dict[str, Callable[[RunConfig], WorldClock]] = {
    "lockstep": lambda cfg: Lockstep(),
    "realtime": lambda cfg: Realtime(cfg.world.dt * cfg.world.ticks_per_step),
}
"""the world's two clocks, by ``--mode`` (chosen here, at the entry point)."""
LIMITED: tuple[str, ...] = ("lockstep",)
"""the clocks under which the router limits each session's rate on the loop's keys
(``keys.flood_limits``): in lock-step no service ever has two steps' messages to send at
once; in real time a service that was held up sends its backlog in a burst, which a limit
would cut, and a step's 0.5 s leave room enough (``bench flood``: every period met)."""


def _bus(ctx: NodeContext) -> Bus:
    assert ctx.bus is not None, "this service needs a bus"
    return ctx.bus


def _core(service: Service | None) -> Service:
    assert service is not None, "this service has a core"
    return service


def _generic(service: Service | None, ctx: NodeContext) -> Runnable:
    return Node(_core(service).name, _bus(ctx), service)


def _world_node(service: Service | None, ctx: NodeContext) -> Runnable:
    assert service is not None
    clock = CLOCKS[ctx.mode](ctx.cfg)
    if isinstance(clock, Lockstep):
        clock.await_recorded = any(spec(name).acks_steps for name in ctx.wait_for if name in BY_NAME)
    world = WorldNode(service.core, ctx.cfg, _bus(ctx), clock, ctx.steps, ctx.run_dir)
    wait_for = ctx.wait_for

    class Started:
        def run(self) -> int:
            return world.run(wait_for=wait_for)

    return Started()


def _router_node(service: Service | None, ctx: NodeContext) -> Runnable:
    class Router:
        def run(self) -> int:
            listen = list(ctx.listen) if ctx.listen else None
            limits = flood_limits() if ctx.mode in LIMITED else None
            users = read_credentials(ctx.secure) if ctx.secure else ()  # a fleet's robot users among them
            return run_router(ctx.zenoh_file, listen, secure=ctx.secure, acl=access_list(users), limits=limits)

    return Router()


SPECS: tuple[ServiceSpec, ...] = (
    ServiceSpec(
        "router",
        _router_node,
        priority=1,
        holds_token=False,
        needs_bus=False,
        alone="it has no session to share (it is the one the others connect to)",
    ),
    ServiceSpec(
        "world",
        _world_node,
        _world,
        priority=20,
        seeded=True,
        in_loop=True,
        drives_loop=True,
        waits_for_peers=True,
        journals=False,
        publishes=("world/raw", "control"),
        chain=("motor", "recorded"),
    ),
    ServiceSpec(
        "fusion",
        _generic,
        _fusion,
        seeded=True,
        in_loop=True,
        checkpoints=True,
        publishes=("percept",),
        chain=("world/raw",),
    ),
    ServiceSpec(
        "motivation",
        lambda s, ctx: motivation_node(_core(s), _bus(ctx), ctx.run_dir),
        _motivation,
        seeded=True,
        in_loop=True,
        publishes=("learning", "regions"),
        answers_on=("regions",),
        chain=("percept",),
    ),
    ServiceSpec(
        "rewards",
        _generic,
        _rewards,
        seeded=True,
        in_loop=True,
        checkpoints=True,
        publishes=("rewards", "tutor/ack"),
        chain=("learning",),
    ),
    ServiceSpec(
        "action",
        lambda s, ctx: action_node(_core(s), _bus(ctx), ask=not ctx.resumed),
        _action,
        priority=12,
        seeded=True,
        in_loop=True,
        checkpoints=True,
        publishes=("motor",),
        chain=("rewards",),
    ),
    ServiceSpec(
        "tutor",
        _generic,
        _tutor,
        priority=15,
        seeded=True,
        in_loop=True,
        checkpoints=True,
        when=lambda cfg: cfg.tutored,
        person_may_replace=True,
        publishes=("tutor/reward", "tutor/seen"),
        steps_when=lambda cfg: cfg.judged,
    ),
    ServiceSpec(
        "recorder",
        lambda s, ctx: recorder_node(
            ctx.cfg,
            _bus(ctx),
            ctx.run_dir,
            ctx.live_port,
            fresh=ctx.resumed,
            acks=step_messages(ctx.cfg) if ctx.mode == "lockstep" else None,
        ),
        priority=5,
        nice=True,
        serves_live=True,
        journals_arrivals=True,
        acks_steps=True,
        alone="it runs niced, off the loop's critical path, and journals what arrives as it arrives",
        publishes=("recorded",),
        chain=("motor",),
    ),
)
BY_NAME: dict[str, ServiceSpec] = {s.name: s for s in SPECS}


HOST = "host"
"""``up --compose host``: every composable service of the set in one process."""


JOIN = "+"
"""what joins the services of a composed program's name (``world+fusion``)."""


def program_name(members: tuple[ServiceSpec, ...]) -> str:
    return JOIN.join(s.name for s in members)


def named_in(program: str) -> list[str]:
    """The service names a program's name holds, as written (unchecked: ``group`` checks)."""
    return [n.strip() for n in program.split(JOIN)]


def group(text: str) -> tuple[ServiceSpec, ...]:
    """The services a program runs: one service (``world``) or a composed group
    (``world+fusion``), in registry order; a name that is no service, a service named twice
    and a service that cannot share a process are one-line ConfigErrors."""
    names = named_in(text)
    members = [spec(n) for n in names]
    if len(set(names)) != len(names):
        raise ConfigError(f"group {text!r} names a service twice")
    if len(members) > 1:
        for s in members:
            if not s.composable:
                raise ConfigError(f"{s.name} cannot be composed with other services: {s.alone}")
    return tuple(s for s in SPECS if s in members)


def composition(text: str) -> list[tuple[ServiceSpec, ...]]:
    """The groups of ``up --compose``: ``host``, or groups separated by commas
    (``world+fusion,motivation+rewards+action``), no service in two."""
    if text.strip() == HOST:
        return [tuple(s for s in SPECS if s.composable)]
    groups = [group(part) for part in text.split(",") if part.strip()]
    if not groups:
        raise ConfigError("--compose needs groups of services (world+fusion,motivation+rewards+action) or 'host'")
    seen: set[str] = set()
    for g in groups:
        for s in g:
            if s.name in seen:
                raise ConfigError(f"{s.name} is in two groups of --compose {text!r}")
            seen.add(s.name)
    return groups


def carried(members: tuple[ServiceSpec, ...], cfg: RunConfig) -> frozenset[type]:
    """What goes between ``members`` in-process when they are composed: the loop's per-step
    messages (``keys.PER_STEP``) whose every publisher in ``cfg``'s set is a member."""
    names = {s.name for s in members}
    out = set()
    for key in PER_STEP:
        publishers = {s.name for s in SPECS if s.wanted(cfg) and key in s.publishes}
        if publishers and publishers <= names:
            out.add(TOPICS[key])
    return frozenset(out)


def step_messages(cfg: RunConfig) -> frozenset[type]:
    """The messages every step of ``cfg``'s set publishes once, which a service that
    acknowledges steps (the recorder's ``recorded(t)``) waits for: each service's ``PER_STEP``
    keys (``steps_when`` permitting), its own acknowledgement left out."""
    return frozenset(
        TOPICS[key]
        for s in SPECS
        if s.wanted(cfg) and not s.acks_steps and (s.steps_when is None or s.steps_when(cfg))
        for key in s.publishes
        if key in PER_STEP
    )


NAMES: tuple[str, ...] = tuple(BY_NAME)
SEEDED: tuple[str, ...] = tuple(s.name for s in SPECS if s.seeded)
ALWAYS_ALIVE: tuple[str, ...] = tuple(s.name for s in SPECS if s.holds_token and s.when is None)
"""the services every running set has, each holding its liveliness token."""


USERS: tuple[str, ...] = ("router", *(s.name for s in SPECS if s.needs_bus), m.PERSON_USER, OBSERVER)
"""the users of a secured set: the router, one per service (the scripted tutor is ``tutor``),
``person`` for a person at ``curiobot tutor``, and ``observer`` for the tools that only look."""
PERSON_PUTS: tuple[str, ...] = ("tutor/reward",)
"""what a person at ``curiobot tutor`` may put on: rewards, under its own user (never the
scripted tutor's verdicts, ``tutor/seen``, nor its rewards, ``tutor/reward/tutor``)."""


def access_list(users: Iterable[str] = ()) -> dict[str, Any]:
    """The router's access-control list of a secured set, from what each service publishes;
    a fleet's robot users among ``users`` (``r1.action``) each on their own robot's keys."""
    return access_control(
        {s.name: s.publishes for s in SPECS if s.needs_bus} | {m.PERSON_USER: PERSON_PUTS, OBSERVER: ()},
        {s.name: s.answers_on for s in SPECS if s.answers_on},
        tuple(users),
    )


def fleet_users(robots: Iterable[str]) -> tuple[str, ...]:
    """The users of a secured fleet: the router, each robot's own user of each service
    (``r1.action``: its robot's keys only), and ``person`` and ``observer``, who may reward
    and look at every robot (a tutor chooses a robot with ``--robot``)."""
    own = tuple(robot_user(r, s.name) for r in robots for s in SPECS if s.needs_bus)
    return ("router", *own, m.PERSON_USER, OBSERVER)


def spec(name: str) -> ServiceSpec:
    if name not in BY_NAME:
        raise ConfigError(f"unknown service {name!r} (choose from {', '.join(NAMES)})")
    return BY_NAME[name]


def seeds_for(cfg: RunConfig) -> Seeds:
    return service_seeds(cfg.seed, SEEDED)


def build(name: str, cfg: RunConfig) -> Service:
    """The core of one service, wired, seeded for this run."""
    s = spec(name)
    if s.build is None:
        raise ConfigError(f"service {name!r} has no loop core")
    return s.build(cfg, seeds_for(cfg))


def loop_specs(cfg: RunConfig) -> tuple[ServiceSpec, ...]:
    """The services of the in-process loop for this run, in data-flow order."""
    return tuple(s for s in SPECS if s.in_loop and s.wanted(cfg))
