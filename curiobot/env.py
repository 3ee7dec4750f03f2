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
  step limit; ``info``: step, pose, collision, grip, fiducial seen, goal.

``reset(seed=K)`` seeds the world and fusion exactly as ``curiobot run --seed K`` does, so
the same commands give the same trajectory as the in-process loop (tested).
``render_mode="rgb_array"`` draws the arena, the path so far and the robot.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from curiobot.registry import build
from curiobot.services.fusion.core import FusionCore
from curiobot.services.recorder.plots import pyplot
from curiobot.services.rewards.core import RewardsCore
from curiobot.services.world.core import WorldCore
from curiobot.shared.config import RunConfig, load_run_config
from curiobot.shared.events import goal_reached
from curiobot.shared.layout import SENSOR_DIM, denormalise_motor
from curiobot.shared.messages import Learning, Percept, Raw
from curiobot.shared.worlds import OBSTACLE, load_arena

ENV_ID = "curiobot/Pioneer-v0"
REWARDS = ("extrinsic", "none")


def gripper_of(level: float) -> str:
    """The gripper command of a normalised level: open / none / close by thirds of [0, 1]."""
    return "open" if level < 1 / 3 else "none" if level < 2 / 3 else "close"


class PioneerEnv(gymnasium.Env):
    """The Pioneer P2-DX in a scenario of the paper, one learning step a Gymnasium step.

    ``scenario``: ``full``, ``reach_goal`` or ``gripping`` (deploy/scenarios, or a scenario
    file); ``config``: overlays stacked on deploy/curiobot.toml, as ``--config`` takes them;
    ``render_mode``: None or ``"rgb_array"``; ``reward``: ``"extrinsic"`` (eq. 1's extrinsic
    events) or ``"none"`` (always 0). Observations, actions, rewards and episode ends are as
    the module says; a ValueError names a bad ``render_mode`` or ``reward``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        scenario: str = "full",
        config: list[str] | None = None,
        render_mode: str | None = None,
        reward: str = "extrinsic",
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: only 'rgb_array' (or None)")
        if reward not in REWARDS:
            raise ValueError(f"reward {reward!r}: one of {', '.join(REWARDS)}")
        self.config, self.scenario_name, self.render_mode, self.reward_kind = config, scenario, render_mode, reward
        self.cfg = self._config(0)
        self.observation_space = spaces.Box(0.0, 1.0, shape=(SENSOR_DIM,), dtype=np.float32)
        self.action_space = spaces.Box(0.0, 1.0, shape=(3,), dtype=np.float32)
        self._arena = load_arena(self.cfg.scenario.world)
        self._world: WorldCore | None = None
        self._path: list[tuple[float, float]] = []

    def _config(self, seed: int) -> RunConfig:
        return load_run_config(self.config, scenario=self.scenario_name, condition="extrinsic", seed=seed)

    # --- the Gymnasium API ------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """A new episode: the world and fusion seeded with ``seed`` as ``curiobot run --seed``
        seeds them (None: a seed drawn from the env's own generator), the robot at the
        scenario's start. Returns S(0) and the info dict; ``options`` is not used."""
        super().reset(seed=seed)
        if seed is None:  # a seed from the env's own generator (itself seeded by the first reset)
            seed = int(self.np_random.integers(0, 2**31))
        self.cfg = self._config(seed)
        self._world = build("world", self.cfg).core
        self._fusion: FusionCore = build("fusion", self.cfg).core
        self._rewards = RewardsCore(self.cfg.rewards, self.cfg.world)
        raw = self._world.reset()
        self._path = [(raw.pose[0], raw.pose[1])]
        percept = self._percept(raw)
        self._score(percept)  # the first fiducial reading is the baseline of its progress
        return self._obs(percept), self._info(raw, percept)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One learning step (``[world] ticks_per_step`` ticks) with the normalised M(t) in
        [0, 1]³ (clipped to it): (S(t+1), reward, terminated, truncated, info). RuntimeError
        before the first ``reset``."""
        if self._world is None:
            raise RuntimeError("call reset() before step()")
        a = np.clip(np.asarray(action, dtype=np.float64), 0.0, 1.0)
        sc, w = self.cfg.scenario, self.cfg.world
        v, rot, _ = denormalise_motor((a[0], a[1], 0.5), w.max_translational, w.max_rotational)
        gripper = gripper_of(float(a[2]))
        if not sc.translational:
            v = 0.0
        if not sc.rotational:
            rot = 0.0
        if not sc.gripper:
            gripper = "none"
        raw = self._world.step(v, rot, gripper)
        self._path.append((raw.pose[0], raw.pose[1]))
        percept = self._percept(raw)
        reward = self._score(percept)
        terminated = bool(sc.end_at_goal and goal_reached(raw, sc.goal_event))
        truncated = bool(raw.t >= sc.step_limit and not terminated)
        return self._obs(percept), reward, terminated, truncated, self._info(raw, percept)

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"`` an RGB image (height x width x 3, uint8) of the
        arena, the path so far and the robot; else None."""
        if self.render_mode != "rgb_array":
            return None
        return draw(self._arena, self._path, self._world, self.cfg)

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

    @staticmethod
    def _info(raw: Raw, percept: Percept) -> dict[str, Any]:
        return {
            "step": raw.t,
            "pose": tuple(raw.pose),
            "collision": percept.collision,
            "grip": percept.grip,
            "fiducial_seen": percept.fiducial_seen,
            "goal_reached": percept.goal_reached,
        }


def draw(arena: Any, path: list[tuple[float, float]], world: WorldCore | None, cfg: RunConfig) -> np.ndarray:
    """The arena, the path so far and the robot, as the report's path plot draws them."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4), dpi=80)
    for box in arena.boxes:
        xs, ys = zip(*box.corners)
        ax.fill(xs, ys, color="tab:green" if box.kind == OBSTACLE else "0.3", alpha=0.8)
    if path:
        xs, ys = zip(*path)
        ax.plot(xs, ys, color="tab:blue", lw=0.8)
        ax.plot(xs[-1], ys[-1], "o", color="tab:orange", ms=6)
    if world is not None:
        gx, gy = world.sense().goal
        ax.plot(gx, gy, "*", color="tab:red", ms=10)
    ax.set_aspect("equal")
    ax.set_axis_off()
    fig.tight_layout()
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()
    plt.close(fig)
    return image


def register() -> None:
    """Register ``curiobot/Pioneer-v0`` (on import of this module; ``curiobot/__init__`` does
    it too when gymnasium came first: Gymnasium 1.x loads no plugin entry points, and
    importing gymnasium there would cost every command ~0.1 s)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(ENV_ID, entry_point="curiobot.env:PioneerEnv")


register()
