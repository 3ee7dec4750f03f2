"""The world core: a kinematic Pioneer stepped Stage's way, and its sensors.

Motion: an Euler step of the pose, then a footprint query; a blocked move is halved a
few times to come to rest next to the contact, and ``stall`` is set (a dynamic body
driven by velocity would tunnel through thin walls). Sensors are computed from the
resulting state in one batched ray cast.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from curiobot.services.world import robot as rb
from curiobot.services.world.arena import build_space, ray_segments
from curiobot.services.world.collide import kinds, make_collider
from curiobot.services.world.raycast import RayCaster, place_rays
from curiobot.shared.config import Scenario, WorldConfig
from curiobot.shared.layout import SONAR_ANGLE, SONAR_XY
from curiobot.shared.messages import Blob, Fiducial, Motor, Raw
from curiobot.shared.worlds import Arena, load_arena, placement_error

_BLOB_VFOV = math.radians(45.0)


class WorldCore:
    """State of the simulated robot and arena; ``on_motor`` advances one dt."""

    def __init__(
        self, cfg: WorldConfig, scenario: Scenario, seed: int | np.random.SeedSequence = 0, arena: Arena | None = None
    ) -> None:
        """``arena`` replaces the scenario's world file (tests use small literal worlds)."""
        self.cfg = cfg
        self.scenario = scenario
        self.arena: Arena = arena or load_arena(scenario.world)
        segments, ids = ray_segments(self.arena)
        self._sonar_caster = RayCaster(segments, ids)
        self._los_caster = RayCaster(segments, ids)
        self._goal_id = len(self.arena.boxes)
        # Landmarks the fiducial and blob finders look at: (id, colour, half size, height).
        self._landmarks = [(i, b.colour, b.half_width, b.height) for i, b in enumerate(self.arena.boxes) if b.colour]
        g = self.arena.goal
        self._landmarks.append((self._goal_id, g.colour, g.radius, g.height))
        self._centers = [self.arena.boxes[i].center for i, *_ in self._landmarks[:-1]]
        self._local_sonar = np.ascontiguousarray(np.column_stack([SONAR_XY, SONAR_ANGLE]))
        self._sonar_rays = np.zeros((16, 4))
        self._landmark_ids = np.array([lm[0] for lm in self._landmarks])
        self._circle_ids = np.array([self._goal_id], dtype=np.int64)
        self._circles = np.zeros((1, 3))
        self._contact_closure = 1.0 - g.radius / rb.PADDLE_GAP
        self.reset(seed)

    # --- state -----------------------------------------------------------------
    def reset(self, seed: int | np.random.SeedSequence | None = None) -> Raw:
        """A fresh space (pymunk keeps cached impulses otherwise) and the scenario's start."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        (x, y, heading), goal = self._start()
        self.space, self._goal_body = build_space(self.arena, goal)
        self._collider = make_collider(self.arena, self.space, self._goal_body)
        self._goal_xy = (float(goal[0]), float(goal[1]))
        self.x, self.y, self.heading = float(x), float(y), math.radians(heading)
        self.t = 0
        self.closure = 0.0
        self.holding = False
        self._held_offset = (0.0, 0.0)
        return self._sense(stall=False, contacts=(), bumpers=(False,) * 3, gripped=False)

    def _start(self) -> tuple[tuple[float, float, float], tuple[float, float]]:
        """The robot's start pose and the object's place: the scenario's, moved by up to the
        ``[world]`` jitters (drawn from the world's generator, so the seed decides them; the
        first of 100 draws the world can hold, else the scenario's own). With no jitter
        nothing is drawn, so the paper's runs are unchanged."""
        cfg, robot, goal = self.cfg, self.scenario.robot, self.scenario.goal
        if not (cfg.start_jitter or cfg.heading_jitter or cfg.goal_jitter):
            return robot, goal
        for _ in range(100):
            dx, dy, dh, gx, gy = self.rng.uniform(-1.0, 1.0, size=5)
            pose = (
                robot[0] + dx * cfg.start_jitter,
                robot[1] + dy * cfg.start_jitter,
                robot[2] + dh * cfg.heading_jitter,
            )
            place = (goal[0] + gx * cfg.goal_jitter, goal[1] + gy * cfg.goal_jitter)
            if placement_error(self.arena, pose, place) is None:
                return pose, place
        return robot, goal

    def snapshot(self) -> dict[str, Any]:
        """Everything needed to resume exactly (JSON-able): the world node checkpoints it."""
        return {
            "t": self.t,
            "pose": [self.x, self.y, self.heading],
            "closure": self.closure,
            "holding": self.holding,
            "held_offset": list(self._held_offset),
            "goal": list(self._goal_xy),
            "rng": self.rng.bit_generator.state,
        }

    def restore(self, snap: dict[str, Any]) -> None:
        """Put the world back in the state of a ``snapshot`` (a restarted world node)."""
        self.t = int(snap["t"])
        self.x, self.y, self.heading = (float(v) for v in snap["pose"])
        self.closure, self.holding = float(snap["closure"]), bool(snap["holding"])
        self._held_offset = tuple(snap["held_offset"])
        self._goal_xy = tuple(snap["goal"])
        self._goal_body.position = self._goal_xy
        self.space.reindex_shapes_for_body(self._goal_body)
        self.rng.bit_generator.state = snap["rng"]

    def sense(self) -> Raw:
        """Raw readings of the current state (after a restore)."""
        contacts, bumpers = self._contacts()
        return self._sense(stall=False, contacts=contacts, bumpers=bumpers, gripped=False)

    @property
    def goal_xy(self) -> tuple[float, float]:
        """Where the goal object stands at reset, m (the scenario's ``goal``)."""
        return self._goal_xy

    # --- stepping ----------------------------------------------------------------
    def on_motor(self, msg: Motor) -> list[Raw]:
        """Apply motor(t) for dt and return raw(t+1); a motor of another step is ignored."""
        if msg.t != self.t:
            return []
        return [self.step(msg.translational, msg.rotational, msg.gripper)]

    def step(self, v: float, w: float, gripper: str = "none") -> Raw:
        """Hold (v, w, gripper) for ticks_per_step ticks; events of any tick are reported."""
        cfg = self.cfg
        v = min(max(v, -cfg.max_translational), cfg.max_translational)
        w = min(max(w, -cfg.max_rotational), cfg.max_rotational)
        stall = gripped = False
        touched: set[str] = set()
        pressed = [False, False, False]
        for _ in range(cfg.ticks_per_step):
            stall |= self._move(v * cfg.dt, w * cfg.dt)
            contacts, bumpers = self._contacts()
            touched.update(contacts)
            pressed = [a or b for a, b in zip(pressed, bumpers)]
            gripped |= self._actuate_gripper(gripper)
        self.t += 1
        return self._sense(stall=stall, contacts=tuple(sorted(touched)), bumpers=tuple(pressed), gripped=gripped)

    def _blocked(self, x: float, y: float, heading: float) -> bool:
        return bool(self._collider.bits(x, y, heading, rb.HULL, None if self.holding else self._goal_xy))

    def _move(self, ds: float, dtheta: float) -> bool:
        """Euler step; on overlap come to rest as close as the bisection allows. True = stalled."""
        x0, y0, h0 = self.x, self.y, self.heading
        c, s = math.cos(h0), math.sin(h0)
        if not self._blocked(x0 + ds * c, y0 + ds * s, h0 + dtheta):
            self._set_pose(x0 + ds * c, y0 + ds * s, h0 + dtheta)
            return False
        lo, hi = 0.0, 1.0
        for _ in range(self.cfg.bisect_iterations):
            mid = 0.5 * (lo + hi)
            if self._blocked(x0 + mid * ds * c, y0 + mid * ds * s, h0 + mid * dtheta):
                hi = mid
            else:
                lo = mid
        self._set_pose(x0 + lo * ds * c, y0 + lo * ds * s, h0 + lo * dtheta)
        return True

    def _set_pose(self, x: float, y: float, heading: float) -> None:
        self.x, self.y = x, y
        self.heading = math.atan2(math.sin(heading), math.cos(heading))
        if self.holding:
            ox, oy = self._held_offset
            c, s = math.cos(self.heading), math.sin(self.heading)
            self._goal_xy = (x + ox * c - oy * s, y + ox * s + oy * c)
            self._goal_body.position = self._goal_xy
            self.space.reindex_shapes_for_body(self._goal_body)

    def _contacts(self) -> tuple[tuple[str, ...], tuple[bool, bool, bool]]:
        """Kinds touched (within the bumper depth) and the left, right, front bumpers."""
        bits = self._collider.bits
        pose = (self.x, self.y, self.heading)
        with_goal = None if self.holding else self._goal_xy
        touching = bits(*pose, rb.INFLATED, with_goal)
        if not touching:
            return (), (False, False, False)
        left, right, front = (bool(bits(*pose, b, with_goal)) for b in rb.BUMPERS)
        return kinds(touching), (left, right, front)

    # --- gripper -----------------------------------------------------------------
    def _goal_in_robot_frame(self) -> tuple[float, float]:
        gx, gy = self.goal_xy
        return rb.to_robot_frame(self.x, self.y, self.heading, gx, gy)

    def _beams(self) -> tuple[bool, bool]:
        gx, gy = self._goal_in_robot_frame()
        r = self.arena.goal.radius
        inside = abs(gy) <= rb.PADDLE_GAP * (1.0 - self.closure) + 1e-9 or self.holding
        return tuple(inside and abs(gx - bx) < r for bx in rb.BEAM_X.values())  # type: ignore[return-value]

    def _actuate_gripper(self, command: str) -> bool:
        """Move the paddles one step; True when they close on the goal object (a grip)."""
        rate = 1.0 / self.cfg.gripper_steps
        if command == "open":
            self.closure = max(0.0, self.closure - rate)
            self.holding = False
        elif command == "close" and not self.holding:
            between = any(self._beams())
            target = min(1.0, self.closure + rate)
            if between and self.closure < self._contact_closure <= target:
                self.closure = self._contact_closure
                self.holding = True
                self._held_offset = self._goal_in_robot_frame()
                return True
            self.closure = target
        return False

    # --- sensing -----------------------------------------------------------------
    def _sense(self, stall: bool, contacts: tuple[str, ...], bumpers: tuple[bool, ...], gripped: bool) -> Raw:
        cfg = self.cfg
        gx, gy = self._goal_xy
        x, y = self.x, self.y
        place_rays(x, y, self.heading, self._local_sonar, self._sonar_rays)
        self._circles[0] = (gx, gy, self.arena.goal.radius)
        dist, _ = self._sonar_caster.cast(self._sonar_rays, cfg.sonar_range, self._circles, self._circle_ids)
        if cfg.sonar_noise_prop or cfg.sonar_noise_const:
            noise = dist * cfg.sonar_noise_prop * self.rng.uniform(-1.0, 1.0, 16)
            if cfg.sonar_noise_const:
                noise = noise + self.rng.normal(0.0, cfg.sonar_noise_const, 16)
            dist = np.clip(dist + noise, 0.0, cfg.sonar_range)
        sonar = tuple(dist.tolist())
        # Line-of-sight rays from the robot's centre to each landmark.
        targets = self._centers + [(gx, gy)]
        los_rows, los_r = [], []
        for tx, ty in targets:
            dx, dy = tx - x, ty - y
            r = math.hypot(dx, dy) or 1e-9
            los_rows.append((x, y, dx / r, dy / r))
            los_r.append(r)
        far = max(cfg.blob_range, cfg.fiducial_range)
        _, hit = self._los_caster.cast(np.array(los_rows), far, self._circles, self._circle_ids)
        seen = [h == lm[0] for h, lm in zip(hit.tolist(), self._landmarks)]
        fiducials, blobs = self._finders(seen, los_r, targets)
        return Raw(
            t=self.t,
            sim_time=self.t * cfg.dt * cfg.ticks_per_step,
            sonar=sonar,
            bumpers=bumpers,
            beams=self._beams(),
            gripper=self.closure,
            gripper_closed=self.holding or self.closure >= 1.0 - 1e-9,
            holding=self.holding,
            gripped=gripped,
            stall=stall,
            contacts=contacts,
            fiducials=fiducials,
            blobs=blobs,
            pose=(x, y, self.heading),
            goal=(gx, gy),
        )

    def _finders(
        self, seen: list[bool], dist: list[float], targets: list[tuple[float, float]]
    ) -> tuple[tuple[Fiducial, ...], tuple[Blob, ...]]:
        """Fiducial (goal only) and blob detections of the landmarks in line of sight."""
        cfg = self.cfg
        fiducials: tuple[Fiducial, ...] = ()
        blobs = []
        half_fov = math.radians(cfg.blob_fov_deg) / 2.0
        for k, (lid, colour, half, height) in enumerate(self._landmarks):
            if not seen[k]:
                continue
            rx, ry = rb.to_robot_frame(self.x, self.y, self.heading, *targets[k])
            r, bearing = dist[k], math.atan2(ry, rx)
            if (
                lid == self._goal_id
                and r <= cfg.fiducial_range
                and abs(bearing) <= math.radians(cfg.fiducial_fov_deg) / 2
            ):
                fiducials = (Fiducial(self.arena.goal.fiducial_id, rx, ry),)
            if r <= cfg.blob_range and abs(bearing) <= half_fov and r > 1e-6:
                width = min(cfg.blob_image_width, cfg.blob_image_width * 2 * math.atan(half / r) / (2 * half_fov))
                tall = min(cfg.blob_image_height, cfg.blob_image_height * 2 * math.atan(height / 2 / r) / _BLOB_VFOV)
                x_img = cfg.blob_image_width / 2 * (1.0 - bearing / half_fov)
                blobs.append(Blob(colour, width * tall, x_img))
        blobs.sort(key=lambda b: -b.area)
        return fiducials, tuple(blobs[:3])
