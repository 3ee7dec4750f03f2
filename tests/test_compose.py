"""Services composed in one process (``up --compose``): the groups the registry allows, the
hand-off between members over real sessions, and composed sets that end as ``curiobot run``."""

from __future__ import annotations

import json
import os
import signal
import time
from dataclasses import replace

import numpy as np
import pytest

from curiobot import registry
from curiobot.commands.procset import process_set, stop_phases, supervisor_conf
from curiobot.shared import messages as m
from curiobot.shared.bus import ZenohBus
from curiobot.shared.config import ConfigError
from curiobot.shared.handoff import Handoff
from curiobot.shared.journal import Journal
from curiobot.shared.keys import Keys
from curiobot.shared.loading import load_run_config
from curiobot.shared.session import zenoh_config
from tests.conftest import free_port, run_cli
from tests.examples import EXAMPLES
from tests.procset import ProcessSet, leftover_processes
from tests.test_procset import recorded_steps, rerun_verify

PERCEPT = next(e for e in EXAMPLES if isinstance(e, m.Percept))
SPLIT = "world+fusion,motivation+rewards+action+tutor"


def names(programs) -> list[str]:
    return [p.name for p in programs]


def test_the_registry_says_which_groups_may_be_composed():
    assert [s.name for s in registry.group("fusion+world")] == ["world", "fusion"]  # registry order
    for bad, said in [
        ("world+recorder", "recorder cannot be composed with other services: it runs niced"),
        ("router+world", "router cannot be composed"),
        ("world+wrold", "unknown service 'wrold'"),
        ("world+world", "names a service twice"),
    ]:
        with pytest.raises(ConfigError, match=said):
            registry.group(bad)
    with pytest.raises(ConfigError, match="fusion is in two groups"):
        registry.composition("world+fusion,fusion+action")
    with pytest.raises(ConfigError, match="needs groups"):
        registry.composition(",")
    host = registry.composition("host")
    assert len(host) == 1 and {s.name for s in host[0]} == {s.name for s in registry.SPECS if s.composable}


def test_composed_programs_follow_the_set_and_stop_in_their_earliest_members_phase():
    cfg = load_run_config(scenario="full", condition="interactive")
    assert names(process_set(cfg, False, SPLIT)) == [
        "router",
        "recorder",
        "motivation+rewards+action+tutor",
        "world+fusion",  # with the world, which waits for every peer: last
    ]
    assert names(process_set(cfg, False, "host")) == [
        "router",
        "recorder",
        "world+fusion+motivation+rewards+action+tutor",
    ]
    # a service this set does not run leaves its group; one named in no group runs alone
    intrinsic = load_run_config(scenario="full", condition="intrinsic")
    assert names(process_set(intrinsic, False, "world+fusion+tutor")) == [
        "router",
        "recorder",
        "motivation",
        "rewards",
        "action",
        "world+fusion",
    ]
    assert stop_phases(["router", "recorder", "motivation+rewards+action+tutor", "world+fusion"]) == [
        ["world+fusion", "motivation+rewards+action+tutor"],  # the clock's and the tutor's phase
        ["recorder"],
        ["router"],
    ]


def test_the_world_composed_waits_for_every_other_service_composed_or_not(tmp_path):
    cfg = load_run_config(scenario="full", condition="interactive")
    conf = supervisor_conf(tmp_path, process_set(cfg, False, SPLIT), {"": []}, 7447)
    world = next(line for line in conf.splitlines() if "service world+fusion " in line)
    waits = [w.split()[0] for w in world.split("--wait-for ")[1:]]
    assert sorted(waits) == ["action", "fusion", "motivation", "recorder", "rewards", "tutor"]


def test_a_group_carries_the_per_step_messages_only_its_members_publish():
    cfg = load_run_config(scenario="full", condition="interactive")
    (host,) = registry.composition("host")
    assert registry.carried(host, cfg) == {m.Raw, m.Percept, m.Learning, m.Rewards, m.Motor, m.TutorSeen}
    motivation_and_action = registry.group("motivation+action")
    assert registry.carried(motivation_and_action, cfg) == {m.Learning, m.Motor}
    # never what someone outside the registry's services may put too: a person's rewards, a stop
    assert not registry.carried(host, cfg) & {m.TutorReward, m.Control, m.RegionTable, m.Recorded}


