"""The arena in pymunk: a fresh space per reset and the ray caster's edge list.

``build_space`` turns an ``Arena`` (``curiobot.shared.worlds``) into a fresh pymunk space (one
per reset, so no hidden solver state survives between runs) and ``ray_segments`` into
the edge list the batched ray caster uses; both describe the same shapes.
"""

from __future__ import annotations

import numpy as np
import pymunk

from curiobot.shared.worlds import GOAL, OBSTACLE, WALL, Arena

# collision categories; the robot's footprint is queried with a mask of all three.
CATEGORY = {WALL: 0b001, OBSTACLE: 0b010, GOAL: 0b100}


def build_space(arena: Arena, goal_xy: tuple[float, float]) -> tuple[pymunk.Space, pymunk.Body]:
    """A fresh space with the static boxes and the goal object on a kinematic body."""
    space = pymunk.Space()
    for box in arena.boxes:
        shape = pymunk.Poly(space.static_body, box.corners)
        shape.filter = pymunk.ShapeFilter(categories=CATEGORY[box.kind])
        shape.kind = box.kind
        space.add(shape)
    goal_body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    goal_body.position = goal_xy
    goal_shape = pymunk.Circle(goal_body, arena.goal.radius)
    goal_shape.filter = pymunk.ShapeFilter(categories=CATEGORY[GOAL])
    goal_shape.kind = GOAL
    space.add(goal_body, goal_shape)
    return space, goal_body


def ray_segments(arena: Arena) -> tuple[np.ndarray, np.ndarray]:
    """Every box edge as (x1, y1, x2, y2) and, per edge, the index of its box."""
    rows, ids = [], []
    for i, box in enumerate(arena.boxes):
        c = box.corners
        for k in range(4):
            rows.append((*c[k], *c[(k + 1) % 4]))
            ids.append(i)
    return np.array(rows, dtype=float), np.array(ids, dtype=np.int64)
