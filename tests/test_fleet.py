"""A fleet of robots on one router (``up --robots``): the programs, run directories, seeds and
users it is made of, and a real fleet whose every robot ends as its own ``curiobot run``, in
which one robot's user cannot put on another robot's keys."""

from __future__ import annotations

import json
import os
import signal
import time

import pytest

from curiobot import registry
from curiobot.commands.procset import fleet_ids, process_set, stop_phases, supervisor_conf
from curiobot.commands.secure import add_users
from curiobot.commands.supervisor import Supervisor
from curiobot.services.world.snapshot import Checkpoint
from curiobot.shared import messages as m
from curiobot.shared.bus import open_zenoh_bus
from curiobot.shared.config import ConfigError
from curiobot.shared.loading import load_run_config
from curiobot.shared.secure import access_control, login_of, read_credentials, role_of, write_credentials
from tests.conftest import free_port, run_cli
from tests.procset import ProcessSet, leftover_processes
from tests.test_procset import recorded_steps, rerun_verify


def test_a_fleet_is_a_count_or_ids_and_a_bad_one_is_refused_in_one_line():
    assert fleet_ids("3") == ["r0", "r1", "r2"]
    assert fleet_ids(" alpha, beta-2 ,c_3") == ["alpha", "beta-2", "c_3"]
    for bad, said in [
        ("0", "a fleet has 1 to 64 robots"),
        ("65", "a fleet has 1 to 64 robots"),
        ("a,b,a", "names a robot twice"),
        ("a/b", "robot id 'a/b' must be"),
        ("a,,b", "robot id '' must be"),
        ("-x", "robot id '-x' must be"),
        ("r.1", "robot id 'r.1' must be"),
    ]:
        with pytest.raises(ConfigError, match=said):
            fleet_ids(bad)


def test_a_fleet_has_one_router_and_each_robots_programs_under_its_id(tmp_path):
    cfg = load_run_config(scenario="full", condition="intrinsic")
    programs = process_set(cfg, False, "host", robots=["r0", "r1"])
    assert [p.name for p in programs] == [
        "router",
        "r0-recorder",
        "r1-recorder",
        "r0-world+fusion+motivation+rewards+action",
        "r1-world+fusion+motivation+rewards+action",
    ]
    assert stop_phases(p.name for p in programs) == [
        ["r0-world+fusion+motivation+rewards+action", "r1-world+fusion+motivation+rewards+action"],
        ["r0-recorder", "r1-recorder"],
        ["router"],
    ]
    split = process_set(cfg, False, None, robots=["a", "b"])
    flags = {"a": ["--seed", "5"], "b": ["--seed", "6"]}
    conf = supervisor_conf(tmp_path, split, flags, 7447, live_port=9000, live_robot="b")
    sections = {block.split("]")[0]: block for block in conf.split("[program:")[1:]}  # program name -> its lines
    assert sorted(sections) == sorted(p.name for p in split)
    world_b = sections["b-world"]
    assert f"--run-dir {tmp_path / 'b'} --robot b --seed 6" in world_b
    assert f"stdout_logfile={tmp_path / 'b' / 'logs' / 'world.log'}" in world_b
    waits = [w.split()[0] for w in world_b.split("--wait-for ")[1:]]
    assert sorted(waits) == ["action", "fusion", "motivation", "recorder", "rewards"]  # its own robot's, each once
    assert "--live-port 9000" in sections["b-recorder"] and "--live-port" not in sections["a-recorder"]
    router = sections["router"].split("command=")[1].splitlines()[0].split()
    assert router[router.index("--run-dir") + 1] == str(tmp_path) and "--robot" not in router  # the fleet's one


