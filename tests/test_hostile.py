"""A running set against well-formed messages with absurd values, over real zenoh.

Each message of ``curiobot.commands.chaos.forgeries`` once broke a running set (issue 13): a step far in the future froze
fusion or motivation, a ``percept`` with ``goal_reached`` ended the run, a future ``motor``
took over the robot, a split on dimension 10^6 or an empty region table crashed action, a
huge or negative step crashed the recorder or made it drop a batch; a stop at step 0 ended
every service, learning and reward messages at old steps changed the run, and one far-future
step sent 8 times made the window follow it (issue 33), and a stop at the current step
ended it whoever sent it, for whichever run. Now each is refused
(by the codec's ranges or by the bus's step window), counted and logged, and the lock-step
run goes on to the same end as the in-process run with the same seed.
"""

from __future__ import annotations

import json
import time

import pytest

from curiobot.commands.chaos import forgeries, owner
from tests.conftest import run_cli
from tests.procset import ProcessSet, leftover_processes

pytestmark = pytest.mark.integration


@pytest.mark.parametrize("access", ["secured", "insecure"])
def test_absurd_well_formed_messages_are_refused_and_the_run_ends_as_in_one_process(tmp_path, access):
    """Open (``--insecure``), anyone may send them; secured (the default), each is sent with
    the credentials of the user that owns its key, as a service whose login leaked would:
    the router lets them through, and the services' own checks still refuse every one."""
    args = ("--steps", "400", "--seed", "4", "--scenario", "full", "--condition", "extrinsic")
    ps = ProcessSet(tmp_path, "--mode", "lockstep", *args, *(["--insecure"] if access == "insecure" else []))
    try:
        ps.wait_step(60)
        users = {owner(type(msg)) for msg in forgeries(0)} if access == "secured" else {"observer"}
        buses = {u: ps.bus(u) for u in users}
        try:
            for _ in range(3):  # at several steps of the run
                for msg in forgeries(ps.step()):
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
        assert "not this run" in logs[name], name  # a stop at today's step, for another run
    assert "not expected" not in logs["supervisord"] and "terminated by" not in logs["supervisord"]  # no crash
    assert leftover_processes(str(ps.run_dir)) == []


def test_a_flood_on_a_loop_key_keeps_the_loop_moving_and_the_run_ends_as_in_one_process(tmp_path):
    """10,000 well-formed percepts a second from the future, sent for 10 s with fusion's own
    login (a leaked one): the router takes at most ``keys.STEP_LIMIT`` a second from the
    flooding session, every service drops what it takes as it arrives, and the lock-step
    loop goes on meanwhile (without the limit the router's queues to the services filled
    within 2-4 s, the loop froze until seconds after the flood, and the flooder itself was
    held to 2,500-5,000 a second). The run ends as the in-process run does."""
    import subprocess
    import sys

    from curiobot.benchmarks.load import FLOODED_KEY

    args = ("--steps", "4000", "--seed", "4", "--scenario", "full", "--condition", "extrinsic")
    ps = ProcessSet(tmp_path, "--mode", "lockstep", *args)
    try:
        ps.wait_step(200)
        flooder = [sys.executable, "-m", "curiobot.benchmarks.load", ps.endpoint, str(ps.secure), "fusion", FLOODED_KEY]
        flood = subprocess.Popen([*flooder, "10000", "10"], stdout=subprocess.PIPE, text=True)
        time.sleep(5.0)  # the flooder has connected (~0.5 s), and the flood has gone on for seconds
        before = ps.step()
        time.sleep(4.0)
        during = ps.step() - before
        assert flood.wait(30) == 0
        assert int(flood.stdout.read()) >= 80_000  # the flood was not slowed down: the router drops it
        assert during >= 100, f"{during} steps in 4 s of the flood"
        assert ps.wait(180) == 0, ps.output()
    finally:
        ps.kill()
    inproc = json.loads(run_cli("run", *args, "--json").stdout)
    world = json.loads((ps.run_dir / "world.json").read_text())
    assert world["t"] == 4000 and [round(v, 6) for v in world["pose"]] == inproc["final_pose"]
    summary = json.loads(run_cli("report", str(ps.run_dir / "recording.rrd"), "--json").stdout)
    assert summary["steps"] == 4000 and summary["collisions"] == inproc["collisions"]
    logs = {p.stem: p.read_text() for p in (ps.run_dir / "logs").glob("*.log")}
    for name in ("motivation", "rewards", "action", "recorder"):
        assert "steps ahead of step" in logs[name], name
    assert leftover_processes(str(ps.run_dir)) == []
