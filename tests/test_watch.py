"""`curiobot up`'s watcher counts each message of the loop once (tests/test_procset.py runs it
against real process sets, where a kill -9 makes services send their newest step again)."""

from __future__ import annotations

from curiobot.shared import messages as m
from curiobot.watch import RunWatch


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