def test_a_fleets_users_put_on_their_own_robots_keys_alone(tmp_path):
    users = registry.fleet_users(["r0", "r1"])
    assert "r0.action" in users and "r1.tutor" in users and "action" not in users
    assert {"router", "person", "observer"} <= set(users)
    assert role_of("r0.action") == ("r0", "action") and role_of("action") == ("*", "action")
    acl = registry.access_list(users)
    rules = {r["id"]: r for r in acl["rules"]}
    assert rules["put-r0.action"]["key_exprs"] == ["curiobot/r0/motor"]
    assert rules["alive-r0.action"]["key_exprs"] == ["curiobot/r0/alive/action"]
    assert rules["put-r1.tutor"]["key_exprs"] == ["curiobot/r1/tutor/reward/tutor", "curiobot/r1/tutor/seen"]
    assert rules["answer-r1.motivation"]["key_exprs"] == ["curiobot/r1/regions"]
    assert rules["put-person"]["key_exprs"] == ["curiobot/*/tutor/reward/person"]  # a tutor of every robot
    # a one-robot set is as it was: its users put on every robot id's keys
    assert access_control({"action": ("motor",)}, {})["rules"][-1]["key_exprs"] == ["curiobot/*/motor"]
    write_credentials(tmp_path, users)
    assert login_of(tmp_path, "r1", "action") == "r1.action"
    assert login_of(tmp_path, "r1", "observer") == "observer"
    write_credentials(tmp_path, registry.USERS)
    assert login_of(tmp_path, "p2dx", "action") == "action"


def test_secure_init_makes_a_fleets_users_and_up_adds_those_a_directory_lacks(tmp_path):
    done = run_cli("secure", "init", "--dir", str(tmp_path / "fleet"), "--robots", "2")
    assert done.returncode == 0, done.stderr
    assert set(read_credentials(tmp_path / "fleet")) == set(registry.fleet_users(["r0", "r1"]))
    assert "curiobot up --robots 2 --secure" in done.stdout
    bad = run_cli("secure", "init", "--dir", str(tmp_path / "bad"), "--robots", "a/b")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "robot id 'a/b'" in bad.stderr
    one = tmp_path / "one"
    one.mkdir()
    write_credentials(one, registry.USERS)
    before = read_credentials(one)
    added = add_users(one, registry.fleet_users(["r0"]))
    assert added == [f"r0.{s.name}" for s in registry.SPECS if s.needs_bus]
    after = read_credentials(one)
    assert {u: after[u] for u in before} == before  # every password kept
    assert add_users(one, registry.fleet_users(["r0"])) == []  # nothing more to add


def test_the_tools_ask_which_robot_of_a_fleet_in_one_line(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "run.json").write_text(json.dumps({"robots": ["r0", "r1"], "run_id": "x"}) + "\n")
    (run_dir / "endpoint").write_text(f"tcp/127.0.0.1:{free_port()}\n")
    for command in (("topic", "list"), ("tutor", "send", "0.5"), ("topic", "echo", "percept")):
        out = run_cli(*command, "--run-dir", str(run_dir))
        assert out.returncode == 2, (command, out.stderr)
        assert (
            out.stderr.strip()
            .splitlines()[-1]
            .endswith("error: the set runs a fleet (r0, r1): choose a robot with --robot ID")
        ), (command, out.stderr)


def test_up_refuses_a_bad_fleet_in_one_line(tmp_path):
    for flags, said in [
        (("--robots", "a,a"), "--robots 'a,a' names a robot twice"),
        (("--robots", "2", "--mode", "lockstep", "--trace"), "--trace follows one robot's steps"),
        (("--robots", "2", "--view-robot", "r1"), "--view-robot chooses the robot of a fleet's live view"),
        (("--robots", "2", "--view", "--view-robot", "r7"), "--view-robot 'r7' is not in the fleet (r0, r1)"),
    ]:
        out = run_cli("up", *flags, "--port", str(free_port()), "--run-dir", str(tmp_path / "run"))
        assert out.returncode == 2, (flags, out.stderr)
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and said in lines[0], (flags, lines)
        assert not (tmp_path / "run").exists()


FLEET = ["r0", "r1", "r2"]


def robot_step(ps: ProcessSet, robot: str) -> int:
    snap = Checkpoint(ps.run_dir / robot / "world.json").load()
    return snap["t"] if snap else -1


