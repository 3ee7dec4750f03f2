"""Nodes over LocalBus with a hand-driven clock (as dora tests nodes with a MockNode).

No zenoh, no sleeps: the clock is a number the test moves, ``Node.tick`` runs what is
due, ``LocalBus.process`` delivers.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from curiobot.registry import build
from curiobot.services.action.node import action_node
from curiobot.services.motivation.node import motivation_node
from curiobot.services.world.clocks import Lockstep, Realtime
from curiobot.services.world.node import WorldNode
from curiobot.shared import messages as m
from curiobot.shared.bus import LocalBus
from curiobot.shared.layout import SENSOR_DIM, SM_DIM
from curiobot.shared.loading import load_run_config
from curiobot.shared.node import Node


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def world_on(bus: LocalBus, clock_kind, steps: int | None = None, run_dir=None, scenario: str = "full"):
    cfg = load_run_config(scenario=scenario, condition="intrinsic", seed=1)
    clock = FakeClock()
    world = WorldNode(build("world", cfg).core, cfg, bus, clock_kind, steps, run_dir, wall_clock=clock)
    raws: list[m.Raw] = []
    bus.subscribe(m.Raw, raws.append)
    return world, clock, raws


def test_lockstep_world_steps_on_motor_and_republishes_after_silence():
    bus = LocalBus()
    world, clock, raws = world_on(bus, Lockstep(republish=0.5))
    world.start()
    bus.process()
    assert [r.t for r in raws] == [0]
    bus.publish(m.Motor(t=0, translational=0.1, rotational=0.0))
    bus.process()
    assert [r.t for r in raws] == [0, 1]
    clock.now += 0.3
    world.node.tick()
    bus.process()
    assert [r.t for r in raws] == [0, 1]  # not silent long enough yet
    clock.now += 0.3
    world.node.tick()
    bus.process()
    assert [r.t for r in raws] == [0, 1, 1]  # raw(1) again, the same reading
    assert raws[2] == raws[1]
    bus.publish(m.Motor(t=0, translational=0.1, rotational=0.0))  # a stale command changes nothing
    bus.process()
    assert world.core.t == 1


def test_realtime_world_steps_on_its_period_and_stops_on_a_stale_command():
    bus = LocalBus()
    world, clock, raws = world_on(bus, Realtime(period=0.5, deadman=3))
    world.start()
    bus.publish(m.Motor(t=0, translational=0.5, rotational=0.0))
    bus.process()
    poses = []
    for _ in range(8):
        clock.now += 0.5
        world.node.tick()
        bus.process()
        poses.append(raws[-1].pose[0])
    assert [r.t for r in raws] == list(range(9))
    moved = [abs(b - a) > 1e-9 for a, b in zip(poses, poses[1:])]
    # command from step 0 drives steps 1-3; from step 4 on it is more than 3 steps old: stop
    assert moved[:2] == [True, True] and not any(moved[3:])


def test_realtime_world_takes_no_command_from_its_future():
    bus = LocalBus()
    world, clock, raws = world_on(bus, Realtime(period=0.5, deadman=3))
    world.start()
    bus.publish(m.Motor(t=10**6, translational=0.5, rotational=0.0))  # would drive the robot for ever
    bus.process()
    for _ in range(3):
        clock.now += 0.5
        world.node.tick()
        bus.process()
    assert len({r.pose for r in raws}) == 1  # it never moved


def test_the_world_decides_the_goal_on_its_own_state_not_on_a_percept(tmp_path):
    bus = LocalBus()
    world, clock, raws = world_on(bus, Lockstep(), scenario="full", run_dir=tmp_path)
    world.start()
    bus.publish(m.Percept(t=0, s=(0.5,) * 25, goal_reached=True))  # anyone may publish this
    bus.process()
    assert not world.goal and not world.finished()
    gripped = dataclasses.replace(world.last_raw, t=1, gripped=True)
    world.publish_step(gripped)
    assert world.goal and world.finished()  # full ends at the goal: the world's own grip
    world.node.close()
    resumed, _, _ = world_on(LocalBus(), Lockstep(), scenario="full", run_dir=tmp_path)
    assert resumed.goal and resumed.finished()  # a world killed after the goal stays at its end


def elapse(world: WorldNode, clock: FakeClock, seconds: float) -> None:
    """Move the clock on by ``seconds``, ticking the world's node every 10 ms as its loop would."""
    end = clock.now + seconds
    while clock.now < end:
        clock.now = min(end, clock.now + 0.01)
        world.node.tick()


def test_world_ends_the_run_after_its_steps_with_a_stop_once_the_last_step_is_answered():
    from curiobot.services.world.node import STOP_AFTER, STOP_GRACE

    bus = LocalBus()
    world, clock, raws = world_on(bus, Lockstep(), steps=2)
    controls: list[m.Control] = []
    bus.subscribe(m.Control, controls.append)
    world.start()
    for t in range(4):
        bus.publish(m.Motor(t=t, translational=0.0, rotational=0.0))
        bus.process()
    assert world.core.t == 2  # motor(2) is not applied: the budget is spent, but it answers step 2
    elapse(world, clock, 0.06)  # the end noticed, and its last step answered
    assert not world.node.stop.is_set()
    elapse(world, clock, STOP_GRACE + 0.05)
    bus.process()
    assert world.node.stop.is_set() and STOP_GRACE + 0.11 < STOP_AFTER  # the grace, not the second
    assert [(c.command, c.t) for c in controls] == [("stop", 2)]
    elapse(world, clock, 5)
    bus.process()
    assert [r.t for r in raws] == [0, 1, 2]  # no re-publishing after the end
    assert len(controls) == 1


