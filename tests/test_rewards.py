"""The reward hub: eq. 2 by hand, fiducial progress, goal contacts, attribution, tutor input."""

from __future__ import annotations

import math

import pytest

from curiobot.services.rewards.core import RewardsCore
from curiobot.services.rewards.history import RewardHistory
from curiobot.shared.config import RewardsConfig
from curiobot.shared.messages import Learning, Percept, Split, TutorReward


def percept(t, **kw) -> Percept:
    return Percept(t=t, s=(0.5,) * 25, **kw)


def learning(t, region, split=None, b=0) -> Learning:
    return Learning(t=t, region=region, error=0.1, mean_error=0.1, lp=0.0, region_count=1, split=split, bin=b)


def step(core, t, region, split=None, b=0, **kw):
    assert core.on_percept(percept(t, **kw)) == []  # waits for learning(t)
    out, *acks = core.on_learning(learning(t, region, split, b))
    core.acks = acks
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


def test_fiducial_progress_xy_reading_on_a_known_approach():
    core = RewardsCore(RewardsConfig(fiducial_reward="xy"))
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
    step(core, 10, region=2, b=1)
    assert core.on_tutor(TutorReward(t=-1, value=3.0, note="nice", sender="ana", id=1)) == []
    out = step(core, 11, region=5, b=3)
    assert [(e.kind, e.value) for e in out.events] == [("tutor", 3.0)]
    assert core.term(5, "tutor", 11, b=3) == 3.0 and core.term(2, "tutor", 11, b=1) == 0.0
    # the ack names where the credit went: the step it was joined into, its region and bin
    [ack] = core.acks
    assert ack.accepted and ack.sender == "ana" and ack.id == 1
    assert (ack.about, ack.region, ack.bin) == (11, 5, 3)
    assert core.tutor_counts == {"received": 1, "credited": 1, "refused": 0}


def test_the_hub_counts_what_its_acks_say():
    core = RewardsCore(RewardsConfig(tutor_bound=10.0))
    steps_with_motor(core, 5, region=4, b=2)
    acks = [
        *core.on_tutor(TutorReward(t=5, value=1.0, sender="ana", id=1, about=4)),
        *core.on_tutor(TutorReward(t=5, value=1.0, sender="ana", id=1, about=4)),  # a repeat: taken once
        *core.on_tutor(TutorReward(t=5, value=99.0, sender="ana", id=2, about=4)),  # refused
        *core.on_tutor(TutorReward(t=5, value=-1.0, sender="bob", id=1)),  # acked at the next step
    ]
    step(core, 6, region=4, b=2)
    acks += core.acks
    assert [a.accepted for a in acks] == [True, False, True]
    assert core.tutor_counts == {"received": 3, "credited": 2, "refused": 1}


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


def test_fiducial_progress_is_the_decrease_of_the_distance_and_zero_for_a_pure_rotation():
    core = RewardsCore(RewardsConfig())  # the default reading
    r = 2.0
    events = []
    for t, bearing in enumerate((0.0, 0.4, 0.9, -0.3)):  # rotating on the spot: constant distance
        out = step(
            core, t, region=1, fiducial_seen=True, fiducial_x=r * math.cos(bearing), fiducial_y=r * math.sin(bearing)
        )
        events += [e.value for e in out.events]
    assert events == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    out = step(core, 4, region=1, fiducial_seen=True, fiducial_x=1.2, fiducial_y=-1.6)  # distance 2.0 -> 2.0
    assert out.events[0].value == pytest.approx(0.0, abs=1e-12)
    out = step(core, 5, region=1, fiducial_seen=True, fiducial_x=0.6, fiducial_y=0.8)  # 2.0 -> 1.0
    assert out.events[0].value == pytest.approx(1.0)


