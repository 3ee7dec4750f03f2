"""The step window alone (``shared/window.py``): no zenoh, the bus's tests run it over sessions."""

from __future__ import annotations

from curiobot.shared import messages as m
from curiobot.shared.window import RESYNC, SHED_AHEAD, StepWindow


def test_a_step_too_far_ahead_or_long_past_is_refused_and_the_newest_moves_only_on_admission():
    w = StepWindow(ahead=2)
    assert w.admit(m.Motor, 5) is None and w.newest == 5
    assert w.admit(m.Motor, 8) == ("step_ahead", "step 8 is more than 2 steps ahead of step 5")
    assert w.admit(m.Motor, 7) is None and w.newest == 7
    assert w.admit(m.Motor, 4) == ("step_stale", "step 4 is more than 2 steps before step 7")
    assert w.admit(m.Motor, 5) is None and w.newest == 7  # within the window behind: delivered
    assert w.admit(m.TutorReward, 0) is None  # a tutor's step is the sender's screen's, not the loop's


def test_only_a_run_of_the_loops_clock_moves_the_window_on():
    w = StepWindow(ahead=2)
    w.admit(m.Raw, 10)
    for t in range(100, 100 + RESYNC - 1):  # another type's run never counts
        assert w.admit(m.Motor, t) is not None
    for t in range(100, 100 + RESYNC - 1):
        assert w.admit(m.Raw, t) is not None and w.followed is None
    assert w.admit(m.Raw, 100 + RESYNC - 1) is None and w.followed == (100, 100 + RESYNC - 1)
    assert w.newest == 100 + RESYNC - 1
    for _ in range(RESYNC + 1):  # one step repeated is no run
        assert w.admit(m.Raw, 500) is not None


def test_shedding_reads_the_window_and_never_moves_it():
    w = StepWindow(ahead=2)
    assert w.shed(m.Motor, 10**9) is None  # nothing delivered yet: no anchor
    w.admit(m.Motor, 50)
    assert w.shed(m.Motor, 50 + SHED_AHEAD) is None  # may be the loop moving on: the loop decides
    assert w.shed(m.Motor, 51 + SHED_AHEAD)[0] == "step_ahead"  # type: ignore[index]
    assert w.shed(m.Motor, 47)[0] == "step_stale" and w.newest == 50  # type: ignore[index]
    assert StepWindow(None).admit(m.Motor, 10**9) is None  # no window: everything
    w.resume(70)
    assert w.newest == 70
