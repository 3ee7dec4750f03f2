"""The process set: real processes over real zenoh on loopback, under supervisord."""

from __future__ import annotations

import ast
import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest

from curiobot.commands import tracing
from curiobot.services.recorder import entities as E
from curiobot.services.recorder.reader import load
from curiobot.shared import messages as m
from tests.conftest import CURIOBOT, ROOT, free_port, run_cli
from tests.procset import (
    ProcessSet,
    fast_realtime_set,
    leftover_processes,
    view_processes_after_the_run,
)

pytestmark = pytest.mark.integration


def rerun_verify(path) -> subprocess.CompletedProcess:
    import sys
    from pathlib import Path

    return subprocess.run(
        [str(Path(sys.executable).parent / "rerun"), "rrd", "verify", str(path)], capture_output=True, text=True
    )


def test_lockstep_run_records_and_matches_the_in_process_run(tmp_path):
    # a world file of one's own and a --set reach every service of the set
    world_file = tmp_path / "my_world.toml"
    world_file.write_text((ROOT / "deploy" / "worlds" / "two_rooms.toml").read_text())
    own = ("--world", str(world_file), "--set", "motivation.k=5")
    ps = ProcessSet(
        tmp_path,
        "--mode",
        "lockstep",
        "--steps",
        "300",
        "--seed",
        "5",
        "--scenario",
        "full",
        "--condition",
        "intrinsic",
        "--progress-every",
        "0.5",
        *own,
        "--trace",  # traced: the breakdown of `bench zenoh`
    )
    try:
        assert ps.wait(120) == 0, ps.output()
    finally:
        ps.kill()
    # every process of the set traced its messages; the parts of a step add up to it
    services = {p.name.rsplit("-", 1)[0] for p in (ps.run_dir / "trace").glob("*.trace")}
    assert {"world", "fusion", "motivation", "rewards", "action", "recorder", "observer"} <= services
    traced = tracing.breakdown(tracing.load(ps.run_dir / "trace"))
    assert json.loads((ps.run_dir / "trace" / "breakdown.json").read_text()) == traced
    assert "curiobot up: where a step went" in ps.output()
    assert traced["steps"] >= 200
    assert abs(sum(traced["parts"].values()) - traced["step_ms_mean"]) < 0.01
    assert all(part >= 0 for stage in traced["stages"].values() for part in stage.values())
    assert min(stage["transport"] for stage in traced["stages"].values()) > 0
    rrd = ps.run_dir / "recording.rrd"
    assert rerun_verify(rrd).returncode == 0
    report = run_cli("report", str(rrd), "--json")
    assert report.returncode == 0, report.stderr
    summary = json.loads(report.stdout)
    assert summary["steps"] == 300 and summary["entities"] >= 12
    assert all((ps.run_dir / "report" / f).exists() for f in ("learning_progress.png", "rewards.png", "path.png"))
    for name in ("world", "fusion", "motivation", "rewards", "action", "recorder", "router"):
        assert (ps.run_dir / "logs" / f"{name}.log").exists()
    # the same seed in one process: the same trajectory, step for step at the end
    inproc = json.loads(
        run_cli(
            "run", "--steps", "300", "--seed", "5", "--scenario", "full", "--condition", "intrinsic", "--json", *own
        ).stdout
    )
    default = json.loads(
        run_cli(
            "run", "--steps", "300", "--seed", "5", "--scenario", "full", "--condition", "intrinsic", "--json"
        ).stdout
    )
    assert default["final_pose"] != inproc["final_pose"]  # k = 5 makes a difference the set must reproduce
    conf = (ps.run_dir / "supervisord.conf").read_text()
    assert f"--world {world_file}" in conf and "--set motivation.k=5" in conf
    world = json.loads((ps.run_dir / "world.json").read_text())
    assert world["t"] == 300
    assert [round(v, 6) for v in world["pose"]] == inproc["final_pose"]
    # `up` reports itself: progress lines while it runs, then the summary `run` prints
    out = ps.output()
    assert "curiobot up: step " in out and "steps/s" in out
    printed = dict(line.split(None, 1) for line in out.splitlines() if line.startswith("  ") and len(line.split()) == 2)
    for key in ("steps", "collisions", "grips", "regions", "splits", "stalled_steps", "greedy_fraction"):
        assert printed[key] == str(inproc[key]), key
    # and the recording, read offline, counts the same collisions and grips
    assert (summary["collisions"], summary["grips"]) == (inproc["collisions"], inproc["grips"])
    assert leftover_processes(str(ps.run_dir)) == []


