"""``curiobot/Pioneer-v0``: the simulated Pioneer P2-DX as a Gymnasium environment.

    import gymnasium as gym
    env = gym.make("curiobot.env:curiobot/Pioneer-v0", scenario="reach_goal")  # imports, registers
    # or: import curiobot.env, then gym.make("curiobot/Pioneer-v0", ...)
    obs, info = env.reset(seed=3)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

- observation: S(t), the 25 sensor values of ``curiobot.shared.layout`` in [0, 1] (float32);
- action: M(t) as the paper defines it, normalised to [0, 1]³ as the learner sees it —
  v from [-vmax, vmax], w from [-wmax, wmax], and the gripper by thirds: open below 1/3,
  none below 2/3, close above. A dimension the scenario does not let the robot use is
  pinned (v or w at 0, gripper none), as the action node pins it;
- reward: eq. 1's extrinsic events without LP — the collision penalty, grip reward and
  fiducial progress the reward hub computes with ``[rewards]`` (``reward="none"`` for 0:
  an agent brings its own);
- terminated at the scenario's goal event when the scenario ends there; truncated at its
  step limit; ``info``: step, pose (x, y in m, heading in rad), goal (the object's x, y),
  collision, grip, fiducial_seen, goal_reached (this step) and is_success (the goal event has
  happened in this episode).

``reset(seed=K)`` seeds the world and fusion exactly as ``curiobot run --seed K`` does, so
the same commands give the same trajectory as the in-process loop (tested). The ids of
``curiobot.GYM_IDS``: ``curiobot/Pioneer-v0`` (any scenario), one a scenario
(``PioneerReach-v0``, ``PioneerGrip-v0``, ``PioneerFull-v0``: the paper's fixed starts), and
the randomised ``PioneerReachRandom-v0`` and ``PioneerFullRandom-v0``, where the seed moves
the start and the object (``RANDOMISED``). ``settings={"section.name": value}`` passes any
setting through ``gymnasium.make``. ``render_mode="rgb_array"`` draws the arena, the path so
far, the robot and the object; ``"human"`` sends that frame to a Rerun viewer at every reset
and step.
"""

from __future__ import annotations

import math
import socket
import urllib.parse
import warnings
from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

import curiobot
from curiobot.registry import build
from curiobot.services.fusion.core import FusionCore
from curiobot.services.rewards.core import RewardsCore
from curiobot.services.world.core import WorldCore
from curiobot.shared.config import RunConfig, Scenario, WorldConfig
from curiobot.shared.events import goal_reached
from curiobot.shared.layout import MOTOR_NAMES, SENSOR_DIM, SENSOR_NAMES, denormalise_motor
from curiobot.shared.lazy import lazy_import
from curiobot.shared.loading import load_run_config
from curiobot.shared.messages import Learning, Percept, Raw
from curiobot.shared.worlds import OBSTACLE, footprint, load_arena

ENV_ID = "curiobot/Pioneer-v0"
REWARDS = ("extrinsic", "none")


def gripper_of(level: float) -> str:
    """The gripper command of a normalised level: open / none / close by thirds of [0, 1]."""
    return "open" if level < 1 / 3 else "none" if level < 2 / 3 else "close"


def command_of(action: Any, scenario: Scenario, world: WorldConfig) -> tuple[float, float, str]:
    """The command (v m/s, w rad/s, gripper) of a normalised M(t) in [0, 1]³ (clipped to it),
    with what the scenario forbids pinned (v or w at 0, the gripper none)."""
    a = np.clip(np.asarray(action, dtype=np.float64), 0.0, 1.0)
    v, rot, _ = denormalise_motor((a[0], a[1], 0.5), world.max_translational, world.max_rotational)
    gripper = gripper_of(float(a[2]))
    return (
        v if scenario.translational else 0.0,
        rot if scenario.rotational else 0.0,
        gripper if scenario.gripper else "none",
    )