@pytest.mark.integration
def test_a_fleet_of_three_on_one_router_ends_as_three_runs_and_no_robot_puts_on_anothers_keys(tmp_path):
    """Three robots in lock-step on one router, secured: each ends exactly as ``curiobot run``
    with its own seed (the final pose, every step recorded once, collisions and the scripted
    tutor's rewards counted alike), also r1 after a kill -9 of its motivation. Meanwhile robot
    r0's action user puts a motor command on r1's key and on its own: the router passes the
    second and drops the first; and ``status`` reports every robot."""
    args = ("--steps", "400", "--scenario", "full", "--condition", "interactive", "--seed", "7")
    ps = ProcessSet(tmp_path, "--mode", "lockstep", "--tutor", "auto", "--robots", ",".join(FLEET), *args)
    try:
        deadline = time.monotonic() + 90
        while robot_step(ps, "r1") < 100:
            assert ps.proc.poll() is None and time.monotonic() < deadline, ps.output()
            time.sleep(0.1)
        os.kill(Supervisor(ps.run_dir).call("getProcessInfo", "r1-motivation")["pid"], signal.SIGKILL)
        secure = ps.secure
        assert secure is not None
        users = read_credentials(secure)
        assert {"r0.action", "r2.recorder"} <= set(users) and "action" not in users  # each robot its own users
        heard: dict[str, list[m.Motor]] = {"r0": [], "r1": []}
        observers = []
        for robot in heard:
            observers.append(bus := open_zenoh_bus(robot, connect=[ps.endpoint], wait=10, secure=secure))
            bus.on_arrival(m.Motor, lambda msg, got=heard[robot]: got.append(msg))
        time.sleep(0.5)  # the subscriptions reach the router
        far = 10**9  # a step no robot reaches: the services' step windows refuse it
        forger = {}
        for robot in ("r1", "r0"):  # on r1's key first: were it passed, it would come first
            forger[robot] = open_zenoh_bus(
                robot, connect=[ps.endpoint], secure=secure, user="action", login="r0.action"
            )
            forger[robot].publish(m.Motor(t=far, translational=0.1, rotational=0.0))
        deadline = time.monotonic() + 10
        while not any(msg.t == far for msg in heard["r0"]) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert any(msg.t == far for msg in heard["r0"]), "r0's own user was not let put on r0's motor key"
        assert not any(msg.t == far for msg in heard["r1"]), "r0's action user put on r1's motor key"
        assert any(msg.t < far for msg in heard["r1"])  # r1's own action is heard there
        status = json.loads(run_cli("status", "--run-dir", str(ps.run_dir), "--json").stdout)
        assert sorted(status["robots"]) == FLEET
        assert all("world" in s["alive"] for s in status["robots"].values())
        for bus in [*observers, *forger.values()]:
            bus.close()
        assert ps.wait(240) == 0, ps.output()
    finally:
        ps.kill()
    assert "exited: r1-motivation (terminated by SIGKILL" in (ps.run_dir / "logs" / "supervisord.log").read_text()
    fleet = json.loads((ps.run_dir / "summary.json").read_text())
    assert fleet["ended"] == "complete" and sorted(fleet["robots"]) == FLEET
    poses = set()
    for i, robot in enumerate(FLEET):
        folder = ps.run_dir / robot
        assert json.loads((folder / "run.json").read_text())["seed"] == 7 + i
        inproc = json.loads(run_cli("run", *args[:-1], str(7 + i), "--json").stdout)
        world = json.loads((folder / "world.json").read_text())
        assert world["t"] == inproc["steps"] == 400
        assert [round(v, 6) for v in world["pose"]] == inproc["final_pose"], robot
        poses.add(tuple(inproc["final_pose"]))
        assert rerun_verify(folder / "recording.rrd").returncode == 0
        assert recorded_steps(folder / "recording.rrd") == list(range(401)), robot
        summary = json.loads(run_cli("report", str(folder / "recording.rrd"), "--json").stdout)
        assert (summary["collisions"], summary["tutor_rewards_sent"]) == (inproc["collisions"], inproc["tutor_rewards"])
        assert fleet["robots"][robot]["collisions"] == inproc["collisions"]
        assert json.loads((folder / "summary.json").read_text())["steps"] == 400
    assert len(poses) == 3  # three seeds, three runs
    table = ps.output().split("curiobot up: stopping services")[1].splitlines()
    assert table[1].split() == FLEET  # the summary: a column a robot
    assert leftover_processes(str(ps.run_dir)) == []
