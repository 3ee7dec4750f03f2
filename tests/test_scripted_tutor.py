"""The scripted tutor, rule by rule: the plain one (approach) and the rich one (grip, closing, turning)."""

from __future__ import annotations

import math

import pytest

from curiobot.services.tutor.scripted import ScriptedTutor, Seen
from curiobot.shared.config import TutorConfig
from curiobot.shared.messages import Raw, TutorReward, TutorSeen

GOAL = (2.0, 0.0)


def raw(
    t: int, x: float = 0.0, heading_deg: float = 0.0, closure: float = 0.0, beams=(False, False), gripped: bool = False
) -> Raw:
    return Raw(
        t=t,
        sim_time=0.5 * t,
        sonar=(5.0,) * 16,
        bumpers=(False,) * 3,
        beams=beams,
        gripper=closure,
        gripped=gripped,
        pose=(x, 0.0, math.radians(heading_deg)),
        goal=GOAL,
    )


def seen(**kw) -> Seen:
    base = dict(t=5, distance=1.0, bearing=0.5, closure=0.0, between=False, gripped=False)
    return Seen(**(base | kw))


PLAIN, RICH = TutorConfig(), TutorConfig(rich=True)


def test_plain_tutor_rewards_approach_and_punishes_retreat_only():
    tutor = ScriptedTutor(PLAIN)
    assert tutor.judge(seen(distance=1.0), seen(distance=0.9)) == (0.5, "closer by 0.10 m")
    assert tutor.judge(seen(distance=1.0), seen(distance=1.05))[0] == -0.5
    assert tutor.judge(seen(distance=1.0), seen(distance=0.995)) is None  # below min_progress
    assert tutor.judge(seen(), seen(gripped=True)) is None  # the plain tutor does not see grips
    assert tutor.judge(seen(bearing=1.0), seen(bearing=0.5)) is None  # nor turns


def test_rich_tutor_rewards_a_grip_first():
    tutor = ScriptedTutor(RICH)
    assert tutor.judge(seen(distance=1.0), seen(distance=1.2, gripped=True)) == (1.0, "grip")


def test_rich_tutor_rewards_closing_on_the_object_between_the_paddles():
    tutor = ScriptedTutor(RICH)
    assert tutor.judge(seen(between=True, closure=0.2), seen(between=True, closure=0.3)) == (
        0.5,
        "closing on the object",
    )
    assert tutor.judge(seen(between=False, closure=0.2), seen(closure=0.3)) is None  # nothing between them
    assert tutor.judge(seen(between=True, closure=0.3), seen(between=True, closure=0.2)) is None  # opening


def test_rich_tutor_rewards_turning_toward_the_object_only_when_farther_than_30_cm():
    tutor = ScriptedTutor(RICH)
    value, note = tutor.judge(seen(bearing=0.6), seen(bearing=0.5))
    assert value == 0.25 and "toward" in note
    assert tutor.judge(seen(bearing=0.5), seen(bearing=0.6))[0] == -0.25
    assert tutor.judge(seen(distance=0.25, bearing=0.6), seen(distance=0.25, bearing=0.5)) is None
    assert tutor.judge(seen(bearing=0.5), seen(bearing=0.51)) is None  # less than 2 degrees


def test_rich_tutor_approach_comes_before_turning():
    tutor = ScriptedTutor(RICH)
    assert tutor.judge(seen(distance=1.0, bearing=0.6), seen(distance=0.9, bearing=0.7))[0] == 0.5


@pytest.mark.parametrize("credit, about", [(True, 2), (False, -1)])
def test_the_tutor_names_the_step_it_judged(credit, about):
    cfg = TutorConfig(attention=1.0, delay=2, credit_step=credit)
    tutor = ScriptedTutor(cfg)
    out = []
    for t, x in enumerate((0.0, 0.0, 0.3, 0.3, 0.3)):  # the robot approaches in step 1 -> 2 only
        out += tutor.on_raw(raw(t, x=x))
    [reward] = [r for r in out if isinstance(r, TutorReward)]
    assert reward.t == 4 and reward.about == about and reward.value == 0.5  # seen at 4, about step 2


def test_the_tutor_gives_a_verdict_on_every_step_after_its_reward_and_judges_a_step_once():
    tutor = ScriptedTutor(TutorConfig(attention=1.0, delay=2))
    out = [tutor.on_raw(raw(t, x=x)) for t, x in enumerate((0.0, 0.0, 0.3, 0.3, 0.3))]
    assert [o[-1] for o in out] == [TutorSeen(t, "scripted", 5 if t == 4 else 0) for t in range(5)]
    assert isinstance(out[4][0], TutorReward) and out[4][0].id == 5  # a reward's id: its step + 1
    draws = tutor.rng.bit_generator.state
    assert tutor.on_raw(raw(4, x=0.3)) == out[4]  # re-published: the same answer, reward and verdict
    assert tutor.on_raw(raw(3, x=0.3)) == []  # an old step
    assert tutor.rng.bit_generator.state == draws  # judged once: no second draw


def test_a_stand_in_tutor_falls_silent_at_another_tutors_first_reward():
    tutor = ScriptedTutor(TutorConfig(attention=1.0, delay=0, stand_in=True), sender="scripted")
    out = [tutor.on_raw(raw(t, x=0.1 * t)) for t in range(4)]
    assert any(isinstance(o, TutorReward) for step in out for o in step)  # it teaches meanwhile
    assert tutor.on_tutor(TutorReward(t=3, value=-1.0, sender="scripted", id=9)) == []  # its own: nothing
    assert tutor.stood_aside_at is None
    tutor.on_tutor(TutorReward(t=3, value=1.0, sender="pat@42", id=1))
    assert tutor.stood_aside_at == 3
    assert [tutor.on_raw(raw(t, x=0.1 * t)) for t in range(4, 8)] == [[]] * 4  # silent from then on


def test_a_tutor_that_does_not_stand_in_ignores_other_tutors():
    tutor = ScriptedTutor(TutorConfig(attention=1.0, delay=0), sender="scripted")
    tutor.on_tutor(TutorReward(t=0, value=1.0, sender="pat@42", id=1))
    assert tutor.stood_aside_at is None and tutor.on_raw(raw(0))


def test_the_demo_grips_within_five_minutes_in_at_least_9_of_10_seeds():
    """`curiobot bench demo`: the `make up` demo's configuration (the stand-in tutor, no person)."""
    import argparse

    from curiobot.benchmarks.session import bench_demo

    figures = bench_demo(argparse.Namespace(steps=None))
    assert figures["steps"] == 600  # 5 minutes at 2 steps/s
    firsts = [figures[f"first_grip_seed_{s}"] for s in range(10)]
    assert sum(1 for f in firsts if f is not None and f <= 600) >= 9
