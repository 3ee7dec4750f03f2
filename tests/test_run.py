"""`curiobot run`: the summary, determinism, and clear errors for bad flags."""

from __future__ import annotations

import json
import os
import subprocess

import pytest

from curiobot.runner import TIMING_FIELDS
from tests.conftest import CURIOBOT, ROOT, run_cli


def summary(*args: str) -> dict:
    out = run_cli("run", *args, "--json")
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def untimed(s: dict) -> dict:
    return {k: v for k, v in s.items() if k not in TIMING_FIELDS}


def test_run_prints_the_summary_keys():
    s = summary("--scenario", "full", "--steps", "300", "--seed", "7")
    for key in ("steps", "collisions", "grips", "goal_reached", "goal_step", "final_pose", "steps_per_second"):
        assert key in s
    assert s["steps"] == 300 and isinstance(s["goal_reached"], bool) and len(s["final_pose"]) == 3


def test_same_seed_same_summary_and_another_seed_differs():
    a = summary("--scenario", "full", "--steps", "600", "--seed", "7")
    b = summary("--scenario", "full", "--steps", "600", "--seed", "7")
    c = summary("--scenario", "full", "--steps", "600", "--seed", "8")
    assert untimed(a) == untimed(b)
    assert untimed(a)["final_pose"] != untimed(c)["final_pose"]


@pytest.mark.parametrize(
    "args,words",
    [
        (["--steps", "0"], "must be at least 1"),
        (["--steps", "many"], "is not a whole number"),
        (["--seed", "-3"], "must be 0 or more"),
        (["--scenario", "moon"], "unknown scenario 'moon'"),
        (["--condition", "bored"], "invalid choice"),
    ],
)
def test_bad_flags_get_one_line_and_a_nonzero_exit(args, words):
    out = run_cli("run", *args)
    assert out.returncode == 2
    assert words in out.stderr and len(out.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "args,prog",
    [
        (["run", "--bogus"], "curiobot run"),
        (["secure", "show", "secure"], "curiobot secure show"),
        (["topic", "list", "--zz"], "curiobot topic list"),
    ],
)
def test_an_argument_nobody_takes_is_the_sub_commands_one_line_error(args, prog):
    out = run_cli(*args)
    assert out.returncode == 2
    assert out.stderr.strip() == f"{prog}: error: unrecognized arguments: {args[-1]}"


def test_a_missing_config_file_is_a_one_line_error(tmp_path):
    out = run_cli("run", "--config", str(tmp_path / "nope.toml"), "--steps", "5")
    assert out.returncode == 2 and "nope.toml" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_reach_goal_with_extrinsic_rewards_reaches_the_goal_and_repeats():
    a = summary("--scenario", "reach_goal", "--condition", "extrinsic", "--seed", "1")
    b = summary("--scenario", "reach_goal", "--condition", "extrinsic", "--seed", "1")
    assert a["goal_reached"] and a["goal_step"] == a["steps"] < 600
    assert untimed(a) == untimed(b)


@pytest.mark.parametrize("condition", ["intrinsic", "extrinsic", "interactive", "random", "max_error"])
def test_every_condition_runs_the_whole_loop(condition):
    s = summary("--scenario", "full", "--condition", condition, "--steps", "300", "--seed", "2")
    assert s["steps"] == 300 and s["condition"] == condition
    assert (s["greedy_fraction"] == 0.0) == (condition == "random")


