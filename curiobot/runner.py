"""The in-process runner: every loop core of a run (from the registry) on one LocalBus, lock-step.

The service that drives the loop (the world) is bound here rather than through
``bind`` so the run can end: it applies motor(t) only while the step budget lasts and
the goal (where the scenario ends there) has not been reached.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from curiobot.registry import loop_specs, seeds_for
from curiobot.shared import messages as m
from curiobot.shared.bus import LocalBus
from curiobot.shared.config import RunConfig
from curiobot.shared.keys import Keys
from curiobot.shared.layout import SENSOR_DIM
from curiobot.shared.node import Service, bind
from curiobot.shared.worlds import Room

NEAR_OBSTACLE = 0.25
"""m: a step whose nearest sonar reading is shorter counts as near an obstacle (``Tally``)."""


@dataclass
class Tally:
    """What a run did, counted from its messages."""

    steps: int = 0
    """world steps run."""
    collisions: int = 0
    """steps with a bumper pressed (a collision percept)."""
    grips: int = 0
    """grips of the goal object."""
    goal_step: int | None = None
    """the step of the scenario's first goal event (None: never reached)."""
    greedy: int = 0
    """commands chosen by eq. 3 rather than drawn at random."""
    tutor_rewards: int = 0
    """tutor rewards sent (a person's or the scripted tutor's)."""
    regions: int = 1
    """leaf regions at the end."""
    splits: int = 0
    """region splits."""
    motor_splits: int = 0
    """splits that cut a motor dimension: only those give action selection a choice."""
    stalled: int = 0
    """steps in which the robot pushed against something and could not move as commanded."""
    stalled_on_goal: int = 0
    """of those, the steps it pushed against the goal object (how a grip begins)."""
    near_obstacle: int = 0
    """steps that began with the nearest sonar reading under ``NEAR_OBSTACLE`` m (a wall, an
    obstacle or the object): time spent where a push can stall, whoever chooses the command."""
    min_goal_distance: float = math.inf
    """the smallest distance from the robot's centre to the goal object's, m."""
    goal_room_step: int | None = None
    """the first step with the robot in the room the goal object stands in."""
    goal_room: Room | None = None
    """the room the goal object stands in (None: the world has no rooms)."""

    def counts(self) -> dict[str, object]:
        """The counted part of a run's summary (``curiobot run`` and ``curiobot up`` print it)."""
        return {
            "steps": self.steps,
            "collisions": self.collisions,
            "grips": self.grips,
            "goal_reached": self.goal_step is not None,
            "goal_step": self.goal_step,
            "regions": self.regions,
            "splits": self.splits,
            "motor_splits": self.motor_splits,
            "stalled_steps": self.stalled,
            "stalled_on_goal": self.stalled_on_goal,
            "near_obstacle_steps": self.near_obstacle,
            "min_goal_distance": round(self.min_goal_distance, 4) if math.isfinite(self.min_goal_distance) else None,
            "goal_room_step": self.goal_room_step,
            "tutor_rewards": self.tutor_rewards,
            "greedy_fraction": round(self.greedy / self.steps, 6) if self.steps else 0.0,
        }

    def on_raw(self, raw: m.Raw) -> None:
        """Count a world reading: stalls, time near an obstacle, the approach, the goal's room."""
        self.stalled += raw.stall
        self.stalled_on_goal += raw.stall and "goal" in raw.contacts
        self.near_obstacle += bool(raw.sonar) and min(raw.sonar) < NEAR_OBSTACLE
        x, y, _ = raw.pose
        d = math.hypot(raw.goal[0] - x, raw.goal[1] - y)
        self.min_goal_distance = min(self.min_goal_distance, d)
        if self.goal_room_step is None and self.goal_room is not None and self.goal_room.contains(x, y):
            self.goal_room_step = raw.t

    def on_percept(self, p: m.Percept) -> None:
        """Count a percept: collisions, grips and the first goal event."""
        self.collisions += p.collision
        self.grips += p.grip
        if p.goal_reached and self.goal_step is None:
            self.goal_step = p.t

    def on_motor(self, msg: m.Motor) -> None:
        """Count a command chosen by eq. 3 (greedy)."""
        self.greedy += msg.greedy

    def on_tutor(self, msg: m.TutorReward) -> None:
        """Count a tutor reward sent (credited or not)."""
        self.tutor_rewards += 1

    def on_learning(self, msg: m.Learning) -> None:
        """Count the regions and the splits, and of those the cuts of a motor dimension."""
        self.regions = msg.region_count
        if msg.split is not None:
            self.splits += 1
            self.motor_splits += msg.split.dim >= SENSOR_DIM


