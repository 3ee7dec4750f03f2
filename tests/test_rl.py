"""Stable-Baselines3's PPO, unmodified, trains on the Pioneer env and on a curiosity-wrapped one;
the exploration bench's pieces (tracker, intervals) on their own."""

from __future__ import annotations

import argparse

import gymnasium
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.logger import Logger

import curiobot.env  # noqa: F401 (registers the ids)
from curiobot.benchmarks import exploration
from curiobot.curious import CountBonus, CuriosityWrapper

pytestmark = pytest.mark.integration  # torch and real PPO updates: seconds, not milliseconds


def quiet(model: PPO) -> PPO:
    """No logger output: SB3's default one made an empty /tmp/SB3-<time> folder a run."""
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def _params(model: PPO) -> np.ndarray:
    return torch.nn.utils.parameters_to_vector(model.policy.parameters()).detach().numpy().copy()


@pytest.mark.parametrize("wrap", [None, CuriosityWrapper])
def test_ppo_trains_a_few_thousand_steps_on_the_pioneer_env(wrap):
    torch.set_num_threads(1)
    env = gymnasium.make("curiobot/PioneerReachRandom-v0")
    if wrap is not None:
        env = wrap(env, seed=0)
    sb3_check_env(env, warn=False)
    model = quiet(PPO("MlpPolicy", env, n_steps=512, batch_size=64, n_epochs=2, seed=0, device="cpu"))
    before = _params(model)
    model.learn(total_timesteps=2048)
    assert model.num_timesteps == 2048
    assert not np.allclose(before, _params(model))  # four updates moved the policy
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action)


def test_the_same_seed_trains_the_same_policy_with_a_bonus():
    torch.set_num_threads(1)

    def trained() -> np.ndarray:
        env = CountBonus(gymnasium.make("MountainCar-v0"))
        model = quiet(PPO("MlpPolicy", env, n_steps=256, batch_size=64, n_epochs=2, seed=5, device="cpu"))
        model.learn(total_timesteps=512)
        return _params(model)

    assert np.array_equal(trained(), trained())


def test_the_bench_runs_every_cell_and_reports_intervals(capsys):
    args = argparse.Namespace(steps=600, seeds=1, first_seed=7, weight=0.5, workers=1, json=True)
    figures = exploration.bench_exploration(args)
    runs = figures["runs"]
    assert [(r["task"], r["bonus"]) for r in runs] == [
        (task, bonus) for task in exploration.TASKS for bonus in exploration.BONUSES
    ]
    assert all(r["seed"] == 7 and 0 < r["coverage"] <= 1 for r in runs)
    assert figures["seeds"] == "7-7" and figures["weight"] == 0.5
    assert "goal 0/1 [0.00, 0.79]" in figures["MountainCar-v0 none"]  # 600 random-ish steps never get there
    assert "exploration 6/6" in capsys.readouterr().err


def test_the_tracker_counts_cells_and_the_first_goal():
    tracker = exploration.Tracker(gymnasium.make("MountainCar-v0"))
    tracker.reset(seed=0)
    assert len(tracker.cells) == 1 and tracker.coverage == 1 / exploration.GRID**2
    tracker.unwrapped.state = np.array([0.49, 0.05])  # one push from the flag
    _, _, terminated, _, _ = tracker.step(2)
    assert terminated and tracker.first_goal == 1 and tracker.episodes == 1


def test_wilson_and_the_bootstrap_bracket_the_estimate():
    assert exploration.wilson(0, 10)[0] == 0.0 and exploration.wilson(10, 10)[1] == 1.0
    lo, hi = exploration.wilson(3, 10)
    assert lo < 0.3 < hi
    lo, hi = exploration.bootstrap_mean([0.1, 0.2, 0.3, 0.4])
    assert lo < 0.25 < hi
    assert exploration.bootstrap_mean([0.5] * 5) == (0.5, 0.5)
