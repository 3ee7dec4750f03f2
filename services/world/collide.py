"""Which shapes of the arena a robot-frame rectangle overlaps at a given pose.

The world asks this for its hull (may it move there?), its hull grown by the bumper
depth (is it touching anything?) and each bumper strip. ``Collider`` answers with the
C kernel's separating-axis test; ``PymunkCollider`` answers with pymunk's
``space.shape_query`` and serves as the reference (tests compare them) and the
fallback where the kernel is not built. Answers are category bits (arena.CATEGORY).
"""

from __future__ import annotations

import numpy as np
import pymunk

from curiobot.services.world.arena import CATEGORY
from curiobot.shared.worlds import GOAL, Arena

try:
    from curiobot.services.world import _raykernel
except ImportError:  # pragma: no cover
    _raykernel = None  # type: ignore[assignment]

Rect = tuple[float, float, float, float]


class Collider:
    """Overlap tests against the arena's boxes and the goal object (C kernel)."""

    def __init__(self, arena: Arena, space: pymunk.Space, goal_body: pymunk.Body) -> None:
        self._polys = np.array([[c for xy in b.corners for c in xy] for b in arena.boxes], dtype=np.float64)
        self._poly_bits = np.array([CATEGORY[b.kind] for b in arena.boxes], dtype=np.int64)
        self._circle = np.zeros((1, 3))
        self._circle_bits = np.array([CATEGORY[GOAL]], dtype=np.int64)
        self._none = np.zeros((0, 3))
        self._radius = arena.goal.radius

    def bits(self, x: float, y: float, heading: float, rect: Rect, goal: tuple[float, float] | None) -> int:
        """Category bits of what ``rect`` overlaps; ``goal`` is the object's position, None to ignore it."""
        if goal is None:
            circles = self._none
        else:
            circles = self._circle
            circles[0] = (goal[0], goal[1], self._radius)
        return _raykernel.overlap(x, y, heading, *rect, self._polys, self._poly_bits, circles, self._circle_bits)


class PymunkCollider:
    """The same answers from pymunk's shape queries (reference and fallback)."""

    def __init__(self, arena: Arena, space: pymunk.Space, goal_body: pymunk.Body) -> None:
        self._space = space
        self._body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self._shapes: dict[Rect, pymunk.Poly] = {}

    def bits(self, x: float, y: float, heading: float, rect: Rect, goal: tuple[float, float] | None) -> int:
        with_goal = goal is not None
        shape = self._shapes.get(rect)
        if shape is None:
            x0, x1, y0, y1 = rect
            shape = self._shapes[rect] = pymunk.Poly(self._body, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
        mask = CATEGORY["wall"] | CATEGORY["obstacle"] | (CATEGORY[GOAL] if with_goal else 0)
        shape.filter = pymunk.ShapeFilter(mask=mask)
        self._body.position = (x, y)
        self._body.angle = heading
        shape.cache_bb()
        out = 0
        for hit in self._space.shape_query(shape):
            out |= CATEGORY[hit.shape.kind]
        return out


def make_collider(arena: Arena, space: pymunk.Space, goal_body: pymunk.Body) -> Collider | PymunkCollider:
    return (Collider if _raykernel is not None else PymunkCollider)(arena, space, goal_body)


def kinds(bits: int) -> tuple[str, ...]:
    return tuple(k for k, b in CATEGORY.items() if bits & b)
