"""`curiobot up`'s watcher counts each message of the loop once (tests/test_procset.py runs it
against real process sets, where a kill -9 makes services send their newest step again)."""

from __future__ import annotations

import json

from curiobot.commands.watch import RunWatch
from curiobot.shared import messages as m


def test_a_resent_step_and_a_resent_reward_count_once_and_a_second_reward_counts():
    watch = RunWatch("tcp/127.0.0.1:1", "p2dx", every=3600.0)  # never opened: handlers only
    percept = watch.once(m.Percept, watch.tally.on_percept)
    for t in (1, 2, 2, 3):  # step 2 again, as after a restart
        percept(m.Percept(t=t, s=(0.5,) * 25, collision=True))
    assert watch.tally.collisions == 3
    for reward in (
        m.TutorReward(t=4, value=0.5, id=5),
        m.TutorReward(t=4, value=0.5, id=5),  # the scripted tutor answering raw(4) again
        m.TutorReward(t=4, value=0.5, id=6),  # a person pressing twice in one step
    ):
        watch._on_tutor(reward)
    assert watch.tally.tutor_rewards == 2


def test_a_step_far_ahead_of_the_worlds_newest_is_not_counted_however_often_it_comes():
    watch = RunWatch("tcp/127.0.0.1:1", "p2dx", every=3600.0, ahead=100)  # never opened: handlers only
    raw = watch.once(m.Raw, watch._on_raw)
    percept = watch.once(m.Percept, watch.tally.on_percept)
    raw(m.Raw(t=10, sim_time=1.0, pose=(0.0, 0.0, 0.0), goal=(1.0, 0.0)))
    for _ in range(20):  # no run of forgeries is followed
        raw(m.Raw(t=10**6, sim_time=0.0, pose=(0.0, 0.0, 0.0), goal=(1.0, 0.0)))
        percept(m.Percept(t=10**6, s=(0.5,) * 25, goal_reached=True))
    assert watch.tally.steps == 10 and watch.tally.goal_step is None and watch.refused == 40
    percept(m.Percept(t=60, s=(0.5,) * 25, collision=True))  # a lagging key, within the window
    assert watch.tally.collisions == 1


def test_ups_summary_takes_the_steps_and_the_goal_from_the_worlds_own_state(tmp_path):
    """What the watch heard (a forged far-ahead step, a goal nobody reached) cannot overrule
    the world's checkpoint, which the world alone writes."""
    from curiobot.commands.up import _from_world

    heard = {"steps": 1_001_802, "goal_reached": True, "goal_step": 403, "collisions": 14}
    assert _from_world(dict(heard), tmp_path) == heard  # no world state: what was heard
    (tmp_path / "world.json").write_text(json.dumps({"t": 3000, "goal_reached": False}))
    said = _from_world(dict(heard), tmp_path)
    assert said == {**heard, "steps": 3000, "goal_reached": False, "goal_step": None}
    agreed = {"steps": 3000, "goal_reached": False, "goal_step": None, "collisions": 55}
    assert _from_world(dict(agreed), tmp_path) == agreed