def test_a_lockstep_world_awaiting_the_recorder_ends_once_the_last_step_is_recorded():
    from curiobot.services.world.node import STOP_AFTER, STOP_GRACE

    for recorded in (True, False):
        bus = LocalBus()
        world, clock, _ = world_on(bus, Lockstep(await_recorded=True), steps=1)
        world.start()
        for t in range(2):
            if t == 0 or recorded:
                bus.publish(m.Recorded(t))  # the recorder's word on step t (the world awaits it)
            bus.publish(m.Motor(t=t, translational=0.0, rotational=0.0))
            bus.process()
        assert world.core.t == 1 and world.finished()
        elapse(world, clock, STOP_GRACE + 0.11)
        # recorded(1) settles the last step; motor(1) alone does not, and the world waits it out
        assert world.node.stop.is_set() is recorded
        elapse(world, clock, STOP_AFTER - STOP_GRACE)
        assert world.node.stop.is_set()


def test_a_last_step_nobody_answers_ends_the_run_a_second_after_it():
    from curiobot.services.world.node import STOP_AFTER

    for clock_kind in (Lockstep(), Realtime(period=0.5, deadman=3)):
        bus = LocalBus()
        world, clock, _ = world_on(bus, clock_kind, steps=1)
        world.start()
        if isinstance(clock_kind, Lockstep):
            bus.publish(m.Motor(t=0, translational=0.0, rotational=0.0))
            bus.process()
        else:
            elapse(world, clock, 0.5)
        assert world.finished()
        elapse(world, clock, STOP_AFTER - 0.1)
        assert not world.node.stop.is_set(), clock_kind
        elapse(world, clock, 0.2)
        assert world.node.stop.is_set(), clock_kind


def test_world_resumes_from_its_checkpoint(tmp_path):
    bus = LocalBus()
    world, _, raws = world_on(bus, Lockstep(), run_dir=tmp_path)
    world.start()
    for t in range(5):
        bus.publish(m.Motor(t=t, translational=0.3, rotational=0.1))
        bus.process()
    world.node.close()
    again = LocalBus()
    resumed, _, raws2 = world_on(again, Lockstep(), run_dir=tmp_path)
    resumed.start()
    again.process()
    assert raws2[0].t == 5 and raws2[0].pose == raws[-1].pose


def test_node_stops_on_a_control_stop_and_runs_its_exit_hooks():
    bus = LocalBus()
    node = Node("fusion", bus, build("fusion", load_run_config()))
    ran: list[str] = []
    node.on_exit.append(lambda: ran.append("hook"))
    node.on_exit.insert(0, lambda: 1 / 0)  # a failing hook does not keep the others from running
    bus.publish(m.Control(t=3, command="stop"))
    assert node.run() == 0  # returns at once: the stop is delivered in the first process()
    assert ran == ["hook"]


def motivation_on(bus: LocalBus, run_dir, every: float = 2.0):
    cfg = load_run_config(condition="intrinsic", seed=3)
    clock = FakeClock()
    service = build("motivation", cfg)
    return motivation_node(service, bus, run_dir, every=every, clock=clock), service.core, clock


def feed(bus: LocalBus, steps: range, rng: np.random.Generator) -> None:
    for t in steps:
        s = tuple(float(v) for v in rng.uniform(0, 1, SENSOR_DIM))
        bus.publish(m.Percept(t=t, s=s))
        bus.publish(m.Motor(t=t, translational=0.1, rotational=0.0))
        bus.process()


def test_motivation_checkpoints_on_its_period_and_a_restart_resumes(tmp_path):
    bus = LocalBus()
    node, core, clock = motivation_on(bus, tmp_path)
    rng = np.random.default_rng(0)
    feed(bus, range(0, 40), rng)
    assert not (tmp_path / "motivation.npz").exists()
    clock.now += 2.1
    node.tick()
    assert (tmp_path / "motivation.npz").exists()
    feed(bus, range(40, 60), rng)  # learned after the checkpoint: lost unless saved at exit
    node.close()
    _, resumed, _ = motivation_on(LocalBus(), tmp_path)
    assert resumed.learner.exemplar_count == core.learner.exemplar_count == 59
    assert resumed.learner.steps == core.learner.steps


