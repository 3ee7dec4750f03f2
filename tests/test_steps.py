"""The rule every core keeps (shared/steps.py): a step is answered once; a repeat gets the last
answer again, an older step nothing; a join completes when each kind of a step is in."""

from __future__ import annotations

from curiobot.shared.steps import Answers, StepJoin


def test_a_step_is_answered_once_and_a_repeat_of_the_last_gets_its_answer_again():
    a: Answers[str] = Answers()
    assert not a.answered(0) and a.latest is None and a.again(0) == []
    assert a.said(3, ["motor(3)"]) == ["motor(3)"]
    assert a.answered(3) and a.answered(1) and not a.answered(4)
    assert a.again(3) == ["motor(3)"] and a.again(2) == []  # an older step: nothing
    out = a.again(3)
    out.append("changed")
    assert a.again(3) == ["motor(3)"]  # what it says is a copy


def test_a_join_completes_when_every_kind_is_in_and_forgets_the_steps_behind_it():
    j: StepJoin[str] = StepJoin(("percept", "learning", "rewards"))
    assert j.add(5, "percept", "p5") == (None, False)
    assert j.add(4, "percept", "p4") == (None, False)  # a step that will be left behind
    assert j.add(5, "learning", "l5") == (None, False)
    assert j.add(5, "learning", "l5 again") == (None, True)  # a repeat says so, the newest kept
    got, repeated = j.add(5, "rewards", "r5")
    assert got == {"percept": "p5", "learning": "l5 again", "rewards": "r5"} and not repeated
    assert j.inputs == {}  # step 5 and the unfinished step 4 before it are gone
    j.add(6, "percept", "p6")
    assert list(j.inputs) == [6]
