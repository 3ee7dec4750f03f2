"""Curiosity as a wrapper for any Box env, and the IAC agent, on classic control and the robot."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from curiobot.curious import DEFAULT_MOTIVATION, ActionCoder, CountBonus, CuriosityWrapper, IACAgent, ObservationCoder
from curiobot.env import PioneerEnv
from curiobot.services.motivation import Learner
from curiobot.shared.config import MotivationConfig


def test_the_wrappers_reward_is_the_learners_lp_for_the_same_stream():
    env = CuriosityWrapper(gymnasium.make("Pendulum-v1"), seed=4, extrinsic=False, weight=1.0, normalise=False)
    twin = Learner(sm_dim=4, s_dim=3, cfg=DEFAULT_MOTIVATION, seed=4)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(300):
        action = rng.uniform(-2, 2, 1).astype(np.float32)
        sm = np.concatenate([env.norm_obs(obs), env.norm_act(action)])
        obs, reward, _, _, info = env.step(action)
        expected = twin.observe(sm, env.norm_obs(obs))
        assert reward == expected.lp and info["lp"] == expected.lp and info["region"] == expected.region
        assert info["intrinsic"] == info["bonus"] == expected.lp


def test_the_env_reward_is_kept_and_lp_added():
    plain = gymnasium.make("Pendulum-v1")
    curious = CuriosityWrapper(gymnasium.make("Pendulum-v1"), weight=2.0, normalise=False)
    plain.reset(seed=0), curious.reset(seed=0)
    a = np.array([0.5], dtype=np.float32)
    _, r0, *_ = plain.step(a)
    _, r1, _, _, info = curious.step(a)
    assert r1 == pytest.approx(r0 + 2.0 * info["lp"])


@pytest.mark.parametrize("make", [lambda: gymnasium.make("Pendulum-v1"), lambda: PioneerEnv("reach_goal")])
def test_the_iac_agent_drives_any_box_env_within_its_bounds_and_the_learner_splits(make):
    env = CuriosityWrapper(make(), cfg=MotivationConfig(split_threshold=60), seed=0)
    agent = IACAgent(env, epsilon=0.3, seed=0)
    obs, _ = env.reset(seed=0)
    for _ in range(400):
        action = agent.act(obs)
        assert env.action_space.contains(action)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
    assert len(env.learner.regions()) > 1  # it explored enough to split


def test_unbounded_observations_take_running_bounds_and_discrete_actions_are_one_hot():
    env = CuriosityWrapper(gymnasium.make("CartPole-v1"), seed=0)  # velocities unbounded, Discrete(2)
    assert env.obs_coder.running.tolist() == [False, True, False, True]
    assert env.norm_act(0).tolist() == [1.0, 0.0] and env.norm_act(1).tolist() == [0.0, 1.0]
    agent = IACAgent(env, epsilon=0.3, seed=0)
    obs, _ = env.reset(seed=0)
    resets = 0
    for _ in range(300):
        action = agent.act(obs)
        assert env.action_space.contains(action)
        obs, _, terminated, truncated, info = env.step(action)
        assert np.all((0 <= env.norm_obs(obs)) & (env.norm_obs(obs) <= 1)) and np.isfinite(info["bonus"])
        if terminated or truncated:
            obs, _ = env.reset()
            resets += 1
    stats = env.obs_coder.stats
    assert stats.n == 1 + env.learner.steps + resets  # every observation seen once
    assert np.all(stats.std[[1, 3]] > 0)  # the running bounds have a width


def test_the_normalised_bonus_is_the_raw_one_over_the_running_std_of_its_discounted_sum():
    env = CountBonus(gymnasium.make("MountainCar-v0"), bins=10, weight=0.5, extrinsic=False, gamma=0.9)
    env.reset(seed=0)
    rng, returns, ret = np.random.default_rng(0), [], 0.0
    for _ in range(200):
        _, reward, _, _, info = env.step(int(rng.integers(3)))
        ret = 0.9 * ret + info["intrinsic"]
        returns.append(ret)
        std = np.std(returns)
        assert info["intrinsic"] == 1 / np.sqrt(info["visits"])
        assert reward == info["bonus"] == pytest.approx(0.5 * info["intrinsic"] / std if std > 1e-8 else 0.0)


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")  # the wrapper is what is checked
@pytest.mark.parametrize("wrap", [CuriosityWrapper, CountBonus])
@pytest.mark.parametrize("name", ["MountainCarContinuous-v0", "MountainCar-v0", "CartPole-v1"])
def test_a_wrapped_env_passes_check_env_and_a_seeded_reset_starts_afresh(wrap, name):
    env = wrap(gymnasium.make(name))
    check_env(env, skip_render_check=True)

    def run(seed: int | None) -> list[float]:
        env.reset(seed=seed)
        rewards = []
        for _ in range(100):
            _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            rewards.append(reward)
            if terminated or truncated:
                env.reset()
        return rewards

    env.action_space.seed(3)
    first = run(3)
    env.action_space.seed(3)
    assert run(3) == first  # a seeded reset forgets what was learnt
    env.action_space.seed(3)
    assert run(None) != first  # an unseeded one keeps it


def test_each_copy_of_a_vector_env_has_its_own_learner():
    envs = gymnasium.make_vec("MountainCar-v0", num_envs=2, vectorization_mode="sync", wrappers=[CuriosityWrapper])
    envs.reset(seed=0)
    for _ in range(50):
        envs.step(np.array([0, 2]))
    a, b = (e.learner for e in envs.envs)  # type: ignore[attr-defined]
    assert a is not b and a.steps == b.steps == 50


def test_unbounded_actions_other_spaces_and_bad_settings_are_refused_with_the_reason():
    box = gymnasium.spaces.Box(-np.inf, np.inf, (2,))
    with pytest.raises(ValueError, match="action space has unbounded"):
        ActionCoder(box)
    with pytest.raises(ValueError, match="1-d Box or Discrete"):
        ActionCoder(gymnasium.spaces.MultiBinary(3))
    with pytest.raises(ValueError, match="observation space must be a 1-d Box"):
        ObservationCoder(gymnasium.spaces.Discrete(4))
    with pytest.raises(ValueError, match="weight"):
        CuriosityWrapper(gymnasium.make("Pendulum-v1"), weight=-1)
    with pytest.raises(ValueError, match="gamma"):
        CountBonus(gymnasium.make("Pendulum-v1"), gamma=1.0)
    with pytest.raises(ValueError, match="epsilon"):
        IACAgent(CuriosityWrapper(gymnasium.make("Pendulum-v1")), epsilon=1.5)
