"""Curiosity as a wrapper for any Box env, and the IAC agent, on classic control and the robot."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from curiobot.curious import CuriosityWrapper, IACAgent
from curiobot.env import PioneerEnv
from curiobot.services.motivation import Learner
from curiobot.shared.config import MotivationConfig


def test_the_wrappers_reward_is_the_learners_lp_for_the_same_stream():
    env = CuriosityWrapper(gymnasium.make("Pendulum-v1"), seed=4, extrinsic=False)
    twin = Learner(sm_dim=4, s_dim=3, cfg=MotivationConfig(), seed=4)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(300):
        action = rng.uniform(-2, 2, 1).astype(np.float32)
        sm = np.concatenate([env.norm_obs(obs), env.norm_act(action)])
        obs, reward, _, _, info = env.step(action)
        expected = twin.observe(sm, env.norm_obs(obs))
        assert reward == expected.lp and info["lp"] == expected.lp and info["region"] == expected.region


def test_the_env_reward_is_kept_and_lp_added():
    plain, curious = gymnasium.make("Pendulum-v1"), CuriosityWrapper(gymnasium.make("Pendulum-v1"), scale=2.0)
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


def test_unbounded_spaces_and_a_bad_epsilon_are_refused_with_the_reason():
    with pytest.raises(ValueError, match="unbounded"):
        CuriosityWrapper(gymnasium.make("CartPole-v1"))  # its velocities have no bounds (and a Discrete action)
    with pytest.raises(ValueError, match="epsilon"):
        IACAgent(CuriosityWrapper(gymnasium.make("Pendulum-v1")), epsilon=1.5)
