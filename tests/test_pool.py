"""``curiobot pool``: blocks of one experiment on other seeds, as one experiment over all of them."""

from __future__ import annotations

import json

import pytest

from tests.conftest import run_cli


def experiment(out, first_seed: int, seeds: int, *extra: str):
    done = run_cli(
        "experiment",
        "--scenarios",
        "reach_goal",
        "--conditions",
        "random,intrinsic",
        "--set",
        "motivation.k=3,5",
        "--seeds",
        str(seeds),
        "--first-seed",
        str(first_seed),
        "--out",
        str(out),
        "--jobs",
        "2",
        "--quiet",
        *extra,
    )
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="module")
def blocks(tmp_path_factory):
    root = tmp_path_factory.mktemp("pool")
    return (
        experiment(root / "a", 0, 2),
        experiment(root / "b", 2, 2),
        experiment(root / "whole", 0, 4),
    )


def tables(path) -> list[str]:
    """summary.md without its first lines (the command, the seeds)."""
    return (path / "summary.md").read_text().split("Steps to goal", 1)[1].splitlines()


def test_pooling_two_blocks_gives_what_one_experiment_over_their_seeds_gives(blocks, tmp_path):
    a, b, whole = blocks
    done = run_cli("pool", str(a), str(b), "--out", str(tmp_path / "pooled"), "--quiet")
    assert done.returncode == 0, done.stderr
    pooled = tmp_path / "pooled"
    assert (pooled / "results.csv").read_bytes() == (whole / "results.csv").read_bytes()
    assert tables(pooled) == tables(whole)
    assert "4 seeds a cell (seeds 0-3)" in (pooled / "summary.md").read_text()
    assert json.loads((pooled / "cells.json").read_text()) == json.loads((whole / "cells.json").read_text())
    assert (pooled / "steps_to_goal.png").stat().st_size > 0
    provenance = json.loads((pooled / "experiment.json").read_text())
    assert [b["folder"] for b in provenance["blocks"]] == [str(a), str(b)] and provenance["seeds"] == [0, 1, 2, 3]
    assert all("--first-seed" in b["command"] for b in provenance["blocks"])


def test_blocks_that_are_not_one_experiment_are_refused_in_one_line(blocks, tmp_path):
    a, b, whole = blocks
    other = experiment(tmp_path / "other", 10, 2, "--config", "deploy/overlays/restrict-safety.toml")
    for args, why in (
        ((str(a), str(a)), "seed 0 of reach_goal/random is in both"),
        ((str(a), str(whole)), "is in both"),
        ((str(a), str(other)), "different configurations"),
        ((str(a), str(tmp_path / "nowhere")), "no results.csv"),
        ((str(a),), "two or more"),
    ):
        done = run_cli("pool", *args, "--out", str(tmp_path / "out"))
        assert done.returncode == 2, (args, done.stdout)
        assert why in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
        assert "Traceback" not in done.stderr


def test_the_seeds_line_names_runs_of_seeds():
    from curiobot.experiment.pool import _ranges

    assert _ranges([0, 1, 2, 7]) == "seeds 0-2, 7"
    assert _ranges([1, 3, 4]) == "seeds 1, 3-4"
    assert _ranges([5]) == "seeds 5"


def test_the_goal_room_plot_draws_a_line_per_cell_of_full_runs(tmp_path):
    from curiobot.experiment.plots import plot_goal_room

    rows = [
        {"scenario": "full", "condition": c, "step_limit": "100", "goal_room_step": s}
        for c, s in (("random", ""), ("random", "40"), ("intrinsic", "10"), ("intrinsic", 20))
    ]
    path = plot_goal_room(rows, ["random", "intrinsic"], tmp_path)
    assert path == tmp_path / "goal_room.png" and path.stat().st_size > 1000
    assert plot_goal_room([{**r, "scenario": "reach_goal"} for r in rows], ["random"], tmp_path / "none") is None


def test_tradeoff_puts_the_cells_of_several_folders_on_one_plot(tmp_path):
    # the committed 40-seed blocks: copies of the 40-seed blocks the research log quotes (tests/data)
    done = run_cli(
        "tradeoff",
        "defaults=tests/data/results-own/seeds-0-39",
        "tests/data/results-hold/seeds-0-39",
        "--conditions",
        "random,intrinsic",
        "--out",
        str(tmp_path / "t.png"),
        "--json",
    )
    assert done.returncode == 0, done.stderr
    pts = {(p["folder"], p["cell"]): p for p in json.loads(done.stdout)}
    hold = "results-hold/seeds-0-39"
    assert pts[(hold, "random [action.hold=3]")]["goal_room"] == 27 / 40
    assert pts[(hold, "random [action.hold=5]")]["goal_room"] == 32 / 40
    paper_random = pts[("defaults", "random [motivation.split_histories=held, action.safety=clip]")]
    assert paper_random["runs"] == 40 and paper_random["stalled_ci"][0] < paper_random["stalled"]
    # the unheld cells of the hold folder are the defaults' runs: named, not drawn twice
    assert (hold, "random [action.hold=1]") not in pts and (hold, "intrinsic [action.hold=1]") not in pts
    assert f"{hold}: random [action.hold=1]" in paper_random["same_runs"]
    assert (tmp_path / "t.png").stat().st_size > 10_000


