"""The arena as data: walls, obstacles and the goal object, read from deploy/worlds/.

An ``Arena`` is immutable geometry. ``build_space`` turns it into a fresh pymunk space
(one per reset, so no hidden solver state survives between runs) and ``ray_segments``
into the edge list the batched ray caster uses; both describe the same shapes.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass

import numpy as np
import pymunk

from shared.config import DEPLOY, ConfigError

WALL, OBSTACLE, GOAL = "wall", "obstacle", "goal"
# collision categories; the robot's footprint is queried with a mask of all three.
CATEGORY = {WALL: 0b001, OBSTACLE: 0b010, GOAL: 0b100}


@dataclass(frozen=True)
class Box:
    """A static rectangle: walls and obstacles."""

    name: str
    kind: str
    corners: tuple[tuple[float, float], ...]
    colour: str = ""
    height: float = 0.0

    @property
    def center(self) -> tuple[float, float]:
        xs, ys = zip(*self.corners)
        return (sum(xs) / 4.0, sum(ys) / 4.0)

    @property
    def half_width(self) -> float:
        """Half of the longest side: the apparent half-size used by the blob finder."""
        c = self.corners
        return 0.5 * max(math.dist(c[0], c[1]), math.dist(c[1], c[2]))


@dataclass(frozen=True)
class GoalObject:
    radius: float
    height: float
    colour: str
    fiducial_id: int


@dataclass(frozen=True)
class Arena:
    name: str
    boxes: tuple[Box, ...]
    goal: GoalObject

    def obstacles(self) -> tuple[Box, ...]:
        return tuple(b for b in self.boxes if b.kind == OBSTACLE)


def load_arena(name: str) -> Arena:
    """Read ``deploy/worlds/<name>.toml``."""
    path = DEPLOY / "worlds" / f"{name}.toml"
    if not path.exists():
        raise ConfigError(f"unknown world {name!r}: no {path}")
    try:
        data = tomllib.loads(path.read_text())
        return arena_from_dict(data)
    except (KeyError, TypeError, ValueError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path.name}: invalid world file ({exc})") from None


def arena_from_dict(data: dict) -> Arena:
    """An arena from the contents of a world file (tests build small worlds this way)."""
    thick = float(data.get("wall_thickness", 0.1))
    boxes = [_wall(i, w["from"], w["to"], thick) for i, w in enumerate(data["walls"])]
    for o in data.get("obstacles", []):
        (cx, cy), (sx, sy) = o["center"], o["size"]
        hx, hy = sx / 2.0, sy / 2.0
        corners = ((cx - hx, cy - hy), (cx + hx, cy - hy), (cx + hx, cy + hy), (cx - hx, cy + hy))
        boxes.append(Box(o["name"], OBSTACLE, corners, o.get("colour", ""), float(o.get("height", 0.5))))
    g = data["goal"]
    goal = GoalObject(float(g["radius"]), float(g["height"]), str(g["colour"]), int(g["fiducial_id"]))
    return Arena(str(data.get("name", "world")), tuple(boxes), goal)


def _wall(i: int, a: list[float], b: list[float], thick: float) -> Box:
    """A wall of thickness ``thick`` around the centre line a-b, extended by half at each end."""
    (ax, ay), (bx, by) = a, b
    length = math.hypot(bx - ax, by - ay)
    ux, uy = (bx - ax) / length, (by - ay) / length
    h = thick / 2.0
    ax, ay, bx, by = ax - ux * h, ay - uy * h, bx + ux * h, by + uy * h
    nx, ny = -uy * h, ux * h
    corners = ((ax - nx, ay - ny), (bx - nx, by - ny), (bx + nx, by + ny), (ax + nx, ay + ny))
    return Box(f"wall_{i}", WALL, corners)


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
