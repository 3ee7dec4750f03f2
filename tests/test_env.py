"""``curiobot/Pioneer-v0``: a Gymnasium environment that passes Gymnasium's own checker."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import curiobot.env  # noqa: F401 (registers the id)
from curiobot.env import ENV_ID, PioneerEnv, gripper_of
from curiobot.registry import build
from curiobot.shared.config import load_run_config
from curiobot.shared.layout import denormalise_motor


@pytest.mark.parametrize("scenario", ["full", "gripping", "reach_goal"])
def test_gymnasiums_checker_passes_in_every_scenario(scenario):
    env = gymnasium.make(f"curiobot.env:{ENV_ID}", scenario=scenario)
    check_env(env.unwrapped, skip_render_check=True)


def test_an_episode_is_the_loops_world_and_fusion_for_the_same_seed_and_commands():
    rng = np.random.default_rng(0)
    actions = rng.choice([0.0, 0.25, 0.5, 0.75, 1.0], size=(60, 3)).astype(np.float32)
    env = PioneerEnv(scenario="full")
    obs, _ = env.reset(seed=7)
    cfg = load_run_config(scenario="full", condition="extrinsic", seed=7)
    world, fusion = build("world", cfg).core, build("fusion", cfg).core  # as `curiobot run --seed 7`
    [percept] = fusion.on_raw(world.reset())
    assert obs.tolist() == pytest.approx(list(percept.s))
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        v, w, _ = denormalise_motor((a[0], a[1], 0.5), cfg.world.max_translational, cfg.world.max_rotational)
        raw = world.step(v, w, gripper_of(float(a[2])))
        [percept] = fusion.on_raw(raw)
        assert info["pose"] == tuple(raw.pose) and obs.tolist() == pytest.approx(list(percept.s))
        assert obs.dtype == np.float32 and env.observation_space.contains(obs)


def test_same_seed_same_episode_and_the_scenario_pins_what_it_forbids():
    a, b = PioneerEnv("gripping"), PioneerEnv("gripping")
    a.reset(seed=1), b.reset(seed=1)
    for _ in range(20):
        act = a.action_space.sample()
        assert a.step(act)[4]["pose"] == b.step(act)[4]["pose"]
    x0, y0, _ = a.step(np.array([1.0, 0.5, 0.5], dtype=np.float32))[4]["pose"]
    x1, y1, _ = a.step(np.array([1.0, 0.5, 0.5], dtype=np.float32))[4]["pose"]
    assert (x0, y0) == (x1, y1)  # gripping: no translation, full speed ahead does nothing


def test_rewards_come_from_the_hub_and_rgb_array_draws_the_world():
    env = gymnasium.make(ENV_ID, scenario="reach_goal", render_mode="rgb_array")
    env.reset(seed=0)
    total = 0.0
    for _ in range(30):
        _, reward, terminated, truncated, _ = env.step(np.array([1.0, 0.5, 0.5], dtype=np.float32))
        total += reward
        if terminated or truncated:
            break
    assert total != 0.0  # driving at the object: fiducial progress
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8 and frame.std() > 0
    silent = gymnasium.make(ENV_ID, scenario="reach_goal", reward="none")
    silent.reset(seed=0)
    assert silent.step(np.array([1.0, 0.5, 0.5], dtype=np.float32))[1] == 0.0


def test_bad_arguments_say_what_is_wrong():
    with pytest.raises(ValueError, match="render_mode 'human'"):
        PioneerEnv(render_mode="human")
    with pytest.raises(ValueError, match="reward 'lp'"):
        PioneerEnv(reward="lp")
