"""Curiosity for any Gymnasium environment with ``Box`` observations and actions.

``CuriosityWrapper`` adds the learner's learning progress to the reward: at every step the
exemplar SM(t-1) = [observation, action] (each normalised to [0, 1] by its space's bounds)
is asked to predict the next observation, the leaf region's memory-based expert is scored
and taught (``curiobot.services.motivation.Learner``, IAC as published: one value per region), and
the LP of that region after the exemplar (eq. 2) is the intrinsic reward; ``info`` says
the region, the error and the LP.

``IACAgent`` chooses actions as the paper's action selection does, in closed form: with
probability 1 - epsilon the leaf of highest LP among those whose observation box holds the
current observation (eq. 3 with no extrinsic terms), and a uniform action inside that
leaf's action box; otherwise a uniform action.

    import gymnasium as gym
    from curiobot.curious import CuriosityWrapper, IACAgent
    env = CuriosityWrapper(gym.make("Pendulum-v1"), seed=0)
    agent = IACAgent(env, seed=0)
    obs, info = env.reset(seed=0)
    for _ in range(500):
        obs, reward, terminated, truncated, info = env.step(agent.act(obs))
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from curiobot.services.motivation import Learner
from curiobot.shared.config import MotivationConfig


def _bounds(space: gymnasium.Space, what: str) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(space, spaces.Box) or len(space.shape) != 1:
        raise ValueError(f"the {what} space must be a 1-d Box, not {space}")
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise ValueError(f"the {what} space has unbounded dimensions ({space}): give it finite bounds")
    return low, high


class CuriosityWrapper(gymnasium.Wrapper):
    """Any env with bounded 1-d Box spaces, its reward plus the learner's LP (see the module)."""

    def __init__(
        self,
        env: gymnasium.Env,
        cfg: MotivationConfig | None = None,
        seed: int = 0,
        scale: float = 1.0,
        extrinsic: bool = True,
    ) -> None:
        """``scale``: weight of LP in the reward; ``extrinsic``: keep the env's own reward."""
        super().__init__(env)
        self.obs_low, self.obs_high = _bounds(env.observation_space, "observation")
        self.act_low, self.act_high = _bounds(env.action_space, "action")
        n_obs, n_act = len(self.obs_low), len(self.act_low)
        self.learner = Learner(sm_dim=n_obs + n_act, s_dim=n_obs, cfg=cfg or MotivationConfig(), seed=seed)
        self.scale, self.extrinsic = scale, extrinsic
        self._last: np.ndarray | None = None

    def norm_obs(self, obs: np.ndarray) -> np.ndarray:
        """An observation scaled to [0, 1] by its space's bounds (clipped), as the learner sees it."""
        return np.clip((np.asarray(obs, np.float64) - self.obs_low) / (self.obs_high - self.obs_low), 0.0, 1.0)

    def norm_act(self, action: np.ndarray) -> np.ndarray:
        """An action scaled to [0, 1] by its space's bounds (clipped), as the learner sees it."""
        return np.clip((np.asarray(action, np.float64) - self.act_low) / (self.act_high - self.act_low), 0.0, 1.0)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the wrapped env (``kwargs`` passed on). The learner is kept: what it learnt in
        one episode it knows in the next, as the robot does across its runs."""
        obs, info = self.env.reset(**kwargs)
        self._last = self.norm_obs(obs)
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the wrapped env, teach the learner {SM(t-1), S(t)}, and return its reward (kept
        or not, ``extrinsic``) plus ``scale`` x the LP of the exemplar's region; ``info`` gains
        region, error, lp and split. RuntimeError before the first ``reset``."""
        if self._last is None:
            raise RuntimeError("call reset() before step()")
        obs, reward, terminated, truncated, info = self.env.step(action)
        s = self.norm_obs(obs)
        o = self.learner.observe(np.concatenate([self._last, self.norm_act(action)]), s)
        self._last = s
        info = {**info, "region": o.region, "error": o.error, "lp": o.lp, "split": o.split is not None}
        total = (float(reward) if self.extrinsic else 0.0) + self.scale * o.lp
        return obs, total, terminated, truncated, info


class IACAgent:
    """The paper's action selection for a ``CuriosityWrapper``ed env: eq. 3, epsilon-greedy."""

    def __init__(self, env: CuriosityWrapper, epsilon: float = 0.3, seed: int = 0) -> None:
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"epsilon {epsilon} must lie in [0, 1]")
        self.env, self.epsilon = env, epsilon
        self.rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """An action for this observation, within the env's action bounds."""
        env = self.env
        n_obs = len(env.obs_low)
        lo, hi = np.zeros(len(env.act_low)), np.ones(len(env.act_low))
        if self.rng.random() >= self.epsilon:
            s = env.norm_obs(obs)
            holding = [
                r
                for r in env.learner.regions()
                if np.all(np.asarray(r.lower[:n_obs]) <= s) and np.all(s <= np.asarray(r.upper[:n_obs]))
            ]
            if holding:
                best = max(holding, key=lambda r: (r.lp, -r.id))  # eq. 3: the highest LP (ties: oldest)
                lo = np.clip(np.asarray(best.lower[n_obs:]), 0.0, 1.0)
                hi = np.clip(np.asarray(best.upper[n_obs:]), 0.0, 1.0)
        u = lo + self.rng.random(len(lo)) * (hi - lo)
        action = env.act_low + u * (env.act_high - env.act_low)
        return action.astype(env.action_space.dtype)