def test_lockstep_with_the_scripted_tutor_is_the_in_process_run(tmp_path):
    """The tutor is not on the lock-step path (the world waits for motor only): the hub joins
    step t only with the tutor's verdict on raw(t), so every reward is credited at the step
    it is in one process, whatever the processes' timing."""
    args = ("--steps", "600", "--seed", "2", "--scenario", "full", "--condition", "interactive")
    ps = ProcessSet(tmp_path, "--mode", "lockstep", "--tutor", "auto", *args)
    try:
        assert ps.wait(180) == 0, ps.output()
    finally:
        ps.kill()
    inproc = json.loads(run_cli("run", *args, "--json").stdout)
    assert inproc["tutor_rewards"] > 20  # the tutor had a say
    world = json.loads((ps.run_dir / "world.json").read_text())
    assert [round(v, 6) for v in world["pose"]] == inproc["final_pose"]
    summary = json.loads(run_cli("report", str(ps.run_dir / "recording.rrd"), "--json").stdout)
    assert summary["collisions"] == inproc["collisions"]
    assert summary["tutor_rewards_sent"] == inproc["tutor_rewards"]
    # received and credited as the hub counted them (its acks), not the events of one path
    hub = hub_counts(ps.run_dir)
    assert summary["tutor_rewards_received"] == hub["tutor_received"] == inproc["tutor_rewards"]
    assert summary["tutor_rewards_credited"] == hub["tutor_credited"] > 20
    assert summary["tutor_rewards_refused"] == hub["tutor_refused"]


def hub_counts(run_dir: Path) -> dict:
    """The reward hub's own counts, from the line its node logs when it stops."""
    lines = [
        line for line in (run_dir / "logs" / "rewards.log").read_text().splitlines() if "rewards: stopped (" in line
    ]
    assert lines, "the hub did not log its stop"
    return ast.literal_eval(lines[-1].split("rewards: stopped (", 1)[1].rsplit(")", 1)[0])


def recorded_steps(path: Path) -> list[int]:
    """The steps of the robot's pose in a recording, in order (a step twice appears twice)."""
    return sorted(t for t, _ in load(path).points[E.ROBOT])


VICTIMS = ["world", "fusion", "motivation", "rewards", "action", "tutor", "recorder"]


STEADY = str(Path(__file__).resolve().parents[1] / "deploy" / "overlays" / "steady-body.toml")
CURIOUS = str(Path(__file__).resolve().parents[1] / "deploy" / "overlays" / "curious.toml")


@pytest.mark.parametrize(
    "victims, config",
    [
        (("world", "rewards", "recorder"), ()),
        (("fusion", "action"), ()),
        (("motivation", "tutor"), ()),
        (("action",), ("--config", STEADY)),
        (("motivation",), ("--config", CURIOUS)),
    ],
    ids=["world+rewards+recorder", "fusion+action", "motivation+tutor", "action-steady-body", "motivation-curious"],
)
def test_kill_9_of_a_service_at_a_random_step_loses_nothing(tmp_path, victims, config):
    """Killed at a seeded random step, every service comes back in the state of a never-killed
    one (the world from its checkpoint, the others by replaying their input journal), so the
    lock-step run ends exactly as the in-process run with the same seed, and the recording
    holds each step once. Under the steady body action also holds commands: the hold resumes;
    under the curious overlay motivation keeps trend LP's longer histories and a cell's expert.
    Several victims a run, each at its own step in a stretch of its own (the loop passes the
    next stretch only once the one before is back): a run each took the suite ~30 s a service."""

    import numpy as np

    stretch = 450 // len(victims)
    rng = np.random.default_rng(VICTIMS.index(victims[0]))
    steps = [100 + i * stretch + int(rng.integers(0, stretch - 20)) for i in range(len(victims))]
    args = ("--steps", "700", "--seed", "2", "--scenario", "full", "--condition", "interactive", *config)
    ps = ProcessSet(tmp_path, "--mode", "lockstep", "--tutor", "auto", *args)
    try:
        for victim, at in zip(victims, steps, strict=True):
            ps.wait_step(at)
            os.kill(ps.pid_of(victim), signal.SIGKILL)
        assert ps.wait(180) == 0, ps.output()
    finally:
        ps.kill()
    sup_log = (ps.run_dir / "logs" / "supervisord.log").read_text()
    for victim in victims:
        assert f"exited: {victim} (terminated by SIGKILL" in sup_log
    inproc = json.loads(run_cli("run", *args, "--json").stdout)
    world = json.loads((ps.run_dir / "world.json").read_text())
    assert world["t"] == inproc["steps"]
    assert [round(v, 6) for v in world["pose"]] == inproc["final_pose"], f"killed at steps {steps}"
    assert rerun_verify(ps.run_dir / "recording.rrd").returncode == 0
    assert recorded_steps(ps.run_dir / "recording.rrd") == list(range(inproc["steps"] + 1))  # each step once
    summary = json.loads(run_cli("report", str(ps.run_dir / "recording.rrd"), "--json").stdout)
    # and so every event: a lost step would lower these counts, a doubled one raise them
    assert (summary["collisions"], summary["tutor_rewards_sent"]) == (inproc["collisions"], inproc["tutor_rewards"])
    # and so does `up`'s own summary, though the restarted service sent its newest step again
    printed = dict(
        line.split(None, 1) for line in ps.output().splitlines() if line.startswith("  ") and len(line.split()) == 2
    )
    for key in ("steps", "collisions", "grips", "splits", "stalled_steps", "greedy_fraction", "tutor_rewards"):
        assert printed[key] == str(inproc[key]), key
    assert leftover_processes(str(ps.run_dir)) == []


