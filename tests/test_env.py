"""``curiobot/Pioneer-v0``: a Gymnasium environment that passes Gymnasium's own checker."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import curiobot
import curiobot.env  # noqa: F401 (registers the ids)
from curiobot.env import ENV_ID, PioneerEnv, gripper_of
from curiobot.registry import build
from curiobot.shared.layout import denormalise_motor
from curiobot.shared.loading import load_run_config


@pytest.mark.parametrize("scenario", ["full", "gripping", "reach_goal"])
def test_gymnasiums_checker_passes_in_every_scenario(scenario):
    env = gymnasium.make(f"curiobot.env:{ENV_ID}", scenario=scenario)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", sorted(curiobot.GYM_IDS))
def test_gymnasiums_checker_passes_on_every_registered_id(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped)
    assert len(env.unwrapped.sensor_names) == env.observation_space.shape[0] == 25
    assert env.unwrapped.motor_names == ("translational", "rotational", "gripper")


def test_a_seed_moves_the_start_only_in_the_randomised_ids():
    for env_id, varies in (("curiobot/PioneerFull-v0", False), ("curiobot/PioneerFullRandom-v0", True)):
        env = gymnasium.make(env_id)
        starts = [(env.reset(seed=seed)[1]["pose"], env.unwrapped._world.goal_xy) for seed in (3, 4, 3)]
        assert starts[0] == starts[2]  # the same seed, the same start
        assert (starts[0] != starts[1]) == varies
    world = gymnasium.make("curiobot/PioneerFullRandom-v0").unwrapped
    world.reset(seed=5)
    x, y, _ = world._world.sense().pose
    assert abs(x - 3.2) <= 0.5 and abs(y) <= 0.5  # within the jitter of full's start


def test_settings_pass_through_make_and_add_to_the_ids_own():
    env = gymnasium.make("curiobot/PioneerFullRandom-v0", settings={"world.sonar_noise_const": 0.0}).unwrapped
    assert env.cfg.world.sonar_noise_const == 0.0 and env.cfg.world.start_jitter == 0.5
    plain = gymnasium.make(ENV_ID, scenario="reach_goal", settings={"rewards.alpha_collision": 0.5}).unwrapped
    assert plain.cfg.rewards.alpha_collision == 0.5
    with pytest.raises(ValueError, match=r"\[world\] start_jitter = 9.0: must lie in \[0, 5\]"):
        gymnasium.make(ENV_ID, settings={"world.start_jitter": 9.0})


def test_driving_straight_ahead_solves_reach_goal_but_not_its_randomised_id():
    forward = np.array([1.0, 0.5, 0.5], dtype=np.float32)
    solved = {}
    for env_id in ("curiobot/PioneerReach-v0", "curiobot/PioneerReachRandom-v0"):
        env, wins = gymnasium.make(env_id), 0
        for seed in range(10):
            _, info = env.reset(seed=seed)
            assert info["is_success"] is False
            terminated = truncated = False
            while not (terminated or truncated):
                _, _, terminated, truncated, info = env.step(forward)
            wins += info["is_success"]
            assert info["is_success"] == terminated  # reach_goal ends at its goal
        solved[env_id] = wins
    assert solved["curiobot/PioneerReach-v0"] == 10 and solved["curiobot/PioneerReachRandom-v0"] <= 3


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
    from curiobot.env import GOAL_COLOUR, ROBOT_COLOUR

    colours = {tuple(c) for c in frame.reshape(-1, 3)}
    assert ROBOT_COLOUR in colours and GOAL_COLOUR in colours  # the robot and the object are drawn
    silent = gymnasium.make(ENV_ID, scenario="reach_goal", reward="none")
    silent.reset(seed=0)
    assert silent.step(np.array([1.0, 0.5, 0.5], dtype=np.float32))[1] == 0.0


def test_bad_arguments_say_what_is_wrong():
    with pytest.raises(ValueError, match="render_mode 'window'"):
        PioneerEnv(render_mode="window")
    with pytest.raises(ValueError, match="viewer is for render_mode='human'"):
        PioneerEnv(render_mode="rgb_array", viewer="rerun+http://127.0.0.1:9876/proxy")
    with pytest.raises(ValueError, match="reward 'lp'"):
        PioneerEnv(reward="lp")


@pytest.mark.integration
def test_human_mode_sends_every_frame_to_a_rerun_viewer(tmp_path):
    """A viewer stand-in: the rerun CLI hosting the gRPC server an SDK connects to and saving
    what comes, with no window."""
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from rerun.chunk import RrdReader

    from tests.conftest import free_port

    port, saved = free_port(), tmp_path / "frames.rrd"
    rerun = str(Path(sys.executable).parent / "rerun")
    server = subprocess.Popen([rerun, "--save", str(saved), "--bind", "127.0.0.1", "--port", str(port)])
    try:
        from curiobot.env import _listening

        deadline = time.monotonic() + 60
        while not _listening(f"rerun+http://127.0.0.1:{port}/proxy"):
            assert time.monotonic() < deadline and server.poll() is None, "the rerun server did not start"
            time.sleep(0.1)
        env = gymnasium.make(
            ENV_ID, scenario="reach_goal", render_mode="human", viewer=f"rerun+http://127.0.0.1:{port}/proxy"
        )
        env.reset(seed=0)
        for _ in range(5):
            env.step(np.array([1.0, 0.5, 0.5], dtype=np.float32))
        assert env.render() is None
        env.close()
    finally:
        server.send_signal(signal.SIGINT)
        server.wait(timeout=30)
    steps = set()
    for chunk in RrdReader(saved).stream():
        if str(chunk.entity_path).lstrip("/") == "env/frame":
            batch = chunk.to_record_batch()
            if "step" in batch.schema.names:
                steps.update(batch.column("step").to_pylist())
    assert steps == set(range(6))  # reset's frame and each step's


def test_human_mode_without_a_viewer_says_so_once_and_runs_on(recwarn):
    from tests.conftest import free_port

    env = PioneerEnv(scenario="reach_goal", render_mode="human", viewer=f"rerun+http://127.0.0.1:{free_port()}/proxy")
    env.reset(seed=0)
    env.step(np.array([1.0, 0.5, 0.5], dtype=np.float32))
    env.close()
    said = [str(w.message) for w in recwarn if "no Rerun viewer" in str(w.message)]
    assert len(said) == 1 and "start one with `rerun`" in said[0]