def test_action_loads_the_region_table_on_start_and_again_when_it_meets_an_unknown_region():
    bus = LocalBus()
    cfg = load_run_config(condition="intrinsic", seed=3)
    motivation = build("motivation", cfg)
    bus.serve(m.RegionTable, motivation.core.region_table)
    action = build("action", cfg)
    # the learner has split before the action node starts: its table has more than one region
    rng = np.random.default_rng(1)
    learner = motivation.core.learner
    for _ in range(600):
        learner.observe(rng.uniform(0, 1, SM_DIM), rng.uniform(0, 1, SENSOR_DIM) ** 4)
    assert learner.region_count > 1
    action_node(action, bus)
    assert {rid for rid, _ in action.core.mirror.lp} >= {r.id for r in motivation.core.region_table().regions}
    # a learning message about a region the mirror cannot place makes it reload the table
    for _ in range(600):
        learner.observe(rng.uniform(0, 1, SM_DIM), rng.uniform(0, 1, SENSOR_DIM) ** 4)
    newest = max(r.id for r in learner.regions())
    bus.publish(m.Learning(t=1, region=newest, error=0.1, mean_error=0.1, lp=0.0, region_count=learner.region_count))
    bus.process()
    assert not action.core.mirror.stale
    assert newest in action.core.mirror.ids


def test_lockstep_world_holds_the_loop_while_a_peer_is_gone_and_goes_on_when_it_is_back():
    bus = LocalBus()
    world, clock, raws = world_on(bus, Lockstep())
    for peer in ("fusion", "recorder"):
        bus.declare_alive(peer)
    world.start(wait_for=("fusion", "recorder"))
    bus.process()
    bus.vanish("recorder")  # kill -9: its token vanishes at once
    bus.publish(m.Motor(t=0, translational=0.2, rotational=0.0))
    bus.process()
    assert world.core.t == 0 and world.missing == {"recorder"}
    bus.declare_alive("recorder")  # restarted
    bus.process()
    # raw(0) again, so that every service repeats step 0 for the restarted one; then on
    assert world.core.t == 0 and [r.t for r in raws] == [0, 0]
    bus.publish(m.Motor(t=0, translational=0.2, rotational=0.0))
    bus.process()
    assert world.core.t == 1 and [r.t for r in raws] == [0, 0, 1]


def test_realtime_world_does_not_wait_for_a_missing_peer():
    bus = LocalBus()
    world, clock, raws = world_on(bus, Realtime(period=0.5))
    bus.declare_alive("recorder")
    world.start(wait_for=("recorder",))
    bus.vanish("recorder")
    clock.now += 0.5
    world.node.tick()
    bus.process()
    assert world.core.t == 1


def test_a_world_awaiting_the_recorder_computes_step_t_plus_1_at_once_and_sends_it_on_recorded(tmp_path):
    bus = LocalBus()
    world, _, raws = world_on(bus, Lockstep(await_recorded=True), run_dir=tmp_path)
    bus.declare_alive("recorder")
    world.start(wait_for=("recorder",))
    bus.process()
    checkpoint = world._checkpoint
    assert checkpoint is not None
    bus.publish(m.Motor(t=0, translational=0.2, rotational=0.1))
    bus.process()
    # computed, not sent, and not checkpointed: a world killed now resumes at step 0
    assert world.core.t == 1 and [r.t for r in raws] == [0] and checkpoint.load() is None
    bus.publish(m.Motor(t=0, translational=0.2, rotational=0.1))  # a repeat changes nothing
    bus.process()
    assert world.core.t == 1 and [r.t for r in raws] == [0]
    bus.publish(m.Recorded(0))
    bus.process()
    assert [r.t for r in raws] == [0, 1] and checkpoint.load()["t"] == 1
    # the same step as a world that did not wait: its reading and its checkpoint
    (tmp_path / "plain").mkdir()
    plain, _, plain_raws = world_on(LocalBus(), Lockstep(), run_dir=tmp_path / "plain")
    plain.start()
    plain.bus.publish(m.Motor(t=0, translational=0.2, rotational=0.1))
    plain.bus.process()
    assert plain_raws[-1] == raws[-1]
    assert plain._checkpoint is not None and plain._checkpoint.load() == checkpoint.load()
    # recorded(1) before motor(1): raw(2) goes at once
    bus.publish(m.Recorded(1))
    bus.publish(m.Motor(t=1, translational=0.2, rotational=0.0))
    bus.process()
    assert [r.t for r in raws] == [0, 1, 2]
    # the recorder gone after motor(2), its recorded(2) coming late: raw(3) waits until it is back
    bus.publish(m.Motor(t=2, translational=0.2, rotational=0.0))
    bus.process()
    bus.vanish("recorder")
    bus.publish(m.Recorded(2))
    bus.process()
    assert [r.t for r in raws] == [0, 1, 2]
    bus.declare_alive("recorder")
    bus.process()
    assert [r.t for r in raws] == [0, 1, 2, 3]
    # killed after motor(3), before recorded(3): back, it gets raw(3) again, then raw(4) on its recorded(3)
    bus.publish(m.Motor(t=3, translational=0.2, rotational=0.0))
    bus.process()
    bus.vanish("recorder")
    bus.declare_alive("recorder")
    bus.process()
    assert [r.t for r in raws] == [0, 1, 2, 3, 3]
    bus.publish(m.Recorded(3))
    bus.process()
    assert [r.t for r in raws] == [0, 1, 2, 3, 3, 4]