@pytest.mark.parametrize(
    "victims", [("fusion", "rewards", "tutor"), ("motivation", "action", "recorder")], ids="+".join
)
def test_services_killed_after_their_checkpoints_replay_only_what_came_since(tmp_path, victims):
    """Each checkpoint of a core starts a new journal generation (motivation: its learner's
    file; the recorder: its state and its segment's length; the others:
    ``curiobot.shared.checkpoint``): killed late in a run, one after another (each once the one
    before has resumed), each service resumes from its checkpoint, replays only the records
    since, and the run still ends exactly as in one process, the recording holding every step
    once. Three victims a run: a run each took the suite 50 s a service."""
    import re

    from curiobot.shared.journal import Journal

    args = ("--steps", "3500", "--seed", "3", "--scenario", "full", "--condition", "interactive")
    ps = ProcessSet(tmp_path, "--mode", "lockstep", "--tutor", "auto", *args)
    try:
        ps.wait_step(1000, timeout=120)
        for victim in victims:
            checkpoint = ps.run_dir / ("motivation.npz" if victim == "motivation" else f"{victim}.ckpt")
            log_file = ps.run_dir / "logs" / f"{victim}.log"
            # kill just after the next checkpoint (one every 2 s; the set's speed decides how many
            # records a period holds: 2-5 a step, 700-3,500 at 170-350 steps/s)
            before = checkpoint.stat().st_mtime_ns if checkpoint.exists() else None
            deadline = time.monotonic() + 10
            while not checkpoint.exists() or checkpoint.stat().st_mtime_ns == before:
                assert ps.proc.poll() is None and time.monotonic() < deadline, ps.output()
                time.sleep(0.02)
            os.kill(ps.pid_of(victim), signal.SIGKILL)
            deadline = time.monotonic() + 30
            while "resumed from" not in log_file.read_text():  # back before the next is killed
                assert ps.proc.poll() is None and time.monotonic() < deadline, ps.output()
                time.sleep(0.05)
        assert ps.wait(180) == 0, ps.output()
    finally:
        ps.kill()
    for victim in victims:
        log = (ps.run_dir / "logs" / f"{victim}.log").read_text()
        resumed = re.search(
            r"resumed from \S+ \((?:(\d+) exemplars; )?journal generation (\d+), (\d+) records to replay", log
        )
        assert resumed is not None, log[-2000:]
        exemplars, generation, replayed = (int(g) if g else None for g in resumed.groups())
        # resumed from a checkpoint taken after step 1000, replaying only the records since: a
        # fraction of a second's, against 2,000-5,000 for the first 1,000 steps
        assert generation is not None and replayed is not None
        assert generation >= 1 and replayed < 500, log[-2000:]
        if victim == "motivation":
            assert exemplars is not None and exemplars >= 900, log[-2000:]
        # its step window restored with it, not left for the first message to set
        newest = re.search(r"newest step (\d+)\)", log)
        assert newest is not None and int(newest.group(1)) >= 1000, log[-2000:]
    inproc = json.loads(run_cli("run", *args, "--json").stdout)
    world = json.loads((ps.run_dir / "world.json").read_text())
    assert [round(v, 6) for v in world["pose"]] == inproc["final_pose"]
    assert rerun_verify(ps.run_dir / "recording.rrd").returncode == 0
    assert recorded_steps(ps.run_dir / "recording.rrd") == list(range(inproc["steps"] + 1))  # each step once
    summary = json.loads(run_cli("report", str(ps.run_dir / "recording.rrd"), "--json").stdout)
    assert (summary["collisions"], summary["tutor_rewards_sent"]) == (inproc["collisions"], inproc["tutor_rewards"])
    for name in ("fusion", "motivation", "rewards", "action", "tutor", "recorder"):  # every journal compacted
        journal = Journal(ps.run_dir / "journal" / f"{name}.bin")
        assert journal.generation >= 1 and journal.count < 3500, name
        journal.close()