BAD_SETTINGS = [
    # (--set SECTION.NAME=VALUE, what the one line must say)
    ("world.dt=1e308", "[world] dt = 1e+308: must lie in (0, 1]"),
    ("world.dt=-0.1", "dt = -0.1: must lie in (0, 1]"),
    ("world.dt=nan", "dt = nan: must lie in (0, 1]"),
    ("world.dt=inf", "dt = inf"),
    ("world.ticks_per_step=100000000", "ticks_per_step = 100000000: must lie in [1, 100]"),
    ("world.ticks_per_step=0", "ticks_per_step = 0: must lie in [1, 100]"),
    ("world.ticks_per_step=2.5", "expected int"),
    ("world.sonar_range=-1", "sonar_range = -1.0: must lie in (0, 100]"),
    ("world.sonar_noise_prop=3", "sonar_noise_prop = 3.0"),
    ("world.fiducial_fov_deg=720", "fiducial_fov_deg = 720.0"),
    ("world.blob_image_width=0", "blob_image_width = 0"),
    ("world.max_translational=0", "max_translational = 0.0"),
    ("world.wheel_omega=-24", "wheel_omega = -24.0"),
    ("world.gripper_steps=0", "gripper_steps = 0"),
    ("motivation.k=1e20", "expected int"),
    ("motivation.k=0", "k = 0: must lie in [1, 1,000]"),
    ("motivation.split_threshold=1", "split_threshold = 1"),
    ("motivation.theta=0", "theta = 0"),
    ("motivation.min_child_fraction=0.7", "min_child_fraction = 0.7: must lie in (0, 0.5]"),
    ("motivation.bins_translational=100", "bins_translational = 100: must lie in [1, 32]"),
    ("motivation.progress=fast", "[motivation.progress] kind = 'fast': must be 'paper', 'robust' or 'trend'"),
    ("motivation.progress.kind=fast", "[motivation.progress] kind = 'fast'"),
    ("motivation.progress.windows=3", "kind 'paper' takes no setting 'windows' (it takes: full_windows)"),
    ("motivation.expert=tree", "expert = 'tree': must be 'leaf' or 'cell'"),
    ("motivation.lp_z=-1", "kind 'paper' takes no setting 'z'"),  # the old flat name, moved to its table
    ("motivation.progress.kind.z=1", "expected SECTION.NAME or SECTION.TABLE.NAME"),
    ("motivation.unknown=1", "unknown setting 'unknown'"),
    ("rewards.phi=2.0", "[rewards] phi = 2.0: must lie in (0, 1]"),
    ("rewards.phi=0", "phi = 0.0"),
    ("rewards.history=0", "history = 0"),
    ("rewards.collision_penalty=5", "collision_penalty = 5.0: must lie in [-100, 0]"),
    ("rewards.alpha_tutor=-1", "alpha_tutor = -1.0"),
    ("rewards.fiducial_reward=yx", "fiducial_reward = 'yx': must be 'distance' or 'xy'"),
    ("action.epsilon=1.5", "[action] epsilon = 1.5: must lie in [0, 1]"),
    ("action.creep_speed=0", "creep_speed = 0.0"),
    ("action.hold=0", "[action.hold] steps = 0"),
    ("action.horizon=1", "[action.horizon] gamma = 1.0: must lie in [0, 1)"),
    ("action.safety=maybe", "[action.safety] kind = 'maybe'"),
    (
        "action.safety.reverse_creep=false",
        "[action.safety] reverse_creep = False: must be 'always', 'object' or 'never'",
    ),
    ("action.oracle_candidates=0", "oracle_candidates = 0"),
    ("tutor.attention=2", "[tutor] attention = 2.0: must lie in [0, 1]"),
    ("tutor.delay=-1", "delay = -1"),
    ("tutor.min_turn_deg=400", "min_turn_deg = 400.0"),
    ("run.robot=a/b", "robot id 'a/b'"),
    ("run.condition=bored", "unknown condition 'bored'"),
    ("nosection.x=1", "expected SECTION.NAME"),
]


@pytest.mark.parametrize("setting, words", BAD_SETTINGS, ids=[s for s, _ in BAD_SETTINGS])
def test_every_absurd_setting_is_one_line_naming_the_setting_value_and_range(setting, words):
    out = run_cli("run", "--set", setting, "--steps", "1")
    assert out.returncode == 2, out.stdout
    assert words in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert "Traceback" not in out.stderr


def test_the_same_ranges_hold_in_a_config_file(tmp_path):
    overlay = tmp_path / "bad.toml"
    overlay.write_text("[world]\ndt = 1e308\n")
    out = run_cli("run", "--config", str(overlay), "--steps", "1")
    assert out.returncode == 2 and out.stderr.strip().endswith("[world] dt = 1e+308: must lie in (0, 1]")


