"""A running set against well-formed messages with absurd values, over real zenoh.

Each message below once broke a running set (issue 13): a step far in the future froze
fusion or motivation, a ``percept`` with ``goal_reached`` ended the run, a future ``motor``
took over the robot, a split on dimension 10^6 or an empty region table crashed action, a
huge or negative step crashed the recorder or made it drop a batch; a stop at step 0 ended
every service, learning and reward messages at old steps changed the run, and one far-future
step sent 8 times made the window follow it (issue 33). Now each is refused
(by the codec's ranges or by the bus's step window), counted and logged, and the lock-step
run goes on to the same end as the in-process run with the same seed.
"""

from __future__ import annotations

import json
import time

import pytest

from curiobot.registry import SPECS
from curiobot.shared import messages as m
from curiobot.shared.keys import SUFFIX_OF
from curiobot.shared.layout import SENSOR_DIM, SM_DIM
from tests.conftest import run_cli
from tests.procset import ProcessSet, leftover_processes

pytestmark = pytest.mark.integration

FAR = 10**6


def absurd(now: int) -> list[object]:
    s = (0.5,) * SENSOR_DIM
    split = m.Split(parent=0, dim=10**6, value=0.5, low=1, high=2)
    region = m.RegionInfo(0, (0.0,) * SM_DIM, (1.0,) * SM_DIM, bin_mean_error=(0.1,), bin_lp=(0.0,))
    return [
        m.Raw(t=now + FAR, sim_time=0.0, pose=(0.0, 0.0, 0.0), goal=(0.0, 0.0)),
        m.Percept(t=now + FAR, s=s),
        m.Percept(t=now + FAR, s=s, goal_reached=True),
        m.Percept(t=3, s=s, goal_reached=True),  # an old step: stale for every consumer
        m.Motor(t=now + FAR, translational=0.3, rotational=0.5),
        m.Motor(t=2**62, translational=0.3, rotational=0.5),
        m.Learning(t=now + 1, region=0, error=0.1, mean_error=0.1, lp=0.0, region_count=3, split=split),
        m.Learning(t=now + FAR, region=10**9, error=0.1, mean_error=0.1, lp=0.0, region_count=1),
        m.RegionTable(t=now, sm_dim=SM_DIM, regions=()),
        m.RegionTable(t=now + FAR, sm_dim=SM_DIM, regions=(region,)),
        m.Rewards(t=10**12, region=0, terms=(m.RewardTerm(0, "grip", 1.0),)),
        m.Rewards(t=now + FAR, region=0, terms=(m.RewardTerm(0, "grip", 1.0),)),
        m.Raw(t=2**40, sim_time=0.0, pose=(0.0, 0.0, 0.0), goal=(0.0, 0.0)),
        m.Raw(t=-(2**63), sim_time=0.0, pose=(0.0, 0.0, 0.0), goal=(0.0, 0.0)),
        m.TutorReward(t=now, value=1.0, about=10**12),
        m.Control(t=-(2**63), command="pause"),
        # steps long handled: a stop, and learning and rewards naming today's regions
        m.Control(t=0, command="stop"),
        m.Learning(t=3, region=0, error=5.0, mean_error=5.0, lp=9.0, region_count=1),
        m.Rewards(t=3, region=0, terms=(m.RewardTerm(0, "grip", 9.0),)),
        # the same far-future step over and over is no stream for the window to follow
        *[m.Percept(t=now + 20_000, s=s, goal_reached=True)] * 12,
        *[m.Raw(now + 20_000, 0.0, (5.0,) * 16, (False,) * 3, (False,) * 2, pose=(0.0,) * 3, goal=(0.0,) * 2)] * 12,
    ]


def owner(cls: type) -> str:
    """The user that may put ``cls`` in a secured set (a person for tutor rewards)."""
    if cls is m.TutorReward:
        return m.PERSON_USER
    return next(s.name for s in SPECS if SUFFIX_OF[cls] in s.publishes)


@pytest.mark.parametrize("access", ["secured", "insecure"])
def test_absurd_well_formed_messages_are_refused_and_the_run_ends_as_in_one_process(tmp_path, access):
    """Open (``--insecure``), anyone may send them; secured (the default), each is sent with
    the credentials of the user that owns its key, as a service whose login leaked would:
    the router lets them through, and the services' own checks still refuse every one."""
    args = ("--steps", "400", "--seed", "4", "--scenario", "full", "--condition", "extrinsic")
    ps = ProcessSet(tmp_path, "--mode", "lockstep", *args, *(["--insecure"] if access == "insecure" else []))
    try:
        ps.wait_step(60)
        users = {owner(type(msg)) for msg in absurd(0)} if access == "secured" else {"observer"}
        buses = {u: ps.bus(u) for u in users}
        try:
            for _ in range(3):  # at several steps of the run
                for msg in absurd(ps.step()):
                    buses[owner(type(msg)) if access == "secured" else "observer"].publish(msg)
                time.sleep(0.3)
        finally:
            for bus in buses.values():
                bus.close()
        assert ps.wait(180) == 0, ps.output()
        assert ("OPEN (--insecure)" in ps.output()) == (access == "insecure")
        assert (ps.secure is None) == (access == "insecure")
    finally:
        ps.kill()
    inproc = json.loads(run_cli("run", *args, "--json").stdout)
    world = json.loads((ps.run_dir / "world.json").read_text())
    assert world["t"] == 400
    assert [round(v, 6) for v in world["pose"]] == inproc["final_pose"]
    summary = json.loads(run_cli("report", str(ps.run_dir / "recording.rrd"), "--json").stdout)
    assert summary["steps"] == 400 and summary["goal_reached"] == inproc["goal_reached"]
    assert summary["collisions"] == inproc["collisions"]
    # up's own summary (and its progress lines) are under the services' step window too
    watched = json.loads((ps.run_dir / "summary.json").read_text())
    assert watched["ended"] == "complete" and watched["steps"] == 400
    assert (watched["goal_reached"], watched["collisions"]) == (inproc["goal_reached"], inproc["collisions"])
    logs = {p.stem: p.read_text() for p in (ps.run_dir / "logs").glob("*.log")}
    for name in ("fusion", "motivation", "rewards", "action", "recorder"):
        assert "refused a message" in logs[name] or "dropped malformed" in logs[name], name
        assert "Traceback" not in logs[name], logs[name][-3000:]
    assert "not expected" not in logs["supervisord"] and "terminated by" not in logs["supervisord"]  # no crash
    assert leftover_processes(str(ps.run_dir)) == []
