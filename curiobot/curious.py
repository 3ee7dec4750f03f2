"""Curiosity for any Gymnasium environment, and a count bonus to compare it with.

``CuriosityWrapper`` adds the learner's learning progress to the reward: at every step the
exemplar SM(t-1) = [observation, action], encoded in [0, 1] (below), is asked to predict the
next observation, the leaf region's memory-based expert is scored and taught
(``curiobot.services.motivation.Learner``: one value per region, by default trend LP over
regions of 50 exemplars, ``DEFAULT_MOTIVATION``), and the LP of that region after the
exemplar is the raw intrinsic reward. ``CountBonus`` is the
classic alternative: 1 / sqrt(n), n the visits to the observation's cell of a grid of
``bins`` per dimension.

**The bonus is normalised as RND's implementations do**: the raw intrinsic reward is divided
by a running standard deviation of its discounted sum (``gamma``), so the bonus is on a scale
of its own, whatever the env, and ``weight`` (default ``DEFAULT_WEIGHT``) is how much of it
joins the env's reward: ``reward = env's reward + weight * raw / std``. ``normalise=False``
adds ``weight * raw`` instead. ``info`` has ``intrinsic`` (raw) and ``bonus`` (what was added),
and the wrapper's own fields (the LP wrapper: ``region``, ``error``, ``lp``, ``split``).

**Encoding.** A bounded ``Box`` dimension is scaled by its bounds (clipped); an unbounded one
(infinite, or bounds wider than ``UNBOUNDED``) by running bounds: its running mean ± 5
running standard deviations (RND's observation normaliser, clipped at 5), so early exemplars
stay where they were put while the statistics settle. A ``Discrete(n)`` action is one-hot
(n dimensions); a 1-d ``Box`` action is scaled by its bounds, which must be finite. Other spaces
are refused with the reason.

**Across resets and copies.** ``reset()`` keeps everything: what the learner knows in one
episode it knows in the next, as the robot does across its runs. ``reset(seed=s)`` starts
afresh — a new learner seeded ``s``, new counts and normalisers — so a seeded reset is a
reproducible start (Gymnasium's ``check_env`` passes on a wrapped env). Each copy of a vector
env (``gymnasium.make_vec(..., wrappers=[CuriosityWrapper])``, SB3's ``make_vec_env(...,
wrapper_class=...)``) wraps its own env and has its own learner: copies do not share what
they learnt.

``IACAgent`` chooses actions as the paper's action selection does, in closed form: with
probability 1 - epsilon the leaf of highest LP among those whose observation box holds the
current observation (eq. 3 with no extrinsic terms), and an action inside that leaf's action
box (a uniform one; for a discrete action, one of those whose one-hot lies in the box);
otherwise a uniform action.

    import gymnasium as gym
    from curiobot.curious import CuriosityWrapper, IACAgent
    env = CuriosityWrapper(gym.make("Pendulum-v1"), seed=0)
    agent = IACAgent(env, seed=0)
    obs, info = env.reset(seed=0)
    for _ in range(500):
        obs, reward, terminated, truncated, info = env.step(agent.act(obs))

``curiobot bench exploration`` trains PPO with each bonus and with none on sparse-reward
tasks (``curiobot/benchmarks/exploration.py``).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from curiobot.services.motivation import Learner
from curiobot.shared.config import MotivationConfig, TrendProgress

DEFAULT_WEIGHT = 1.0
"""the normalised bonus's weight beside the env's reward (``weight``): chosen with ``curiobot
bench exploration --first-seed 100 --seeds 3`` (0.1 changed nothing; 1.0 let the count bonus
reach the goal), reported on seeds 0-9."""
DEFAULT_MOTIVATION = MotivationConfig(progress=TrendProgress(), split_threshold=50)
"""the wrapper's learner unless ``cfg`` says otherwise: trend LP (progress beyond its standard
error, plus optimism / sqrt(1 + n) for a little-tried region) over regions split at 50
exemplars — chosen with ``bench exploration`` on seeds 100-102 over IAC as published
(``MotivationConfig()``: 0 of 3 goals on MountainCarContinuous), trend LP at 250 (2 of 3) and
paper LP at 50 (2 of 3; trend at 50: 3 of 3, the highest coverage); reported on seeds 0-9."""
UNBOUNDED = 1e6
"""a Box dimension whose bounds are further apart than this is encoded by running bounds."""
CLIP = 5.0
"""running bounds: the running mean ± CLIP running standard deviations."""


class RunningMeanStd:
    """Mean and variance of a stream of values (or of vectors, per dimension), updated one
    value at a time (Welford's algorithm)."""

    def __init__(self, shape: tuple[int, ...] = ()) -> None:
        self.n = 0
        self.mean = np.zeros(shape)
        self._m2 = np.zeros(shape)

    def update(self, x: np.ndarray | float) -> None:
        x = np.asarray(x, dtype=np.float64)
        self.n += 1
        delta = x - self.mean
        self.mean = self.mean + delta / self.n
        self._m2 = self._m2 + delta * (x - self.mean)

    @property
    def std(self) -> np.ndarray:
        """The population standard deviation (0 before two values)."""
        return np.sqrt(self._m2 / self.n) if self.n > 1 else np.zeros_like(self.mean)


class ObservationCoder:
    """A 1-d ``Box`` observation encoded in [0, 1]: bounded dimensions by their bounds, the
    others by running bounds (see the module)."""

    def __init__(self, space: gymnasium.Space) -> None:
        if not isinstance(space, spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"the observation space must be a 1-d Box, not {space}")
        self.low, self.high = space.low.astype(np.float64), space.high.astype(np.float64)
        with np.errstate(invalid="ignore", over="ignore"):
            span = self.high - self.low
        self.running = ~(np.isfinite(self.low) & np.isfinite(self.high) & (span <= UNBOUNDED))
        """the dimensions encoded by running bounds."""
        self.dim = len(self.low)
        self.stats = RunningMeanStd((self.dim,))

    def see(self, obs: np.ndarray) -> np.ndarray:
        """Update the running bounds with an observation, then encode it."""
        if self.running.any():
            self.stats.update(np.asarray(obs, dtype=np.float64))
        return self.encode(obs)

    def encode(self, obs: np.ndarray) -> np.ndarray:
        """An observation in [0, 1] (clipped), by the bounds and running bounds as they are."""
        x = np.asarray(obs, dtype=np.float64)
        out = np.empty(self.dim)
        fixed = ~self.running
        out[fixed] = (x[fixed] - self.low[fixed]) / np.where(self.high > self.low, self.high - self.low, 1.0)[fixed]
        if self.running.any():
            std = self.stats.std[self.running]
            z = (x[self.running] - self.stats.mean[self.running]) / np.where(std > 0, std, 1.0)
            out[self.running] = (np.clip(z, -CLIP, CLIP) + CLIP) / (2 * CLIP)
        return np.clip(out, 0.0, 1.0)


class ActionCoder:
    """A 1-d ``Box`` action scaled by its bounds, or a ``Discrete`` one one-hot, in [0, 1]."""

    def __init__(self, space: gymnasium.Space) -> None:
        self.space = space
        if isinstance(space, spaces.Discrete):
            self.discrete, self.dim, self.start = True, int(space.n), int(space.start)
            self.low, self.high = np.zeros(self.dim), np.ones(self.dim)
        elif isinstance(space, spaces.Box) and len(space.shape) == 1:
            self.discrete, self.dim, self.start = False, space.shape[0], 0
            self.low, self.high = space.low.astype(np.float64), space.high.astype(np.float64)
            if not (np.all(np.isfinite(self.low)) and np.all(np.isfinite(self.high))):
                raise ValueError(f"the action space has unbounded dimensions ({space}): give it finite bounds")
        else:
            raise ValueError(f"the action space must be a 1-d Box or Discrete, not {space}")

    def encode(self, action: Any) -> np.ndarray:
        """The action in [0, 1]^dim: one-hot, or scaled by the bounds (clipped)."""
        if self.discrete:
            out = np.zeros(self.dim)
            out[int(np.asarray(action)) - self.start] = 1.0
            return out
        scaled = (np.asarray(action, np.float64) - self.low) / np.where(self.high > self.low, self.high - self.low, 1.0)
        return np.clip(scaled, 0.0, 1.0)

    def decode(self, u: np.ndarray) -> Any:
        """A Box action from a point of [0, 1]^dim (for a Discrete one use ``choose``)."""
        return (self.low + u * (self.high - self.low)).astype(self.space.dtype)


class IntrinsicBonus(gymnasium.Wrapper, gymnasium.utils.RecordConstructorArgs):
    """An env's reward plus a normalised intrinsic bonus (see the module); subclasses say what
    the raw bonus of a transition is (``raw``) and how to start afresh (``fresh``)."""

    def __init__(
        self,
        env: gymnasium.Env,
        seed: int = 0,
        weight: float = DEFAULT_WEIGHT,
        extrinsic: bool = True,
        normalise: bool = True,
        gamma: float = 0.99,
        **own: Any,
    ) -> None:
        """``weight``: of the bonus beside the env's reward; ``extrinsic``: keep the env's own
        reward; ``normalise``: divide the bonus by the running std of its discounted sum over
        ``gamma``; ``own``: a subclass's own arguments, recorded with these so gymnasium can
        rebuild the wrapper. ValueError for a space it cannot encode or a setting out of range."""
        gymnasium.utils.RecordConstructorArgs.__init__(
            self, seed=seed, weight=weight, extrinsic=extrinsic, normalise=normalise, gamma=gamma, **own
        )
        gymnasium.Wrapper.__init__(self, env)
        if not np.isfinite(weight) or weight < 0:
            raise ValueError(f"weight {weight} must be a finite number >= 0")
        if not 0.0 <= gamma < 1.0:
            raise ValueError(f"gamma {gamma} must lie in [0, 1)")
        self.obs_coder = ObservationCoder(env.observation_space)
        self.act_coder = ActionCoder(env.action_space)
        self.weight, self.extrinsic, self.normalise, self.gamma = weight, extrinsic, normalise, gamma
        self._last: np.ndarray | None = None
        self.fresh(seed)

    def fresh(self, seed: int) -> None:
        """Forget everything learnt: the bonus's own state (subclasses) and the normalisers."""
        self.obs_coder.stats = RunningMeanStd((self.obs_coder.dim,))
        self._returns = RunningMeanStd()
        self._return = 0.0

    def raw(self, sm: np.ndarray, s: np.ndarray) -> tuple[float, dict[str, Any]]:
        """The raw bonus of the transition from ``sm`` = [obs, action] to ``s`` (both encoded),
        and what goes into ``info``."""
        raise NotImplementedError

    def norm_obs(self, obs: np.ndarray) -> np.ndarray:
        """An observation encoded in [0, 1], as the bonus sees it (changes nothing)."""
        return self.obs_coder.encode(obs)

    def norm_act(self, action: Any) -> np.ndarray:
        """An action encoded in [0, 1] (one-hot for a discrete one), as the bonus sees it."""
        return self.act_coder.encode(action)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the wrapped env (``kwargs`` passed on); with a ``seed``, start afresh."""
        if kwargs.get("seed") is not None:
            self.fresh(int(kwargs["seed"]))
        obs, info = self.env.reset(**kwargs)
        self._last = self.obs_coder.see(obs)
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the wrapped env; its reward (kept or not, ``extrinsic``) plus the weighted,
        normalised bonus. RuntimeError before the first ``reset``."""
        if self._last is None:
            raise RuntimeError("call reset() before step()")
        obs, reward, terminated, truncated, info = self.env.step(action)
        s = self.obs_coder.see(obs)
        raw, extra = self.raw(np.concatenate([self._last, self.act_coder.encode(action)]), s)
        self._last = s
        bonus = self.weight * self._scaled(raw)
        info = {**info, **extra, "intrinsic": raw, "bonus": bonus}
        return obs, (float(reward) if self.extrinsic else 0.0) + bonus, terminated, truncated, info

    def _scaled(self, raw: float) -> float:
        if not self.normalise:
            return raw
        self._return = self.gamma * self._return + raw
        self._returns.update(self._return)
        std = float(self._returns.std)
        return raw / std if std > 1e-8 else 0.0


class CuriosityWrapper(IntrinsicBonus):
    """Any env with a 1-d Box observation and a 1-d Box or Discrete action: its reward plus
    the learner's LP, normalised (see the module)."""

    def __init__(
        self,
        env: gymnasium.Env,
        cfg: MotivationConfig | None = None,
        seed: int = 0,
        weight: float = DEFAULT_WEIGHT,
        extrinsic: bool = True,
        normalise: bool = True,
        gamma: float = 0.99,
    ) -> None:
        """``cfg``: the learner's settings (``DEFAULT_MOTIVATION`` by default;
        ``MotivationConfig()`` is IAC as published); the rest as ``IntrinsicBonus``."""
        self.cfg = cfg or DEFAULT_MOTIVATION
        super().__init__(env, seed, weight, extrinsic, normalise, gamma, cfg=cfg)

    def fresh(self, seed: int) -> None:
        """A new learner seeded ``seed`` (and new normalisers)."""
        super().fresh(seed)
        n_obs = self.obs_coder.dim
        self.learner = Learner(sm_dim=n_obs + self.act_coder.dim, s_dim=n_obs, cfg=self.cfg, seed=seed)

    def raw(self, sm: np.ndarray, s: np.ndarray) -> tuple[float, dict[str, Any]]:
        """The LP of the exemplar's region once the learner has learnt it (eq. 2)."""
        o = self.learner.observe(sm, s)
        return o.lp, {"region": o.region, "error": o.error, "lp": o.lp, "split": o.split is not None}


class CountBonus(IntrinsicBonus):
    """Any env the LP wrapper takes: its reward plus 1 / sqrt(n) for the n-th visit to the next
    observation's cell (``bins`` equal cells per encoded dimension), normalised (the module)."""

    def __init__(
        self,
        env: gymnasium.Env,
        bins: int = 20,
        seed: int = 0,
        weight: float = DEFAULT_WEIGHT,
        extrinsic: bool = True,
        normalise: bool = True,
        gamma: float = 0.99,
    ) -> None:
        if bins < 1:
            raise ValueError(f"bins {bins} must be at least 1")
        self.bins = bins
        super().__init__(env, seed, weight, extrinsic, normalise, gamma, bins=bins)

    def fresh(self, seed: int) -> None:
        """No visits counted (and new normalisers)."""
        super().fresh(seed)
        self.counts: dict[tuple[int, ...], int] = {}

    def cell(self, s: np.ndarray) -> tuple[int, ...]:
        """The grid cell of an encoded observation."""
        return tuple(np.minimum((s * self.bins).astype(int), self.bins - 1).tolist())

    def raw(self, sm: np.ndarray, s: np.ndarray) -> tuple[float, dict[str, Any]]:
        """1 / sqrt(n), n the visits to the next observation's cell, this one included."""
        cell = self.cell(s)
        n = self.counts[cell] = self.counts.get(cell, 0) + 1
        return 1.0 / np.sqrt(n), {"visits": n}


class IACAgent:
    """The paper's action selection for a ``CuriosityWrapper``ed env: eq. 3, epsilon-greedy."""

    def __init__(self, env: CuriosityWrapper, epsilon: float = 0.3, seed: int = 0) -> None:
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"epsilon {epsilon} must lie in [0, 1]")
        self.env, self.epsilon = env, epsilon
        self.rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray) -> Any:
        """An action for this observation, within the env's action space."""
        env, coder = self.env, self.env.act_coder
        n_obs = env.obs_coder.dim
        lo, hi = np.zeros(coder.dim), np.ones(coder.dim)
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
        if coder.discrete:  # the actions whose one-hot lies in the box (all of them if none does)
            eye = np.eye(coder.dim)
            inside = np.flatnonzero(np.all((lo <= eye) & (eye <= hi), axis=1))
            choices = inside if len(inside) else np.arange(coder.dim)
            return np.int64(coder.start + int(self.rng.choice(choices)))
        return coder.decode(lo + self.rng.random(coder.dim) * (hi - lo))