@pytest.mark.parametrize(
    "scenario, words",
    [
        ("robot = [9.0, 0.0, 0.0]", "the robot's start (9, 0) is outside the world two_rooms's floor"),
        ("robot = [1.8, 0.0, 0.0]", "overlaps obstacle obstacle_a"),
        ("robot = [0.05, 1.5, 0.0]", "overlaps wall"),
        ("robot = [-2.5, 0.1, 90.0]", "overlaps the goal object"),
        ("goal = [1.0, 1.2]", "the goal object (1, 1.2) overlaps obstacle obstacle_b"),
        ("goal = [-9.0, 0.0]", "the goal object (-9, 0) is outside"),
        ("robot = [nan, 0.0, 0.0]", "must be finite"),
        ("step_limit = 0", "step_limit = 0: must lie in [1, 10,000,000]"),
        ("goal_event = 'touch'", "goal_event = 'touch': must be 'grip' or 'beam'"),
    ],
)
def test_a_scenario_the_world_cannot_hold_is_one_line(tmp_path, scenario, words):
    path = tmp_path / "odd.toml"
    path.write_text(f"{scenario}\n")
    out = run_cli("run", "--scenario", str(path), "--steps", "1")
    assert out.returncode == 2, out.stdout
    assert words in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr


@pytest.mark.parametrize(
    "args, words",
    [
        (["up", "--port", "70000"], "above 65535"),
        (["up", "--trace"], "needs --mode lockstep"),
        (["up", "--secure", "sec", "--insecure"], "not allowed with argument --secure"),
        (["chaos", "--faults", "-1"], "count -1 must be 0 or more"),
        (["chaos", "--scenario", "nowhere"], "nowhere"),
        (["status", "--port", "0"], "must be at least 1"),
        (["tutor", "send", "1", "--timeout", "-1"], "cannot be negative"),
        (["service", "fusion", "--robot", "a/b"], "robot id 'a/b'"),
        (["tutor"], "needs a terminal"),
        (["status", "--connect", "garbage"], "must be <protocol>/<address>"),
        (["tutor", "send", "1", "--connect", "tcp/127.0.0.1"], "needs host:port"),
        (["service", "router", "--listen", "tcp/127.0.0.1:99999"], "port in 1..65535"),
        (["run", "--set", "motivation.k=3,5"], "one value here"),
        (["run", "--world", "atlantis"], "unknown world 'atlantis'"),
        (["secure", "rotate", "--dir", "/nonexistent/secure"], "curiobot secure init"),
    ],
)
def test_bad_command_line_values_are_one_line_errors(args, words):
    out = run_cli(*args, timeout=30)
    assert out.returncode == 2
    assert words in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_up_refuses_a_port_in_use_instead_of_joining_that_bus(tmp_path):
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        out = run_cli("up", "--port", str(port), "--run-dir", str(tmp_path / "run"), timeout=30)
    assert out.returncode == 2 and "in use" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()


def test_a_scenario_and_a_world_of_ones_own_run_by_path_in_process_and_as_a_set(tmp_path):
    from tests.conftest import ROOT, free_port

    world = (ROOT / "deploy" / "worlds" / "two_rooms.toml").read_text()
    (tmp_path / "worlds").mkdir()
    (tmp_path / "worlds" / "my_rooms.toml").write_text(world)
    scenario = (ROOT / "deploy" / "scenarios" / "reach_goal.toml").read_text()
    scenario = scenario.replace('name = "reach_goal"\n', "").replace(
        'world = "two_rooms"', 'world = "worlds/my_rooms.toml"'
    )
    path = tmp_path / "my_reach.toml"
    path.write_text(scenario)
    out = run_cli("run", "--scenario", str(path), "--steps", "40", "--json", "--seed", "2")
    assert out.returncode == 0, out.stderr
    mine = json.loads(out.stdout)
    theirs = json.loads(run_cli("run", "--scenario", "reach_goal", "--steps", "40", "--json", "--seed", "2").stdout)
    assert mine["scenario"] == "my_reach" and mine["final_pose"] == theirs["final_pose"]  # same world, same run
    up = run_cli(
        "up",
        "--mode",
        "lockstep",
        "--steps",
        "20",
        "--scenario",
        str(path),
        "--condition",
        "extrinsic",
        "--port",
        str(free_port()),
        "--run-dir",
        str(tmp_path / "run"),
        timeout=120,
    )
    assert up.returncode == 0, up.stdout[-2000:]
    assert json.loads((tmp_path / "run" / "world.json").read_text())["t"] == 20
    missing = run_cli("run", "--scenario", str(tmp_path / "nope.toml"))
    assert missing.returncode == 2 and "no such file" in missing.stderr
    (tmp_path / "bad_world.toml").write_text(scenario.replace("worlds/my_rooms.toml", "worlds/nope.toml"))
    bad = run_cli("run", "--scenario", str(tmp_path / "bad_world.toml"), "--steps", "5")
    assert bad.returncode == 2 and "world file" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_a_reader_that_left_the_pipe_is_no_error():
    """``curiobot run --json | head -c 0``: the reader has gone before anything is written,
    and the command ends quietly (no traceback, status 0), as ``cat`` into a closed pipe."""
    read, write = os.pipe()
    os.close(read)
    try:
        out = subprocess.run(
            [*CURIOBOT, "run", "--steps", "5", "--json"], stdout=write, stderr=subprocess.PIPE, text=True, cwd=ROOT
        )
    finally:
        os.close(write)
    assert (out.returncode, out.stderr) == (0, "")


