"""The reward hub: eq. 2 by hand, fiducial progress, goal contacts, attribution, tutor input."""

from __future__ import annotations

import math

import pytest

from services.rewards.core import RewardsCore
from services.rewards.history import RewardHistory
from shared.config import RewardsConfig
from shared.messages import Learning, Percept, Split, TutorReward


def percept(t, **kw) -> Percept:
    return Percept(t=t, s=(0.5,) * 25, **kw)


def learning(t, region, split=None) -> Learning:
    return Learning(t=t, region=region, error=0.1, mean_error=0.1, lp=0.0, region_count=1, split=split)


def step(core, t, region, split=None, **kw):
    assert core.on_percept(percept(t, **kw)) == []  # waits for learning(t)
    [out] = core.on_learning(learning(t, region, split))
    return out


def test_history_of_15_discounted_by_phi_and_the_16th_evicts_the_oldest():
    h = RewardHistory(15, 0.99)
    for t in range(15):
        h.add(t, 1.0)
    assert h.value(20) == pytest.approx(sum(0.99 ** (20 - t) for t in range(15)))
    h.add(15, 2.0)
    assert len(h.events) == 15 and h.events[0] == (1, 1.0)
    assert h.value(20) == pytest.approx(sum(0.99 ** (20 - t) for t in range(1, 15)) + 2.0 * 0.99**5)


def test_collision_penalty_goes_to_the_region_of_sm_t_minus_1():
    core = RewardsCore(RewardsConfig())
    out = step(core, 5, region=3, collision=True, collided_with="wall")
    assert out.region == 3 and [(e.kind, e.value) for e in out.events] == [("collision", -1.0)]
    assert [(x.region, x.kind, x.value) for x in out.terms] == [(3, "collision", -1.0)]
    later = step(core, 9, region=4, collision=True, collided_with="obstacle")
    assert core.term(3, "collision", 9) == pytest.approx(-(0.99**4))
    assert core.term(4, "collision", 9) == pytest.approx(-1.0)
    assert later.terms[0].region == 4


def test_touching_the_goal_object_is_not_penalised():
    core = RewardsCore(RewardsConfig())
    out = step(core, 1, region=0, collision=True, collided_with="goal")
    assert out.events == () and core.term(0, "collision", 1) == 0.0


def test_grip_reward():
    core = RewardsCore(RewardsConfig(grip_reward=2.5))
    out = step(core, 1, region=7, grip=True)
    assert core.term(7, "grip", 1) == 2.5 and out.events[0].kind == "grip"


def test_fiducial_progress_on_a_known_approach():
    core = RewardsCore(RewardsConfig())
    sightings = [(3.0, 1.0), (2.5, 0.8), (2.6, -0.5), (2.0, 0.0)]
    events = []
    for t, (x, y) in enumerate(sightings):
        out = step(core, t, region=1, fiducial_seen=True, fiducial_x=x, fiducial_y=y)
        events += [e.value for e in out.events]
    # decreases of |x| plus decreases of |y| between successive sightings
    assert events == pytest.approx([0.5 + 0.2, -0.1 + 0.3, 0.6 + 0.5])
    assert core.term(1, "fiducial", 3) == pytest.approx(0.7 * 0.99**2 + 0.2 * 0.99 + 1.1)


def test_splits_hand_histories_to_both_children():
    core = RewardsCore(RewardsConfig())
    step(core, 1, region=0, grip=True)
    out = step(core, 2, region=0, split=Split(parent=0, dim=3, value=0.5, low=1, high=2))
    assert {(x.region, x.kind) for x in out.terms} == {(1, "grip"), (2, "grip")}
    assert core.term(1, "grip", 2) == core.term(2, "grip", 2) == pytest.approx(0.99)


def test_tutor_rewards_are_stamped_with_the_step_they_arrive_in():
    core = RewardsCore(RewardsConfig())
    step(core, 10, region=2)
    [ack] = core.on_tutor(TutorReward(t=-1, value=3.0, note="nice", sender="ana", id=1))
    assert ack.accepted and ack.sender == "ana" and ack.id == 1
    out = step(core, 11, region=5)
    assert [(e.kind, e.value) for e in out.events] == [("tutor", 3.0)]
    assert core.term(5, "tutor", 11) == 3.0 and core.term(2, "tutor", 11) == 0.0


@pytest.mark.parametrize(
    "value,words",
    [
        (math.nan, "not a finite number"),
        (math.inf, "not a finite number"),
        (11.0, "outside [-10, 10]"),
    ],
)
def test_invalid_tutor_input_is_refused_and_changes_nothing(value, words):
    core = RewardsCore(RewardsConfig(tutor_bound=10.0))
    step(core, 1, region=0)
    [ack] = core.on_tutor(TutorReward(t=1, value=value, sender="bob", id=4))
    assert not ack.accepted and words in ack.reason
    out = step(core, 2, region=0)
    assert out.events == () and core.histories == {}


def test_a_republished_step_repeats_the_answer():
    core = RewardsCore(RewardsConfig())
    first = step(core, 1, region=0, grip=True)
    assert core.on_percept(percept(1, grip=True)) == [first]
    assert core.term(0, "grip", 1) == 1.0  # counted once