@pytest.mark.integration
def test_composed_members_hand_over_in_process_and_the_world_outside_hears_each_once(port, tmp_path):
    """Two members of a group on their own sessions: a carried message reaches the member that
    takes it as the object published, in order, journalled and through its step window, and
    the session outside hears it once; a forgery from outside on a carried key reaches no
    member, while one on a key the group does not carry is heard as from any session."""
    endpoint = f"tcp/127.0.0.1:{port}"
    handoff = Handoff(frozenset({m.Percept}))
    keys = Keys("c1")
    with (
        ZenohBus(keys, zenoh_config(mode="peer", listen=[endpoint], connect=[])) as outside,
        ZenohBus(keys, zenoh_config(mode="peer", listen=[], connect=[endpoint]), user="fusion", handoff=handoff) as a,
        ZenohBus(
            keys, zenoh_config(mode="peer", listen=[], connect=[endpoint]), user="motivation", ahead=2, handoff=handoff
        ) as b,
    ):
        journal = Journal(tmp_path / "b.bin")
        b.keep_journal(journal)
        got, heard, motors = [], [], []
        b.subscribe(m.Percept, got.append)
        b.subscribe(m.Motor, motors.append)
        outside.subscribe(m.Percept, heard.append)
        time.sleep(0.5)
        sent = [replace(PERCEPT, t=t, collision=t % 2 == 0) for t in range(5)]
        for p in sent:
            a.publish(p)
        outside.publish(replace(PERCEPT, t=5))  # a forgery on a carried key
        outside.publish(m.Motor(t=4, translational=0.1, rotational=0.0))  # not carried: over zenoh
        a.publish(replace(PERCEPT, t=50))  # far ahead of the member's newest step
        deadline = time.monotonic() + 10
        while (len(heard) < 7 or not motors) and time.monotonic() < deadline:
            b.process(timeout=0.05)
            outside.process(timeout=0.05)
        assert got == sent and all(x is y for x, y in zip(got, sent, strict=True))  # the objects themselves
        assert b.stats["refused_step_ahead"] == 1
        assert motors == [m.Motor(t=4, translational=0.1, rotational=0.0)]
        # each once, from the member's session (and the forgery, as a session hears its own puts)
        assert sorted(p.t for p in heard) == [0, 1, 2, 3, 4, 5, 50]
        assert [r.t for r in journal.messages() if isinstance(r, m.Percept)] == [0, 1, 2, 3, 4]
        assert a.stats["published"] == 6 and "received" not in a.stats


def composed_set(tmp_path, compose: str, args: tuple[str, ...]) -> ProcessSet:
    return ProcessSet(tmp_path, "--mode", "lockstep", "--tutor", "auto", "--compose", compose, *args)


def ends_as_run(ps: ProcessSet, args: tuple[str, ...]) -> dict:
    """The set ended exactly as ``curiobot run`` with its seed: the final pose, every step
    recorded once, the events counted alike; nothing left running."""
    inproc = json.loads(run_cli("run", *args, "--json").stdout)
    world = json.loads((ps.run_dir / "world.json").read_text())
    assert world["t"] == inproc["steps"]
    assert [round(v, 6) for v in world["pose"]] == inproc["final_pose"]
    assert rerun_verify(ps.run_dir / "recording.rrd").returncode == 0
    assert recorded_steps(ps.run_dir / "recording.rrd") == list(range(inproc["steps"] + 1))
    summary = json.loads(run_cli("report", str(ps.run_dir / "recording.rrd"), "--json").stdout)
    assert (summary["collisions"], summary["tutor_rewards_sent"]) == (inproc["collisions"], inproc["tutor_rewards"])
    assert leftover_processes(str(ps.run_dir)) == []
    return inproc


KILLED = [
    ("host", "world+fusion+motivation+rewards+action+tutor"),
    (SPLIT, "world+fusion"),
    (SPLIT, "motivation+rewards+action+tutor"),
]


@pytest.mark.integration
@pytest.mark.parametrize("compose, victim", KILLED, ids=[f"{c}:{v}" for c, v in KILLED])
def test_kill_9_of_a_composed_process_loses_nothing(tmp_path, compose, victim):
    """A composed process killed at a seeded random step: supervisord restarts it, every member
    resumes as it would alone (the world from its checkpoint, the others from their journals),
    and the run ends exactly as in one process: the final pose, every step recorded once, the
    scripted tutor's rewards counted alike. The composed programs are the set's (each with its
    log), and every member says it stopped, with its own counts."""
    at = int(np.random.default_rng(len(victim)).integers(100, 400))
    args = ("--steps", "600", "--seed", "2", "--scenario", "full", "--condition", "interactive")
    ps = composed_set(tmp_path, compose, args)
    try:
        ps.wait_step(at)
        os.kill(ps.pid_of(victim), signal.SIGKILL)
        assert ps.wait(180) == 0, ps.output()
    finally:
        ps.kill()
    assert f"exited: {victim} (terminated by SIGKILL" in (ps.run_dir / "logs" / "supervisord.log").read_text()
    inproc = ends_as_run(ps, args)
    assert inproc["tutor_rewards"] > 10
    programs = {p.stem for p in (ps.run_dir / "logs").glob("*.log")} - {"up", "supervisord", "deadman"}
    host = "world+fusion+motivation+rewards+action+tutor"
    assert programs == {"router", "recorder", *compose.replace("host", host).split(",")}
    banner = next(line for line in ps.output().splitlines() if line.startswith("  processes"))
    assert {p.strip(",") for p in banner.split()[1 : len(programs) + 1]} == programs  # up says what runs where
    logs = "".join((ps.run_dir / "logs" / f"{p}.log").read_text() for p in programs)
    for name in ("world", "fusion", "motivation", "rewards", "action", "tutor"):
        assert f"{name}: stopped (" in logs, name


def test_up_refuses_a_group_that_cannot_be_composed_in_one_line(tmp_path):
    out = run_cli("up", "--compose", "world+recorder", "--port", str(free_port()), "--run-dir", str(tmp_path / "run"))
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "curiobot up: error: recorder cannot be composed with other services: it runs niced, off the loop's "
        "critical path, and journals what arrives as it arrives"
    ]
    assert not (tmp_path / "run").exists()


def test_service_refuses_a_group_that_cannot_be_composed_in_one_line():
    out = run_cli("service", "fusion+router")
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "curiobot service: error: router cannot be composed with other services: it has no session to share "
        "(it is the one the others connect to)"
    ]