def test_version_is_the_installed_packages():
    import importlib.metadata

    out = run_cli("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"curiobot {importlib.metadata.version('curiobot')}"


def test_each_module_of_the_command_table_registers_the_sub_commands_it_names():
    import argparse
    import importlib

    from curiobot import cli

    whole = cli.build_parser()
    chosen = next(a for a in whole._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert list(chosen) == ["run", *(name for names in cli.COMMANDS.values() for name in names)]
    for module, names in cli.COMMANDS.items():
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(module).register(sub)
        assert tuple(sub.choices) == names, module
        alone = cli.build_parser([names[0], "--help"])  # what a command line naming it builds
        only = next(a for a in alone._actions if isinstance(a, argparse._SubParsersAction)).choices
        assert list(only) == list(names)


def test_a_command_imports_only_its_own_module():
    """``curiobot run`` and a service's process load neither the benchmarks nor the tutor's
    screen (each command took every command's imports, 1.2 s, a process set eight times)."""
    probe = (
        "import sys\n"
        "from curiobot.cli import build_parser\n"
        "args = build_parser(sys.argv[1:]).parse_args(sys.argv[1:])\n"
        "loaded = {'curiobot.benchmarks.command', 'curiobot.commands.tutor', 'prompt_toolkit'} & set(sys.modules)\n"
        "print(args.command, sorted(loaded))\n"
    )
    for argv, said in ((["run", "--steps", "1"], "run []"), (["service", "fusion"], "service []")):
        out = subprocess.run([*CURIOBOT[:-2], "-c", probe, *argv], capture_output=True, text=True, cwd=ROOT)
        assert out.stdout.strip() == said, out.stderr
    out = run_cli("tutor", "send", "--help")  # and a command still has all it needs
    assert out.returncode == 0 and out.stdout.startswith("usage: curiobot tutor send")


def test_the_tally_counts_stalls_against_the_goal_object_apart():
    from curiobot.runner import Tally
    from curiobot.shared import messages as m

    tally = Tally()
    for t, stall, contacts in (
        (1, True, ("wall",)),
        (2, True, ("goal",)),
        (3, False, ("goal",)),
        (4, True, ("goal", "wall")),
    ):
        tally.on_raw(
            m.Raw(t=t, sim_time=0.1 * t, stall=stall, contacts=contacts, pose=(0.0, 0.0, 0.0), goal=(1.0, 0.0))
        )
    counts = tally.counts()
    assert (counts["stalled_steps"], counts["stalled_on_goal"]) == (3, 2)
    assert counts["near_obstacle_steps"] == 0  # no sonar readings: nothing near


def test_the_tally_counts_steps_near_an_obstacle_by_the_nearest_sonar():
    from curiobot.runner import NEAR_OBSTACLE, Tally
    from curiobot.shared import messages as m

    tally = Tally()
    for t, nearest in enumerate((5.0, NEAR_OBSTACLE + 0.01, NEAR_OBSTACLE - 0.01, 0.0)):
        sonar = (nearest,) + (4.0,) * 15
        tally.on_raw(m.Raw(t=t, sim_time=0.1 * t, sonar=sonar, pose=(0.0, 0.0, 0.0), goal=(1.0, 0.0)))
    assert tally.counts()["near_obstacle_steps"] == 2