def test_ctrl_c_stops_everything_within_3_seconds(tmp_path):
    ps = ProcessSet(tmp_path, "--mode", "realtime")
    try:
        ps.wait_step(20)
        start = time.monotonic()
        ps.proc.send_signal(signal.SIGINT)
        assert ps.wait(10) == 0
        elapsed = time.monotonic() - start
    finally:
        ps.kill()
    deadline = time.monotonic() + 2
    while leftover_processes(str(ps.run_dir)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert leftover_processes(str(ps.run_dir)) == []
    assert elapsed < 3.0
    assert rerun_verify(ps.run_dir / "recording.rrd").returncode == 0


def test_the_tutor_tool_changes_what_the_reward_hub_publishes(tmp_path):
    ps = ProcessSet(
        tmp_path, "--mode", "lockstep", "--steps", "100000", "--condition", "interactive", "--tutor", "person"
    )
    try:
        ps.wait_step(50)
        with ps.bus() as bus:
            tutor_events = []
            bus.subscribe(
                m.Rewards,
                lambda r: tutor_events.extend((r.t, r.region, r.bin, e.value) for e in r.events if e.kind == "tutor"),
            )
            time.sleep(0.5)
            sent = run_cli("tutor", "send", "3.25", "--note", "test", "--connect", ps.endpoint)
            assert sent.returncode == 0, sent.stderr
            assert "received by the hub" in sent.stdout
            deadline = time.monotonic() + 10
            while not tutor_events and time.monotonic() < deadline:
                bus.process(timeout=0.1)
            refused = run_cli("tutor", "send", "nan", "--connect", ps.endpoint)
            assert refused.returncode == 2 and "nothing sent" in refused.stderr
        # the ack names the step, region and bin that the hub's own reward event names
        said = re.search(r"credited to step (\d+), region (-?\d+), bin (\d+)", sent.stdout)
        assert said is not None, sent.stdout
        assert tutor_events == [(*map(int, said.groups()), 3.25)]
        down = run_cli("down", "--run-dir", str(ps.run_dir))
        assert down.returncode == 0
        assert ps.wait(30) == 0
    finally:
        ps.kill()
    # what `report` counts is what the hub counted
    summary = json.loads(run_cli("report", str(ps.run_dir / "recording.rrd"), "--json").stdout)
    hub = hub_counts(ps.run_dir)
    assert (summary["tutor_rewards_received"], summary["tutor_rewards_credited"]) == (1, 1)
    assert (hub["tutor_received"], hub["tutor_credited"]) == (1, 1)


def test_the_live_view_streams_while_the_run_goes_and_the_recording_stays_whole(tmp_path):

    from curiobot.commands.viewer import rerun_binary

    web, grpc = free_port(), free_port()
    ps = fast_realtime_set(tmp_path, "--view", "--web-port", str(web), "--grpc-port", str(grpc))
    client = None
    try:
        ps.wait_step(5)
        view = json.loads((ps.run_dir / "view.json").read_text())
        # no display here: the web viewer, on loopback, on the ports asked for, and how to reach them
        assert view["viewer"].startswith(f"http://127.0.0.1:{web}/") and f":{grpc}/proxy" in view["grpc"]
        assert f"ssh -L {web}:127.0.0.1:{web} -L {grpc}:127.0.0.1:{grpc}" in ps.output()
        live = tmp_path / "live.rrd"
        rerun = rerun_binary()
        client = subprocess.Popen(
            [rerun, "--save", str(live), "--bind", "127.0.0.1", "--port", str(free_port()), view["grpc"]],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        ps.wait_step(60)
        client.send_signal(signal.SIGINT)  # a second viewer that leaves while the run goes on
        client.wait(timeout=20)
        step_left = ps.step()
        assert step_left < 150  # the run was still going when the live client had its data
        seen = load(live).entities
        assert any(e.startswith("world/robot") for e in seen)
        assert any(e.startswith("motivation/lp/") for e in seen)
        assert any(e.startswith("rewards/events/") for e in seen)
        assert ps.wait(90) == 0, ps.output()
        assert view_processes_after_the_run(view["grpc"]) == []
    finally:
        if client is not None and client.poll() is None:
            client.kill()
        ps.kill()
    rrd = ps.run_dir / "recording.rrd"
    assert rerun_verify(rrd).returncode == 0
    summary = json.loads(run_cli("report", str(rrd), "--json").stdout)
    assert summary["steps"] == ps.step()  # every step, up to the run's end
    assert leftover_processes(str(ps.run_dir)) == []
    # real time sends a flush a step (a row a chunk); the recording is compacted at the end
    assert chunks(rrd) < 150


def chunks(rrd: Path) -> int:
    """How many chunks a recording holds (``rerun rrd stats``)."""
    from curiobot.commands.viewer import rerun_binary

    stats = subprocess.run([rerun_binary(), "rrd", "stats", str(rrd)], capture_output=True, text=True)
    return int(re.search(r"num_chunks = ([\d ]+)", stats.stdout).group(1).replace(" ", ""))


def test_a_1000_step_lockstep_recording_is_compact_and_whole(tmp_path):
    ps = ProcessSet(tmp_path, "--mode", "lockstep", "--steps", "1000", "--scenario", "gripping")
    try:
        assert ps.wait(180) == 0, ps.output()
    finally:
        ps.kill()
    rrd = ps.run_dir / "recording.rrd"
    assert rerun_verify(rrd).returncode == 0
    assert chunks(rrd) <= 300
    assert recorded_steps(rrd) == list(range(1001))  # every step once (the start's raw(0) too)


def test_topic_list_echo_and_hz_look_into_a_running_set(tmp_path):
    ps = fast_realtime_set(tmp_path, "--steps", "100000")
    try:
        ps.wait_step(5)
        where = ("--run-dir", str(ps.run_dir))  # found through the run directory, as status does
        listed = json.loads(run_cli("topic", "list", "--window", "1.5", "--json", *where, timeout=60).stdout)
        counts = {row["key"].rsplit("p2dx/", 1)[1]: row["messages"] for row in listed["keys"]}
        assert all(counts[k] > 0 for k in ("world/raw", "percept", "learning", "rewards", "motor"))
        assert counts["tutor/reward"] == 0 and "world" in listed["alive"]
        echo = run_cli("topic", "echo", "motor", "--count", "3", "--timeout", "30", *where, timeout=60)
        motors = [json.loads(line) for line in echo.stdout.splitlines()]
        assert len(motors) == 3 and all(mo["_type"] == "Motor" for mo in motors)
        assert [mo["t"] for mo in motors] == sorted({mo["t"] for mo in motors})
        hz = json.loads(run_cli("topic", "hz", "world/raw", "--window", "1.5", "--json", *where, timeout=60).stdout)
        assert hz["messages"] >= 2 and hz["rate"] > 0 and hz["steps"][1] > hz["steps"][0]
        bad = run_cli("topic", "echo", "bogus", *where, timeout=30)
        assert bad.returncode == 2 and "unknown key 'bogus'" in bad.stderr
        # a key of one user: the person's rewards, as the person's login put them there
        mine = subprocess.Popen(
            [*CURIOBOT, "topic", "echo", "tutor/reward/person", "--count", "1", "--timeout", "30", *where],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            text=True,
        )
        with ps.bus(m.PERSON_USER) as person:
            while mine.poll() is None:
                person.publish(m.TutorReward(t=ps.step(), value=1.0, sender="pat", id=int(time.monotonic() * 1000)))
                time.sleep(0.3)
        (reward,) = [json.loads(line) for line in mine.stdout.read().splitlines()]
        assert reward["_type"] == "TutorReward" and reward["user"] == m.PERSON_USER and reward["sender"] == "pat"
    finally:
        run_cli("down", "--run-dir", str(ps.run_dir))
        ps.wait(30)
        ps.kill()
    assert leftover_processes(str(ps.run_dir)) == []
