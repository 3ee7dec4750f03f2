"""Experiments: a small matrix end to end, determinism, the statistics."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from curiobot.experiment.matrix import RESULT_FIELDS
from curiobot.experiment.stats import bootstrap_ci, cell, median_difference, steps_to_goal, success_difference
from curiobot.experiment.tables import label
from curiobot.shared.layout import INDEX
from curiobot.shared.worlds import load_arena
from tests.conftest import run_cli


def rows_of(path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def small_matrix(tmp_path_factory):
    outs = []
    for name in ("a", "b"):
        out = tmp_path_factory.mktemp(name)
        done = run_cli(
            "experiment",
            "--scenarios",
            "reach_goal,gripping",
            "--conditions",
            "intrinsic,extrinsic",
            "--seeds",
            "2",
            "--first-seed",
            "3",
            "--out",
            str(out),
            "--jobs",
            "2",
            timeout=600,
        )
        assert done.returncode == 0, done.stderr
        outs.append((out, done))
    return outs


def test_a_small_matrix_writes_results_summary_and_plots(small_matrix):
    out, done = small_matrix[0]
    rows = rows_of(out / "results.csv")
    assert len(rows) == 2 * 2 * 2
    assert list(rows[0]) == list(RESULT_FIELDS)
    assert {(r["scenario"], r["condition"], r["seed"]) for r in rows} == {
        (s, c, str(seed)) for s in ("reach_goal", "gripping") for c in ("intrinsic", "extrinsic") for seed in (3, 4)
    }
    for r in rows:
        assert r["goal_reached"] in ("True", "False")
        assert int(r["steps"]) <= int(r["step_limit"])
        if r["goal_reached"] == "True":
            assert 0 < int(r["goal_step"]) <= int(r["steps"])
    summary = (out / "summary.md").read_text()
    assert "### reach_goal" in summary and "### gripping" in summary and "median [95% CI]" in summary
    assert "extrinsic vs intrinsic" in summary
    assert "closest to the object (m), median" in summary and "stalled steps a run, mean" in summary
    assert "of them not against the object, mean" in summary and "stalled steps a run (on the object)" in summary
    for png in ("steps_to_goal.png", "gripping_lp.png"):
        assert (out / png).stat().st_size > 10_000
    assert "runs" in done.stderr  # the progress bar
    assert "warning: 2 seeds a cell" in done.stderr
    made = json.loads((out / "experiment.json").read_text())
    assert len(made["commit"]) == 40 and made["command"].endswith(f"--out {out}")
    assert made["dependencies"]["numpy"] == np.__version__ and made["python"].startswith("3.")
    assert "--seeds 2 --first-seed 3" in made["command"]
    reach = made["configuration"]["reach_goal"]
    assert reach["motivation"]["split_threshold"] == 8 and reach["world"]["ticks_per_step"] == 5
    assert "closing.png" in done.stdout  # the gripping cells' closing frequency across seeds


def test_the_same_command_twice_gives_identical_results(small_matrix):
    (a, _), (b, _) = small_matrix
    # results.csv holds what the runs decide, byte for byte; what the machine did is in timings.csv
    assert (a / "results.csv").read_bytes() == (b / "results.csv").read_bytes()
    assert (a / "summary.md").read_text() == (b / "summary.md").read_text()
    assert "wall_seconds" not in rows_of(a / "results.csv")[0]
    timings = rows_of(a / "timings.csv")
    assert [(r["scenario"], r["condition"], r["seed"]) for r in timings] == [
        (r["scenario"], r["condition"], r["seed"]) for r in rows_of(a / "results.csv")
    ]
    assert all(float(r["wall_seconds"]) > 0 for r in timings)


def test_a_sweep_makes_each_combination_of_settings_a_cell(tmp_path):
    done = run_cli(
        "experiment",
        "--scenarios",
        "reach_goal",
        "--conditions",
        "intrinsic",
        "--seeds",
        "2",
        "--set",
        "motivation.theta=15,35",
        "--set",
        "motivation.k=3,5",
        "--out",
        str(tmp_path),
        "--quiet",
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    rows = rows_of(tmp_path / "results.csv")
    cells = [(r["settings"], r["seed"]) for r in rows]
    variants = ["motivation.theta=15;motivation.k=3", "motivation.theta=15;motivation.k=5"]
    variants += ["motivation.theta=35;motivation.k=3", "motivation.theta=35;motivation.k=5"]
    assert cells == [(v, seed) for v in variants for seed in ("0", "1")]
    # each cell really ran its settings: the same seed with one run of `curiobot run --set`
    one = run_cli(
        "run",
        "--scenario",
        "reach_goal",
        "--seed",
        "1",
        "--set",
        "motivation.theta=35",
        "--set",
        "motivation.k=5",
        "--json",
    )
    assert one.returncode == 0, one.stderr
    mine = json.loads(one.stdout)
    row = rows[-1]
    assert (int(row["collisions"]), int(row["splits"])) == (mine["collisions"], mine["splits"])
    summary = (tmp_path / "summary.md").read_text()
    for v in variants:
        assert f"| {label('intrinsic', v)} | 2 |" in summary
    assert (
        "intrinsic [motivation.theta=35, motivation.k=5] vs intrinsic [motivation.theta=15, motivation.k=3]" in summary
    )
    made = json.loads((tmp_path / "experiment.json").read_text())
    assert made["sweep"] == {"motivation.theta": [15, 35], "motivation.k": [3, 5]}
    assert "--set motivation.theta=15,35 --set motivation.k=3,5" in made["command"]
    assert set(json.loads((tmp_path / "cells.json").read_text())) == {
        f"reach_goal/{label('intrinsic', v)}" for v in variants
    }


def test_a_bad_sweep_is_a_one_line_error(tmp_path):
    for bad, said in (
        ("motivation.nope=1,2", "unknown setting 'nope'"),
        ("theta=1", "expected SECTION.NAME"),
        ("motivation.k=0,3", "k"),
        ("motivation.k=3,", "empty value"),
    ):
        out = run_cli("experiment", "--seeds", "1", "--set", bad, "--out", str(tmp_path), "--quiet")
        assert out.returncode == 2 and said in out.stderr, (bad, out.stderr)
        assert "Traceback" not in out.stderr
    twice = run_cli("experiment", "--set", "motivation.k=3", "--set", "motivation.k=5", "--out", str(tmp_path))
    assert twice.returncode == 2 and "given twice" in twice.stderr


def test_bad_experiment_flags_are_one_line_errors(tmp_path):
    out = run_cli("experiment", "--scenarios", "moon", "--out", str(tmp_path))
    assert out.returncode == 2 and "unknown scenario moon" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    out = run_cli("experiment", "--seeds", "0", "--out", str(tmp_path))
    assert out.returncode == 2


def test_runs_that_miss_the_goal_count_at_their_limit():
    rows = [
        {"goal_reached": True, "goal_step": 30, "step_limit": 600},
        {"goal_reached": False, "goal_step": None, "step_limit": 600},
    ]
    assert steps_to_goal(rows).tolist() == [30.0, 600.0]
    k = cell(rows)
    assert k["success"] == 0.5 and k["median"] == 315.0


def test_bootstrap_is_deterministic_and_brackets_the_median():
    x = np.random.default_rng(0).normal(100, 10, 40)
    lo, hi = bootstrap_ci(x)
    assert (lo, hi) == bootstrap_ci(x)
    assert lo < np.median(x) < hi


def test_median_difference_sees_a_real_gap_and_not_a_fake_one():
    rng = np.random.default_rng(1)
    slow = [{"goal_reached": True, "goal_step": int(v), "step_limit": 10**6} for v in rng.normal(100, 10, 20)]
    fast = [{"goal_reached": True, "goal_step": int(v), "step_limit": 10**6} for v in rng.normal(40, 10, 20)]
    same = [{"goal_reached": True, "goal_step": int(v), "step_limit": 10**6} for v in rng.normal(100, 10, 20)]
    d, lo, hi = median_difference(slow, fast)
    assert d < 0 and hi < 0
    d, lo, hi = median_difference(slow, same)
    assert lo < 0 < hi


def test_success_difference():
    always = [{"goal_reached": True}] * 20
    never = [{"goal_reached": False}] * 20
    d, lo, hi = success_difference(never, always)
    assert (d, lo, hi) == (1.0, 1.0, 1.0)
    half = [{"goal_reached": i % 2 == 0} for i in range(20)]
    d, lo, hi = success_difference(half, half)
    assert d == 0.0 and lo < 0 < hi


def test_record_writes_a_verified_rrd_per_run(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    done = run_cli(
        "experiment",
        "--scenarios",
        "reach_goal",
        "--conditions",
        "extrinsic",
        "--seeds",
        "2",
        "--out",
        str(tmp_path),
        "--record",
        "--quiet",
        "--jobs",
        "1",
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    rrds = sorted((tmp_path / "recordings").glob("*.rrd"))
    assert [p.name for p in rrds] == ["reach_goal-extrinsic-s0.rrd", "reach_goal-extrinsic-s1.rrd"]
    rerun = Path(sys.executable).parent / "rerun"
    for p in rrds:
        assert subprocess.run([str(rerun), "rrd", "verify", str(p)], capture_output=True).returncode == 0
    report = run_cli("report", str(rrds[0]), "--json", "--out", str(tmp_path / "report"))
    assert report.returncode == 0 and '"goal_reached": true' in report.stdout


def test_field_differences_censor_a_run_that_never_got_there_at_its_limit():
    from curiobot.experiment.stats import field_difference

    never = [{"goal_room_step": None, "step_limit": 1000} for _ in range(10)]
    early = [{"goal_room_step": 100, "step_limit": 1000} for _ in range(10)]
    d, lo, hi = field_difference(never, early, "goal_room_step", censor_at_limit=True)
    assert (d, lo, hi) == (-900.0, -900.0, -900.0)
    assert all(v != v for v in field_difference(never, early, "goal_room_step"))  # nothing to compare: NaN


def test_a_sweeps_labels_read_without_toml_quotes():
    assert label("intrinsic", "") == "intrinsic"
    assert label("intrinsic", 'action.safety="restrict";motivation.k=5') == (
        "intrinsic [action.safety=restrict, motivation.k=5]"
    )
    assert label("random", 'x.y="a\\"b"') == 'random [x.y="a\\"b"]'  # a quote inside stays spelt


FULL_SET_SHA256 = "1ed2c2a88f3636826d47981e614e01c6ab6e9926de5c033182a02f89a0697c07"
"""the digest of full's test set, v2 (``curiobot model-set``): a change of the world, of fusion
or of the procedure changes it — then bump ``TEST_VERSION`` and say so."""


def test_the_learnt_model_is_judged_on_one_test_set_that_covers_the_world():
    from curiobot.experiment import model
    from curiobot.services.motivation.learner import Learner
    from curiobot.shared.layout import SENSOR_DIM, SM_DIM
    from curiobot.shared.loading import load_run_config

    cfg = load_run_config(scenario="full", seed=3)
    ts = model.test_set(cfg)
    assert ts.digest() == FULL_SET_SHA256  # regenerated bit for bit
    assert ts.counts() == {name: model.PER_STRATUM for name in model.strata_of(load_arena("two_rooms"))}
    assert ts.sm.shape == (7 * model.PER_STRATUM, SM_DIM) and ts.s.shape == (7 * model.PER_STRATUM, SENSOR_DIM)
    beam, fid = INDEX["gripper_beam"], INDEX["fiducial_x"]
    rows = dict(zip(("sm", "s"), (ts.sm, ts.s)))
    between = [i for i, name in enumerate(ts.strata) if name == "between the paddles"]
    assert all(rows["sm"][i, beam] >= 0.5 for i in between)  # the object between the paddles
    seen = [i for i, name in enumerate(ts.strata) if name == "object seen"]
    assert all(rows["sm"][i, fid] < 1.0 for i in seen)  # the fiducial in view
    model._cache.clear()
    again = model.test_set(load_run_config(scenario="full", seed=9, condition="random"))
    assert again.digest() == ts.digest()  # one set for every run of the scenario, whatever its seed
    naive = Learner(SM_DIM, SENSOR_DIM, cfg.motivation)
    taught = Learner(SM_DIM, SENSOR_DIM, cfg.motivation)
    for sm, s in zip(ts.sm, ts.s):
        taught.observe(sm, s)
    assert model.model_error(taught, cfg) < 0.01 < model.model_error(naive, cfg)


def test_the_model_is_judged_at_fixed_steps_as_if_the_run_had_stopped_there():
    from curiobot.experiment import model
    from curiobot.experiment.matrix import Job, run_job
    from curiobot.runner import run
    from curiobot.shared.loading import load_run_config

    cfg = load_run_config(scenario="gripping", condition="intrinsic", seed=2)  # a limit of 3,000 steps
    row, _ = run_job(Job("gripping", "intrinsic", 2, cfg=cfg))
    for k in (1000, 2500):
        learner = run(cfg, steps=k).services["motivation"].core.learner
        assert row[f"model_error_{k}"] == model.model_error(learner, cfg)
    assert row["model_error_1000"] != row["model_error_2500"]
    assert row["model_error_5000"] is None and row["model_error_10000"] is None  # beyond the limit
    ends_early = model.ModelProbe(cfg)
    ends_early.errors[1000] = 0.5
    assert ends_early.columns(0.25) == {
        "model_error_1000": 0.5,
        "model_error_2500": 0.25,  # the run ended before it: its model as it ended
        "model_error_5000": None,
        "model_error_10000": None,
    }


def test_model_set_prints_the_strata_and_the_digest_and_writes_the_set(tmp_path):
    out = run_cli("model-set", "--scenario", "full", "--out", str(tmp_path / "set.npz"))
    assert out.returncode == 0 and FULL_SET_SHA256 in out.stdout and "doorway" in out.stdout
    saved = np.load(tmp_path / "set.npz")
    assert saved["sm"].shape == (420, 28) and list(saved["strata"]).count("grip") == 60
    bad = run_cli("model-set", "--scenario", "nope")
    assert bad.returncode == 2 and "unknown scenario 'nope'" in bad.stderr
