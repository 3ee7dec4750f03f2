"""The reward kinds: one table, read by every part that knows a kind.

Each ``RewardKind`` says what earns it (its ``rule``, a percept's value before its weight,
built once per reward hub from the ``[rewards]`` settings), which conditions admit it
(``extrinsic``: the extrinsic and interactive conditions; else the interactive only) and
its colour in the recorder's Rewards view. Its eq.-1 weight is the ``[rewards]`` setting
``alpha_<name>`` (``RewardsConfig``), which the configuration's own test checks every kind
has. The reward hub applies the rules in the table's order, action selection
(``services/action/conditions.py``) and the recorder read the rest, and the messages accept
exactly these names. Adding a kind: a row here, and ``alpha_<name>`` with the settings its rule
reads in ``RewardsConfig`` (docs/contributing.md walks it).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from .config import RewardsConfig


class Percept(Protocol):
    """What the rules read of a ``messages.Percept`` (named here, not imported: the messages
    take their kinds from this table)."""

    @property
    def collision(self) -> bool: ...
    @property
    def collided_with(self) -> str: ...
    @property
    def grip(self) -> bool: ...
    @property
    def fiducial_seen(self) -> bool: ...
    @property
    def fiducial_x(self) -> float: ...
    @property
    def fiducial_y(self) -> float: ...


class Rule(Protocol):
    """What a percept earns of one kind (None: nothing this step). A rule may keep state
    between steps (it is part of the hub's checkpoint)."""

    def __call__(self, percept: Percept) -> float | None: ...


@dataclass(frozen=True)
class RewardKind:
    name: str
    extrinsic: bool
    """admitted by the extrinsic condition (and the interactive); False: by the interactive only."""
    colour: tuple[int, int, int]
    """its colour in the recorder's Rewards view."""
    rule: Callable[[RewardsConfig], Rule] | None
    """a new rule from the settings, one per hub; None: the kind arrives as messages (the tutor's)."""

    def alpha(self, cfg: RewardsConfig) -> float:
        """Its eq.-1 weight: the ``alpha_<name>`` setting."""
        return float(getattr(cfg, f"alpha_{self.name}"))


@dataclass(frozen=True)
class Collision:
    """K = ``collision_penalty`` for touching a wall or an obstacle (not the goal object)."""

    penalty: float

    def __call__(self, percept: Percept) -> float | None:
        return self.penalty if percept.collision and percept.collided_with != "goal" else None


@dataclass(frozen=True)
class Grip:
    """K = ``grip_reward`` for a step that grips the object."""

    reward: float

    def __call__(self, percept: Percept) -> float | None:
        return self.reward if percept.grip else None


def _distance(px: float, py: float, x: float, y: float) -> float:
    return math.hypot(px, py) - math.hypot(x, y)


def _xy(px: float, py: float, x: float, y: float) -> float:
    return (abs(px) - abs(x)) + (abs(py) - abs(y))


class FiducialProgress:
    """The paper's "differences of the successive x and y distances" between two sightings of
    the fiducial, read one of two ways (``fiducial_reward``): the decrease of sqrt(x² + y²)
    (``distance``: zero for a rotation on the spot) or of |x| plus of |y| (``xy``)."""

    def __init__(self, cfg: RewardsConfig) -> None:
        self.measure = {"distance": _distance, "xy": _xy}[cfg.fiducial_reward]
        self.last: tuple[float, float] | None = None

    def __call__(self, percept: Percept) -> float | None:
        if not percept.fiducial_seen:
            return None
        x, y = percept.fiducial_x, percept.fiducial_y
        last, self.last = self.last, (x, y)
        return None if last is None else self.measure(last[0], last[1], x, y)


KINDS: tuple[RewardKind, ...] = (
    RewardKind("collision", True, (200, 40, 40), lambda cfg: Collision(cfg.collision_penalty)),
    RewardKind("grip", True, (40, 170, 70), lambda cfg: Grip(cfg.grip_reward)),
    RewardKind("fiducial", True, (60, 110, 220), FiducialProgress),
    RewardKind("tutor", False, (250, 190, 60), None),
)
"""every reward kind, in the order the hub applies their rules. Readers look it up when they
are built (a hub, a condition, a recorder), so a test may add a row for a run."""
NAMES: tuple[str, ...] = tuple(k.name for k in KINDS)
"""the kinds a message may name (fixed when the messages are defined)."""
TUTOR = "tutor"
"""the kind a tutor's rewards are."""


def extrinsic() -> tuple[str, ...]:
    """The kinds the extrinsic condition admits (the interactive adds the others)."""
    return tuple(k.name for k in KINDS if k.extrinsic)


def colours() -> dict[str, tuple[int, int, int]]:
    """Each kind's colour in the recorder's Rewards view."""
    return {k.name: k.colour for k in KINDS}
