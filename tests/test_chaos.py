"""``curiobot chaos``: seeded random faults over a lock-step set, which ends as ``curiobot run``.

The schedule is a pure function of the seed (unit tests); the integration test strikes a real
secured set with 20 faults over a 3,000-step run — kill -9 of services and the router, bursts
of several at once, SIGSTOP/SIGCONT, floods and forgeries sent with the keys' own logins — and
the command itself checks the end against the in-process run (final step and pose, each step
recorded once, collisions and tutor rewards in the recording, ``rerun rrd verify``).
"""

from __future__ import annotations

import json

import pytest

from curiobot.commands.chaos import KINDS, TARGETS, forgeries, owner, schedule
from curiobot.shared import messages as m
from tests.conftest import run_cli


def test_the_schedule_is_drawn_from_the_seed_alone_within_the_run():
    first = schedule(7, 40, 3000)
    assert first == schedule(7, 40, 3000) and first != schedule(8, 40, 3000)
    assert len(first) == 40 and [f.step for f in first] == sorted(f.step for f in first)
    assert all(150 <= f.step < 2700 for f in first)
    assert {f.kind for f in schedule(0, 200, 3000)} == set(KINDS)
    lies = forgeries(0)
    for f in schedule(0, 200, 3000):
        if f.kind in ("kill", "stop"):
            assert len(f.targets) == 1 and f.targets[0] in TARGETS
        elif f.kind == "burst":
            assert 2 <= len(f.targets) <= 3 and len(set(f.targets)) == len(f.targets)
        elif f.kind == "forge":
            assert not isinstance(lies[f.forgery], m.TutorReward)  # a person's to send: no lie
        assert f.describe()
    assert owner(m.Motor) == "action" and owner(m.Control) == "world" and owner(m.TutorReward) == "person"


@pytest.mark.integration
def test_twenty_faults_over_a_lockstep_run_end_as_the_in_process_run():
    done = run_cli("chaos", "--seed", "0", "--faults", "20", "--steps", "3000", "--json", timeout=900)
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout)
    assert figures["ended_as_in_process"] and figures["mismatches"] == []
    assert figures["faults"] == 20 and figures["by_kind"] == {
        k: n for k in KINDS if (n := sum(f.kind == k for f in schedule(0, 20, figures["steps_run"])))
    }
    assert figures["killed"] >= 5 and figures["recovery_s_max"] is not None
    assert figures["replay"] == "curiobot chaos --seed 0 --faults 20 --steps 3000 --scenario full"


@pytest.mark.integration
def test_faults_over_a_composed_set_end_as_the_in_process_run():
    """The same faults over ``up --compose host``: a kill, a stop or a burst on any loop service
    strikes the one process they share (once, however many of its services a burst names),
    floods and forgeries meet members that take a carried key only from their group."""
    done = run_cli(
        "chaos", "--seed", "3", "--faults", "10", "--steps", "2000", "--compose", "host", "--json", timeout=900
    )
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout)
    assert figures["ended_as_in_process"] and figures["mismatches"] == []
    assert figures["killed"] >= 2 and figures["by_kind"].get("forge", 0) + figures["by_kind"].get("flood", 0) >= 1
    assert figures["replay"].endswith("--scenario full --compose host")


def test_a_composition_chaos_cannot_run_is_one_line():
    done = run_cli("chaos", "--compose", "world+recorder")
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "recorder cannot be composed" in done.stderr