@dataclass
class RunResult:
    """What ``run`` returns: the configuration run, the tally and where the robot ended."""

    config: RunConfig
    """the resolved configuration of the run (scenario, condition, seed, every section)."""
    tally: Tally
    """what the run did, counted from its messages."""
    final_pose: tuple[float, float, float]
    """the robot's pose at the end: x, y in m, heading in radians (-pi, pi]."""
    wall_seconds: float
    """the run's wall time, s."""
    services: dict[str, Service] = field(default_factory=dict)
    """the run's services by name, their cores inspectable after the run (e.g. the learner)."""

    def summary(self) -> dict:
        """The run's summary as ``curiobot run --json`` prints it: scenario, condition, seed,
        the tally's counts, the final pose (6 decimals) and the wall time."""
        t = self.tally
        return {
            "scenario": self.config.scenario.name,
            "condition": self.config.condition,
            "seed": self.config.seed,
            **t.counts(),
            "final_pose": [round(v, 6) for v in self.final_pose],
            "wall_seconds": round(self.wall_seconds, 3),
            "steps_per_second": round(t.steps / self.wall_seconds, 1) if self.wall_seconds > 0 else None,
        }


TIMING_FIELDS = ("wall_seconds", "steps_per_second")


def run(
    cfg: RunConfig,
    steps: int | None = None,
    observers: tuple[Callable[[LocalBus], None], ...] = (),
    probes: tuple[Callable[[LocalBus, dict[str, Service]], None], ...] = (),
) -> RunResult:
    """Run the loop for ``steps`` world steps (default: the scenario's limit). ``observers``
    subscribe to the run's messages; ``probes`` too, and are given its services (to read a
    core as the run goes: the experiment's model probe judges the learner at fixed steps)."""
    budget = cfg.scenario.step_limit if steps is None else steps
    bus = LocalBus(Keys(cfg.robot))
    seeds = seeds_for(cfg)
    specs = loop_specs(cfg)
    services = {s.name: s.build(cfg, seeds) for s in specs if s.build is not None}
    world = next(services[s.name] for s in specs if s.drives_loop)
    arena = world.core.arena
    tally = Tally(goal_room=arena.room_of(*cfg.scenario.goal))
    bus.subscribe(m.Raw, tally.on_raw)
    bus.subscribe(m.Percept, tally.on_percept)
    bus.subscribe(m.Motor, tally.on_motor)
    bus.subscribe(m.Learning, tally.on_learning)
    bus.subscribe(m.TutorReward, tally.on_tutor)
    for observe in observers:
        observe(bus)
    for probe in probes:
        probe(bus, services)
    for service in services.values():
        bind(bus, service, skip=tuple(service.inputs) if service is world else ())
    ends_at_goal = cfg.scenario.end_at_goal

    def drive_world(msg: m.Motor) -> None:
        if msg.t >= budget or (ends_at_goal and tally.goal_step is not None):
            return
        for raw in world.core.on_motor(msg):
            bus.publish(raw)

    bus.subscribe(m.Motor, drive_world)
    start = time.perf_counter()
    bus.publish(world.core.reset())
    bus.process()
    elapsed = time.perf_counter() - start
    tally.steps = world.core.t
    core = world.core
    return RunResult(cfg, tally, (core.x, core.y, core.heading), elapsed, services)