def test_tradeoff_draws_only_the_cells_with_the_settings_after_an_at(tmp_path):
    steady = 'tests/data/results-release/seeds-0-39@action.safety="restrict";action.hold=3;action.reverse_creep=false'
    done = run_cli("tradeoff", f"steady={steady}", "--out", str(tmp_path / "t.png"), "--json")
    assert done.returncode == 0, done.stderr
    pts = json.loads(done.stdout)
    assert [p["cell"].split()[0] for p in pts] == ["random", "intrinsic"]  # 2 of the sweep's 16 cells
    assert all("safety=restrict, action.hold=3" in p["cell"] and "reverse_creep=false" in p["cell"] for p in pts)
    assert pts[1]["goal_room"] == 28 / 40  # the steady body, as the results pages quote it


def test_tradeoff_refuses_what_it_cannot_plot_in_one_line(tmp_path):
    for args, said in (
        (("tests/data/results-hold/seeds-0-39@action.hold=7", "--out", str(tmp_path / "t.png")), "no full cell has"),
        (("tests/data/results-hold/seeds-0-39", "--out", str(tmp_path / "t.svg")), "give a .png file"),
        ((str(tmp_path), "--out", str(tmp_path / "t.png")), "no results.csv"),
        (
            ("tests/data/results-hold/seeds-0-39", "--conditions", "extrinsic", "--out", str(tmp_path / "t.png")),
            "no full",
        ),
    ):
        done = run_cli("tradeoff", *args)
        assert done.returncode == 2 and said in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr


def test_every_experiment_and_pool_with_full_runs_draws_the_tradeoff(tmp_path):
    from curiobot.experiment.plots import plot_tradeoff_of

    rows = [
        {"scenario": "full", "condition": c, "settings": "", "seed": s, "goal_room_step": g, "stalled_steps": n}
        for c, s, g, n in (
            ("random", 0, None, 3),
            ("random", 1, 40, 9),
            ("intrinsic", 0, 10, 150),
            ("intrinsic", 1, 20, 90),
        )
    ]
    path = plot_tradeoff_of(rows, tmp_path)
    assert path == tmp_path / "tradeoff.png" and path.stat().st_size > 1000
    assert plot_tradeoff_of([{**r, "scenario": "reach_goal"} for r in rows], tmp_path / "none") is None


def test_compare_prints_for_cells_of_two_folders_what_a_summary_prints_for_a_pair(blocks):
    a, b, whole = blocks
    done = run_cli("compare", f"random:{whole}@motivation.k=3", f"intrinsic:{whole}@motivation.k=3")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.replace(f" ({whole})", "").splitlines()
    assert lines[0] == "### reach_goal (4 and 4 runs, the same seeds)"
    summary = (whole / "summary.md").read_text().splitlines()
    assert lines[1].startswith("- intrinsic [motivation.k=3] vs random [motivation.k=3]: median difference")
    assert all(line in summary for line in lines[1:])  # the experiment's own verdicts, word for word
    across = run_cli("compare", f"random:{a}@motivation.k=5", f"intrinsic:{whole}@motivation.k=5")
    assert across.returncode == 0 and "(2 and 4 runs, other seeds)" in across.stdout, across.stderr


def test_compare_refuses_a_side_it_cannot_read_in_one_line(blocks, tmp_path):
    a, b, whole = blocks
    for args, why in (
        ((f"random:{a}", f"intrinsic:{a}@motivation.k=3"), "matches 2 cells"),
        ((f"walk:{a}", f"intrinsic:{a}@motivation.k=3"), "expected CONDITION:DIR"),
        ((str(a), f"intrinsic:{a}@motivation.k=3"), "expected CONDITION:DIR"),
        ((f"random:{a}@motivation.k=9", f"intrinsic:{a}@motivation.k=3"), "no random runs with the settings"),
        ((f"random:{tmp_path / 'nowhere'}", f"intrinsic:{a}@motivation.k=3"), "no results.csv"),
    ):
        done = run_cli("compare", *args)
        assert done.returncode == 2, (args, done.stdout)
        assert why in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    scenario = run_cli("compare", f"random:{a}@motivation.k=3", f"intrinsic:{a}@motivation.k=3", "--scenarios", "full")
    assert scenario.returncode == 2 and "no scenario of full has runs on both sides" in scenario.stderr
