"""World files: the arena as data (walls, obstacles, the goal object), read from deploy/worlds/.

An ``Arena`` is immutable geometry that the world simulates and the recorder, the
report and the experiment plots draw; so it lives here, not in the world service.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from typing import Any

from .config import ConfigError, deploy_file

WALL, OBSTACLE, GOAL = "wall", "obstacle", "goal"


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
class Room:
    """A named box of the floor (min and max corners), for telling where the robot is."""

    name: str
    min: tuple[float, float]
    max: tuple[float, float]

    def contains(self, x: float, y: float) -> bool:
        return self.min[0] <= x <= self.max[0] and self.min[1] <= y <= self.max[1]


@dataclass(frozen=True)
class Arena:
    name: str
    boxes: tuple[Box, ...]
    goal: GoalObject
    rooms: tuple[Room, ...] = ()

    def room_of(self, x: float, y: float) -> Room | None:
        return next((r for r in self.rooms if r.contains(x, y)), None)

    def obstacles(self) -> tuple[Box, ...]:
        return tuple(b for b in self.boxes if b.kind == OBSTACLE)


def load_arena(name: str) -> Arena:
    """Read ``deploy/worlds/<name>.toml``, or a world file of one's own (a path ending in .toml)."""
    path = deploy_file(name, "worlds")
    try:
        data = tomllib.loads(path.read_text())
        return arena_from_dict(data)
    except (KeyError, TypeError, ValueError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path.name}: invalid world file ({exc})") from None


def arena_from_dict(data: dict[str, Any]) -> Arena:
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
    rooms = tuple(
        Room(str(r["name"]), (float(r["min"][0]), float(r["min"][1])), (float(r["max"][0]), float(r["max"][1])))
        for r in data.get("rooms", [])
    )
    return Arena(str(data.get("name", "world")), tuple(boxes), goal, rooms)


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