class PioneerEnv(gymnasium.Env):
    """The Pioneer P2-DX in a scenario of the paper, one learning step a Gymnasium step.

    ``scenario``: ``full``, ``reach_goal`` or ``gripping`` (deploy/scenarios, or a scenario
    file); ``config``: overlays stacked on deploy/curiobot.toml, as ``--config`` takes them;
    ``settings``: ``{"section.name": value}`` on top, as ``--set`` takes them (e.g.
    ``{"world.start_jitter": 0.5}``); ``render_mode``: None, ``"rgb_array"`` or ``"human"`` (each
    frame to a Rerun viewer at ``viewer``, by default ``VIEWER``); ``reward``:
    ``"extrinsic"`` (eq. 1's extrinsic events) or ``"none"`` (always 0). Observations,
    actions, rewards and episode ends are as the module says; ``sensor_names`` and
    ``motor_names`` name the observation's and the action's dimensions. A ValueError names a
    bad ``render_mode``, ``reward`` or setting.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 2}
    sensor_names: tuple[str, ...] = SENSOR_NAMES
    """the observation's 25 dimensions, in order (``curiobot.shared.layout``)."""
    motor_names: tuple[str, ...] = MOTOR_NAMES
    """the action's 3 dimensions, in order: translational, rotational, gripper."""

    def __init__(
        self,
        scenario: str = "full",
        config: list[str] | None = None,
        render_mode: str | None = None,
        reward: str = "extrinsic",
        settings: Mapping[str, Any] | None = None,
        viewer: str | None = None,
    ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(
                f"render_mode {render_mode!r}: one of {', '.join(self.metadata['render_modes'])} (or None)"
            )
        if viewer is not None and render_mode != "human":
            raise ValueError("viewer is for render_mode='human'")
        self.viewer = viewer
        """``render_mode="human"``: the Rerun viewer's gRPC address each frame goes to (None:
        ``VIEWER``, where a viewer started with ``rerun`` listens). Frames sent while no
        viewer listens there are dropped, as Rerun drops them."""
        self._rec: Any = None
        if reward not in REWARDS:
            raise ValueError(f"reward {reward!r}: one of {', '.join(REWARDS)}")
        self.config, self.scenario_name, self.render_mode, self.reward_kind = config, scenario, render_mode, reward
        self.settings = dict(settings or {})
        self.cfg = self._config(0)  # a bad scenario or setting fails here, a ConfigError (a ValueError)
        self.observation_space = spaces.Box(0.0, 1.0, shape=(SENSOR_DIM,), dtype=np.float32)
        self.action_space = spaces.Box(0.0, 1.0, shape=(3,), dtype=np.float32)
        self._arena = load_arena(self.cfg.scenario.world)
        self._world: WorldCore | None = None
        self._path: list[tuple[float, float]] = []

    def _config(self, seed: int) -> RunConfig:
        return load_run_config(
            self.config, scenario=self.scenario_name, condition="extrinsic", seed=seed, settings=self.settings
        )

    # --- the Gymnasium API ------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """A new episode: the world and fusion seeded with ``seed`` as ``curiobot run --seed``
        seeds them (None: a seed drawn from the env's own generator), the robot at the
        scenario's start (moved by the ``[world]`` jitters when they are set, so the seed
        decides where). Returns S(0) and the info dict; ``options`` is not used."""
        super().reset(seed=seed)
        if seed is None:  # a seed from the env's own generator (itself seeded by the first reset)
            seed = int(self.np_random.integers(0, 2**31))
        self.cfg = self._config(seed)
        self._world = build("world", self.cfg).core
        self._fusion: FusionCore = build("fusion", self.cfg).core
        self._rewards = RewardsCore(self.cfg.rewards, self.cfg.world)
        raw = self._world.reset()
        self._succeeded = False
        self._path = [(raw.pose[0], raw.pose[1])]
        percept = self._percept(raw)
        self._score(percept)  # the first fiducial reading is the baseline of its progress
        self._show(raw.t)
        return self._obs(percept), self._info(raw, percept)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One learning step (``[world] ticks_per_step`` ticks) with the normalised M(t) in
        [0, 1]³ (clipped to it): (S(t+1), reward, terminated, truncated, info). RuntimeError
        before the first ``reset``."""
        if self._world is None:
            raise RuntimeError("call reset() before step()")
        sc = self.cfg.scenario
        raw = self._world.step(*command_of(action, sc, self.cfg.world))
        self._path.append((raw.pose[0], raw.pose[1]))
        percept = self._percept(raw)
        reward = self._score(percept)
        self._succeeded |= goal_reached(raw, sc.goal_event)
        terminated = bool(sc.end_at_goal and goal_reached(raw, sc.goal_event))
        truncated = bool(raw.t >= sc.step_limit and not terminated)
        self._show(raw.t)
        return self._obs(percept), reward, terminated, truncated, self._info(raw, percept)

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"`` an RGB image (height x width x 3, uint8) of the
        arena, the path so far and the robot; with ``"human"`` the same image goes to a
        Rerun viewer at every reset and step (needs curiobot[viz]), and this returns None;
        else None."""
        if self.render_mode == "rgb_array":
            return draw(self._arena, self._path, self._world, self.cfg)
        if self.render_mode == "human" and self._world is not None:
            self._show(self._world.t)
        return None

    def close(self) -> None:
        """Send the last frames to the viewer and let it go."""
        if self._rec:
            self._rec.flush()
            self._rec.disconnect()
            self._rec = None
        super().close()

    def _show(self, t: int) -> None:
        if self.render_mode != "human":
            return
        rr = lazy_import("rerun")
        if self._rec is None:
            viewer = self.viewer or VIEWER
            if not _listening(viewer):  # said once; the env runs on (Rerun would try for seconds at each flush)
                warnings.warn(
                    f"no Rerun viewer at {viewer}: render_mode='human' shows nothing (start one with `rerun`, "
                    "or pass viewer=ADDRESS)",
                    stacklevel=3,
                )
                self._rec = False
                return
            self._rec = rr.RecordingStream("curiobot-env", recording_id=f"{self.scenario_name}-{id(self):x}")
            self._rec.connect_grpc(viewer)
        if self._rec is False:
            return
        self._rec.set_time("step", sequence=t)
        self._rec.log("env/frame", rr.Image(draw(self._arena, self._path, self._world, self.cfg)))

    # --- the pieces ---------------------------------------------------------------
    def _percept(self, raw: Raw) -> Percept:
        [percept] = self._fusion.on_raw(raw)
        return percept

    def _score(self, percept: Percept) -> float:
        # the hub's own events (eq. 1's extrinsic part), with no region to credit (-1)
        out = self._rewards.step(percept, Learning(percept.t, -1, 0.0, 0.0, 0.0, 1))
        if self.reward_kind == "none":
            return 0.0
        return float(sum(ev.value for ev in out.events))

    @staticmethod
    def _obs(percept: Percept) -> np.ndarray:
        return np.asarray(percept.s, dtype=np.float32)

    def _info(self, raw: Raw, percept: Percept) -> dict[str, Any]:
        return {
            "step": raw.t,
            "pose": tuple(raw.pose),
            "goal": tuple(raw.goal),
            "collision": percept.collision,
            "grip": percept.grip,
            "fiducial_seen": percept.fiducial_seen,
            "goal_reached": percept.goal_reached,
            "is_success": self._succeeded,
        }


def _listening(url: str) -> bool:
    """Whether something accepts connections where ``url`` (a Rerun gRPC address) points."""
    where = urllib.parse.urlparse(url.removeprefix("rerun+"))
    try:
        with socket.create_connection((where.hostname or "127.0.0.1", where.port or 9876), timeout=0.5):
            return True
    except OSError:
        return False


VIEWER = "rerun+http://127.0.0.1:9876/proxy"
"""where ``render_mode="human"`` sends its frames by default: Rerun's viewer started with ``rerun``."""
WIDTH = 480
"""width of a rendered frame, pixels (the height follows the arena's aspect)."""
COLOURS = {"floor": (245, 245, 245), "wall": (77, 77, 77), "obstacle": (44, 160, 44), "path": (31, 119, 180)}
ROBOT_COLOUR, GOAL_COLOUR = (255, 127, 14), (214, 39, 40)


def _fill(image: np.ndarray, corners: Any, colour: tuple[int, int, int], to_px: Any) -> None:
    """Paint a convex polygon (world-frame corners) into ``image``, pixel centres inside it."""
    pts = np.array([to_px(x, y) for x, y in corners])
    h, w = image.shape[:2]
    x0, y0 = np.maximum(np.floor(pts.min(axis=0)).astype(int), 0)
    x1, y1 = np.minimum(np.ceil(pts.max(axis=0)).astype(int) + 1, (w, h))
    if x0 >= x1 or y0 >= y1:
        return
    xs, ys = np.meshgrid(np.arange(x0, x1) + 0.5, np.arange(y0, y1) + 0.5)
    inside = np.ones(xs.shape, dtype=bool)
    sign = 0.0
    for (ax, ay), (bx, by) in zip(pts, np.roll(pts, -1, axis=0)):
        cross = (bx - ax) * (ys - ay) - (by - ay) * (xs - ax)
        if sign == 0.0:  # the winding, from the polygon's centre
            cx, cy = pts.mean(axis=0)
            sign = 1.0 if (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) >= 0 else -1.0
        inside &= sign * cross >= 0
    image[y0:y1, x0:x1][inside] = colour


def draw(arena: Any, path: list[tuple[float, float]], world: WorldCore | None, cfg: RunConfig) -> np.ndarray:
    """The arena (walls grey, obstacles green), the path so far (blue), the robot's body
    (orange) and the goal object (red) as an RGB frame ``WIDTH`` pixels wide, drawn with
    numpy: a few milliseconds a frame (matplotlib managed 1.6-11 frames a second)."""
    xs = [x for b in arena.boxes for x, _ in b.corners]
    ys = [y for b in arena.boxes for _, y in b.corners]
    lo_x, hi_x, lo_y, hi_y = min(xs), max(xs), min(ys), max(ys)
    scale = (WIDTH - 1) / (hi_x - lo_x)
    height = int(round((hi_y - lo_y) * scale)) + 1
    image = np.empty((height, WIDTH, 3), dtype=np.uint8)
    image[:] = COLOURS["floor"]

    def to_px(x: float, y: float) -> tuple[float, float]:
        return (x - lo_x) * scale, (hi_y - y) * scale  # y up in the world, down in the image

    for box in arena.boxes:
        _fill(image, box.corners, COLOURS["obstacle" if box.kind == OBSTACLE else "wall"], to_px)
    if len(path) > 1:
        pts = np.array([to_px(x, y) for x, y in path])
        steps = np.maximum(np.ceil(np.abs(np.diff(pts, axis=0)).max(axis=1)).astype(int), 1)
        frac = np.concatenate([np.arange(n) / n for n in steps])
        seg = np.repeat(np.arange(len(steps)), steps)
        line = pts[seg] + (pts[seg + 1] - pts[seg]) * frac[:, None]
        px = np.clip(line.astype(int), 0, (WIDTH - 1, height - 1))
        image[px[:, 1], px[:, 0]] = COLOURS["path"]
    if world is not None:
        raw = world.sense()
        x, y, heading = raw.pose
        _fill(image, footprint((x, y, math.degrees(heading))), ROBOT_COLOUR, to_px)
        gx, gy = raw.goal
        r = max(arena.goal.radius, 3.0 / scale)  # at least a few pixels across
        ring = [(gx + r * math.cos(a), gy + r * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 12, endpoint=False)]
        _fill(image, ring, GOAL_COLOUR, to_px)
    return image


RANDOMISED: dict[str, Any] = {
    "world.start_jitter": 0.5,
    "world.heading_jitter": 180.0,
    "world.goal_jitter": 0.3,
    "world.sonar_noise_const": 0.01,
}
"""what the randomised ids set: the start up to 0.5 m and any heading away from the
scenario's, the object up to 0.3 m from its place, sonar noise of 1 cm (reach_goal's start
keeps its heading within 45 degrees, so the object can be in view): the ``...Random-v0`` ids
of ``curiobot.GYM_IDS``."""


def make(
    randomised: Mapping[str, Any] | None = None, settings: Mapping[str, Any] | None = None, **kw: Any
) -> PioneerEnv:
    """A ``PioneerEnv`` with the settings of a registered id under the caller's own
    (``settings`` given to ``gymnasium.make`` adds to the id's, it does not replace them)."""
    base = {**RANDOMISED, **randomised} if randomised is not None else {}
    return PioneerEnv(settings={**base, **(settings or {})}, **kw)


def register() -> None:
    """Register the ids of ``curiobot.GYM_IDS`` (on import of this module; ``curiobot/__init__``
    does it too when gymnasium came first: Gymnasium 1.x loads no plugin entry points, and
    importing gymnasium there would cost every command ~0.1 s)."""
    curiobot._register(gymnasium)


register()