def test_histories_are_kept_per_motor_bin_and_inherited_bin_by_bin_on_a_split():
    core = RewardsCore(RewardsConfig())
    step(core, 1, region=0, b=3, grip=True)
    step(core, 2, region=0, b=5, collision=True, collided_with="wall")
    assert core.term(0, "grip", 2, b=3) == pytest.approx(0.99) and core.term(0, "grip", 2, b=5) == 0.0
    assert core.term(0, "collision", 2, b=5) == -1.0 and core.term(0, "collision", 2, b=3) == 0.0
    out = step(core, 3, region=0, b=3, split=Split(parent=0, dim=2, value=0.5, low=1, high=2))
    assert {(x.region, x.bin, x.kind) for x in out.terms} == {
        (1, 3, "grip"),
        (2, 3, "grip"),
        (1, 5, "collision"),
        (2, 5, "collision"),
    }
    assert core.term(1, "grip", 3, b=3) == core.term(2, "grip", 3, b=3) == pytest.approx(0.99**2)


def steps_with_motor(core, steps, region=0, b=0):
    """Steps 1..steps with S(t-1) and M(t-1) known, so the hub can follow later splits."""
    from curiobot.shared.messages import Motor

    step(core, 0, region=-1)
    for t in range(1, steps + 1):
        core.on_motor(Motor(t=t - 1, translational=0.2 * (t % 3 - 1), rotational=0.0))
        step(core, t, region=region, b=b)


def test_a_tutor_reward_about_step_k_lands_in_the_region_and_bin_of_step_k():
    core = RewardsCore(RewardsConfig())
    steps_with_motor(core, 5, region=4, b=2)
    step(core, 6, region=7, b=9)
    [ack] = core.on_tutor(TutorReward(t=6, value=1.5, sender="ana", id=1, about=4))
    assert ack.accepted and (ack.region, ack.bin, ack.about) == (4, 2, 4)
    out = step(core, 7, region=7, b=9)
    assert [(x.region, x.bin, x.kind) for x in out.terms] == [(4, 2, "tutor")]
    assert core.term(4, "tutor", 7, b=2) == pytest.approx(1.5 * 0.99**3)  # stamped with the step judged
    assert core.term(7, "tutor", 7, b=9) == 0.0


def test_a_tutor_reward_about_a_step_whose_region_split_since_goes_to_the_child_holding_the_exemplar():
    from curiobot.shared.messages import Motor

    core = RewardsCore(RewardsConfig())
    fast, slow = Motor(t=0, translational=0.4, rotational=0.0), Motor(t=1, translational=-0.4, rotational=0.0)
    step(core, 0, region=-1)  # S(0)
    core.on_motor(fast)
    step(core, 1, region=0)  # exemplar SM(0): v normalised 0.9
    core.on_motor(slow)
    step(core, 2, region=0)  # exemplar SM(1): v normalised 0.1
    step(core, 3, region=0, split=Split(parent=0, dim=25, value=0.5, low=1, high=2))  # cut on v
    [to_high] = core.on_tutor(TutorReward(t=3, value=1.0, id=1, about=1))
    [to_low] = core.on_tutor(TutorReward(t=3, value=-1.0, id=2, about=2))
    assert (to_high.region, to_low.region) == (2, 1)
    step(core, 4, region=1)
    assert core.term(2, "tutor", 4) == pytest.approx(0.99**3) and core.term(1, "tutor", 4) == pytest.approx(-(0.99**2))


@pytest.mark.parametrize("about, words", [(70, "in the future"), (5, "too old")])
def test_a_tutor_reward_about_a_future_or_stale_step_is_refused_and_changes_nothing(about, words):
    core = RewardsCore(RewardsConfig(tutor_window=50, tutor_lead=2))
    steps_with_motor(core, 60)
    [ack] = core.on_tutor(TutorReward(t=60, value=1.0, id=3, about=about))
    assert not ack.accepted and words in ack.reason
    out = step(core, 61, region=0)
    assert out.terms == () and core.term(0, "tutor", 61) == 0.0 and "tutor" not in core.totals


