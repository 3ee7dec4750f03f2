"""World files: the arena as data (walls, obstacles, the goal object), read from deploy/worlds/.

An ``Arena`` is immutable geometry that the world simulates and the recorder, the
report and the experiment plots draw; so it lives here, not in the world service.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from typing import Any

from .deploy import ConfigError, deploy_file
from .layout import FRONT_X, HALF_W, REAR_X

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


def _axes(poly: tuple[tuple[float, float], ...]) -> list[tuple[float, float]]:
    n = len(poly)
    return [(poly[i][1] - poly[(i + 1) % n][1], poly[(i + 1) % n][0] - poly[i][0]) for i in range(n)]


def _overlap(a: tuple[tuple[float, float], ...], b: tuple[tuple[float, float], ...]) -> bool:
    """Whether two convex polygons overlap (separating axis theorem; touching is not overlap)."""
    for ax, ay in _axes(a) + _axes(b):
        pa = [x * ax + y * ay for x, y in a]
        pb = [x * ax + y * ay for x, y in b]
        if max(pa) <= min(pb) or max(pb) <= min(pa):
            return False
    return True


def footprint(pose: tuple[float, float, float]) -> tuple[tuple[float, float], ...]:
    """The robot's body at ``pose`` (x, y in m, heading in degrees) as four world-frame corners."""
    x, y, heading = pose
    c, s = math.cos(math.radians(heading)), math.sin(math.radians(heading))
    local = ((REAR_X, -HALF_W), (FRONT_X, -HALF_W), (FRONT_X, HALF_W), (REAR_X, HALF_W))
    return tuple((x + c * u - s * v, y + s * u + c * v) for u, v in local)


def floor_bounds(arena: Arena) -> tuple[tuple[float, float], tuple[float, float]]:
    """The floor's bounding box, min and max corners: its rooms' (or else its walls'); a world
    with neither is open, its floor unbounded."""
    if arena.rooms:
        corners = [c for r in arena.rooms for c in (r.min, r.max)]
    else:
        corners = [c for b in arena.boxes if b.kind == WALL for c in b.corners]
    if not corners:
        return (-math.inf, -math.inf), (math.inf, math.inf)
    xs, ys = [x for x, _ in corners], [y for _, y in corners]
    return (min(xs), min(ys)), (max(xs), max(ys))


def placement_error(arena: Arena, robot: tuple[float, float, float], goal: tuple[float, float]) -> str | None:
    """Why a scenario's start cannot be simulated in ``arena``, or None: the robot's body or the
    goal object outside the floor (the rooms, or else the walls' bounds), inside a wall or an
    obstacle, or the body over the object."""
    (x0, y0), (x1, y1) = floor_bounds(arena)

    def on_floor(x: float, y: float) -> bool:
        if arena.rooms:
            return arena.room_of(x, y) is not None
        return x0 < x < x1 and y0 < y < y1

    body = footprint(robot)
    gx, gy = goal
    r = arena.goal.radius
    goal_box = ((gx - r, gy - r), (gx + r, gy - r), (gx + r, gy + r), (gx - r, gy + r))
    if not on_floor(robot[0], robot[1]):
        return f"the robot's start ({robot[0]:g}, {robot[1]:g}) is outside the world {arena.name}'s floor"
    if not on_floor(gx, gy):
        return f"the goal object ({gx:g}, {gy:g}) is outside the world {arena.name}'s floor"
    for box in arena.boxes:
        if _overlap(body, box.corners):
            return f"the robot's start ({robot[0]:g}, {robot[1]:g}, {robot[2]:g}°) overlaps {box.kind} {box.name}"
        if _overlap(goal_box, box.corners):
            return f"the goal object ({gx:g}, {gy:g}) overlaps {box.kind} {box.name}"
    if _overlap(body, goal_box):
        return f"the robot's start ({robot[0]:g}, {robot[1]:g}, {robot[2]:g}°) overlaps the goal object"
    return None
