"""The Fig. 2 measurement: LP of the grip's cell around grips, against chance in the same cells."""

from __future__ import annotations

import numpy as np

from curiobot.experiment.events import (
    closing_rise,
    closing_verdict,
    grip_cells,
    lp_around_grips,
    triggered_average,
    verdict,
)
from curiobot.experiment.matrix import Trace


def _trace(rises_into_grips: bool, seed: int) -> Trace:
    """One cell learnt every step for 2,000 steps, grips every ~200 steps; its LP a noisy
    level that (if asked) climbs over the 40 steps before each grip."""
    rng = np.random.default_rng(seed)
    steps = np.arange(2000)
    lp = 0.01 * rng.standard_normal(len(steps))
    grips = list(range(150, 1900, 200))
    if rises_into_grips:
        for g in grips:
            lp[g - 40 : g] += np.linspace(0.0, 0.2, 40)
    trace = Trace()
    trace.lp[(3, 1)] = [(int(t), float(v)) for t, v in zip(steps, lp)]
    trace.grips = grips
    return trace


def test_a_rise_into_grips_is_found_beyond_chance_and_flat_lp_is_not():
    rising = lp_around_grips([_trace(True, s) for s in range(5)])
    flat = lp_around_grips([_trace(False, s) for s in range(5)])
    assert rising["grips"] == flat["grips"] == 5 * 9 and rising["runs"] == 5
    assert rising["rise_into"]["mean"] > rising["rise_into"]["chance_high"]
    assert rising["rise_into"]["p_one_sided"] < 0.05
    assert flat["rise_into"]["mean"] <= flat["rise_into"]["chance_high"] + 0.01
    assert flat["rise_into"]["p_one_sided"] > 0.01
    assert "beyond chance" in verdict(rising) and "not beyond chance" in verdict(flat)


def test_grips_without_history_either_side_are_left_out_and_the_result_is_seeded():
    trace = _trace(True, 0)
    trace.grips = [10, 1990, 750]  # the first two lack 50 steps of the cell's history on one side
    assert [c.step for c in grip_cells([trace], 50)] == [750]
    assert lp_around_grips([trace], seed=3) == lp_around_grips([trace], seed=3)
    curves = triggered_average([_trace(True, 1)], 50)
    # 40 steps before a grip the cell stood ~0.2 below its value just before it; at chance steps, not
    assert len(curves["offsets"]) == 101 and curves["grips"][10] < curves["chance"][10] - 0.1
    assert lp_around_grips([Trace()]) == {"grips": 0, "runs": 0, "window": 50}


def test_closing_late_more_than_early_is_found_with_its_interval_and_a_flat_run_is_not():
    rng = np.random.default_rng(0)
    rising = [
        Trace(closes=sorted(rng.choice(300, 30, replace=False).tolist() + list(range(600, 900, 2)))) for _ in range(8)
    ]
    found = closing_rise(rising, steps=900)
    assert found["runs"] == 8 and found["runs_rising"] == 8
    assert found["early_share"] == 0.1 and found["late_share"] == 0.5
    assert found["ci_low"] == found["ci_high"] == found["late_minus_early"] == 0.4  # every run alike
    assert "beyond the interval" in closing_verdict(found) and "not beyond" not in closing_verdict(found)
    flat = [Trace(closes=sorted(rng.choice(900, 300, replace=False).tolist())) for _ in range(20)]
    steady = closing_rise(flat, steps=900)
    assert steady["ci_low"] < 0 < steady["ci_high"]
    assert "not beyond the interval" in closing_verdict(steady)
    assert closing_rise(flat, steps=900) == steady  # seeded
    assert closing_verdict(closing_rise([], steps=900)) == "no gripping run"