def test_a_tutor_reward_about_a_step_the_hub_has_not_reached_waits_for_it():
    core = RewardsCore(RewardsConfig())
    steps_with_motor(core, 5, region=3, b=1)
    assert core.on_tutor(TutorReward(t=6, value=0.5, id=4, about=6)) == []  # the screen is one step ahead
    step(core, 6, region=8, b=2)
    [ack] = core.acks
    assert ack.accepted and (ack.region, ack.bin, ack.about) == (8, 2, 6)


def test_with_a_judging_tutor_step_t_waits_for_its_verdict_and_the_reward_it_names():
    from curiobot.shared.messages import Rewards, TutorSeen

    core = RewardsCore(RewardsConfig(), judged=True)
    assert core.on_percept(percept(1)) == [] and core.on_learning(learning(1, region=0)) == []  # no verdict yet
    [out] = core.on_tutor_seen(TutorSeen(1, "scripted", 0))
    assert isinstance(out, Rewards) and out.t == 1
    assert core.on_percept(percept(2)) == [] and core.on_learning(learning(2, region=0)) == []
    # the verdict on step 2 names reward 3, which zenoh happens to hand over after it
    assert core.on_tutor_seen(TutorSeen(2, "scripted", 3)) == []
    ack, out = core.on_tutor(TutorReward(t=2, value=1.0, sender="scripted", id=3, about=1))
    assert ack.accepted and out.t == 2
    assert core.term(0, "tutor", 2) == pytest.approx(0.99)  # credited at step 1, one step discounted
    assert core.on_tutor_seen(TutorSeen(2, "scripted", 3)) == []  # a repeated verdict: nothing new
    assert core.on_tutor(TutorReward(t=2, value=1.0, sender="scripted", id=3, about=1)) == []  # taken once
    assert core.term(0, "tutor", 2) == pytest.approx(0.99)


def test_a_reward_under_the_scripted_tutors_name_from_another_user_does_not_pass_for_it():
    """Over zenoh a reward's ``user`` is the key it came on (the router's login): a person who
    names their reward "scripted" with the id the scripted tutor will use is heard as the
    person, so neither the join on the scripted tutor's verdict nor its own reward is spoiled."""
    from curiobot.shared.messages import Rewards, TutorSeen

    core = RewardsCore(RewardsConfig(), judged=True)
    step_one = core.on_percept(percept(1)) + core.on_learning(learning(1, region=0))
    assert [type(o) for o in step_one + core.on_tutor_seen(TutorSeen(1, "scripted", 0))] == [Rewards]
    assert core.on_percept(percept(2)) == [] and core.on_learning(learning(2, region=0)) == []
    # the person's copy first: heard as the person's reward, and not what the verdict names
    assert core.on_tutor(TutorReward(t=2, value=-1.0, sender="scripted", id=3, user="person")) == []
    assert core.on_tutor_seen(TutorSeen(2, "scripted", 3)) == []  # still waiting for the real one
    real, out, person = core.on_tutor(TutorReward(t=2, value=1.0, sender="scripted", id=3, about=1))
    assert isinstance(out, Rewards) and out.t == 2
    assert (real.user, real.accepted, real.value) == ("tutor", True, 1.0)
    assert (person.user, person.accepted, person.value, person.about) == ("person", True, -1.0, 2)
    assert core.tutor_counts["received"] == 2


def test_without_a_judging_tutor_the_hub_does_not_wait():
    core = RewardsCore(RewardsConfig())
    assert step(core, 1, region=0).t == 1


def test_an_input_of_a_step_already_joined_changes_nothing():
    """Issue 33: a percept and a learning message of an old step (a forgery inside the bus's
    window) make no second answer for it and change neither its exemplar nor the histories."""
    core = RewardsCore(RewardsConfig())
    for t in range(4):
        step(core, t, region=0)
    s_before, histories = dict(core._s), {k: h.copy() for k, h in core.histories.items()}
    assert core.on_percept(Percept(t=2, s=(0.9,) * 25, grip=True)) == []
    assert core.on_learning(learning(2, region=0)) == []
    assert core._s == s_before and core.histories.keys() == histories.keys()
    assert all(core.histories[k].events == h.events for k, h in histories.items())
