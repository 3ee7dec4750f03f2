"""Committed results stay one command away: rows of committed results, run again.

The rows are copies in ``tests/data/rows`` (taken from ``docs/`` at commit e3bc823, see
tests/data/README.md). The defaults' rows (held histories) come from the paper's table;
rows measured before held histories became the default come back with
``deploy/overlays/parent-histories.toml`` (here from ``results-restrict``, whose command set
only the filter); and a row each of the settings added since (``hold``, ``restrict_greedy``, a
full row with ``horizon`` and one of the steady body, by its sweep's settings and by its
overlay, and one of the curious overlay).
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from curiobot.experiment.matrix import Job, run_job

ROOT = Path(__file__).resolve().parents[1]
PARENT = str(ROOT / "deploy" / "overlays" / "parent-histories.toml")


def committed(name: str, scenario: str, condition: str, seed: int, settings: str = "") -> dict:
    """A committed row, from its copy in tests/data/rows (tests/data/README.md says whence)."""
    path = ROOT / "tests" / "data" / "rows" / f"{name}.csv"
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if (row["scenario"], row["condition"], row["seed"], row.get("settings", "")) == (
                scenario,
                condition,
                str(seed),
                settings,
            ):
                return row
    raise LookupError(f"{path} has no row {scenario}/{condition}/{seed} {settings!r}")


@pytest.mark.parametrize(
    "path, seed, config, settings",
    [
        ("results-defaults", 0, (), ()),
        ("results-defaults", 1, (), ()),
        ("results-restrict_seeds-0-19", 0, (PARENT,), (("action.safety", "clip"),)),
        ("results-restrict_seeds-0-19", 2, (PARENT,), (("action.safety", "restrict"),)),
        ("results-hold_seeds-0-19", 0, (), (("action.hold", 3),)),
        ("results-restrict-greedy_seeds-0-19", 1, (), (("action.safety", "restrict_greedy"),)),
    ],
    ids=["defaults-0", "defaults-1", "parent-clip-0", "parent-restrict-2", "hold-3", "restrict-greedy"],
)
def test_a_committed_reach_goal_row_is_written_again(path, seed, config, settings):
    job = Job("reach_goal", "intrinsic", seed, config=config, settings=settings)
    row, _ = run_job(job)
    want = committed(path, "reach_goal", "intrinsic", seed, job.variant)
    got = {k: "" if v is None else str(v) for k, v in row.items() if k in want and k != "settings"}
    assert got == {k: want[k] for k in got}
    assert len(got) >= 15  # every outcome column was compared


def test_the_defaults_differ_from_the_copied_histories_on_a_row_that_learns():
    # seed 0 fails reach_goal with copied histories and succeeds with held ones (the results pages)
    held, _ = run_job(Job("reach_goal", "intrinsic", 0, settings=(("action.safety", "clip"),)))
    parent, _ = run_job(Job("reach_goal", "intrinsic", 0, config=(PARENT,), settings=(("action.safety", "clip"),)))
    assert held["goal_reached"] and not parent["goal_reached"]


def test_a_committed_full_row_with_a_horizon_is_written_again():
    # a full run exercises the horizon (in reach_goal every cell is worth 0, so it changes nothing)
    settings = (("action.safety", "clip"), ("action.horizon", 0.9))
    job = Job("full", "intrinsic", 101, settings=settings)
    row, _ = run_job(job)
    want = committed("results-horizon_seeds-100-119", "full", "intrinsic", 101, job.variant)
    got = {k: "" if v is None else str(v) for k, v in row.items() if k in want and k != "settings"}
    assert got == {k: want[k] for k in got} and len(got) >= 15
    plain, _ = run_job(Job("full", "intrinsic", 101, settings=(("action.safety", "clip"), ("action.horizon", 0))))
    assert plain["stalled_steps"] != row["stalled_steps"]


STEADY = (
    ("action.safety", "restrict"),
    ("action.hold", 3),
    ("action.release_on_collision", True),
    ("action.reverse_creep", False),
)


def test_a_committed_full_row_of_the_steady_body_is_written_again_and_by_its_overlay():
    job = Job("full", "intrinsic", 0, settings=STEADY)
    row, _ = run_job(job)
    want = committed("results-release_seeds-0-19", "full", "intrinsic", 0, job.variant)
    got = {k: "" if v is None else str(v) for k, v in row.items() if k in want and k != "settings"}
    assert got == {k: want[k] for k in got} and len(got) >= 15
    # deploy/overlays/steady-body.toml is that cell (the results pages: the option)
    overlay, _ = run_job(Job("full", "intrinsic", 0, config=(str(ROOT / "deploy" / "overlays" / "steady-body.toml"),)))
    decided = [k for k in row if k not in ("settings", "wall_seconds")]
    assert [overlay[k] for k in decided] == [row[k] for k in decided]


def test_a_committed_full_row_of_the_curious_overlay_is_written_again():
    # deploy/overlays/curious.toml, the results pages: the one configuration measured on both tests
    curious = str(ROOT / "deploy" / "overlays" / "curious.toml")
    row, _ = run_job(Job("full", "intrinsic", 1, config=(curious,)))
    want = committed("results-curious_final-0-19", "full", "intrinsic", 1)
    got = {k: "" if v is None else str(v) for k, v in row.items() if k in want and k != "settings"}
    assert got == {k: want[k] for k in got} and len(got) >= 15
