"""The benchmarks' own machinery (their figures are printed by ``curiobot bench``, not asserted)."""

from __future__ import annotations

import subprocess

import pytest

from curiobot.bench import relay_ring


@pytest.mark.integration
@pytest.mark.parametrize(
    ("messages", "peers"), [(False, False), (True, False), (False, True)], ids=["bytes", "percepts", "peers"]
)
def test_the_relay_ring_passes_a_message_round_its_processes_and_leaves_none_behind(messages, peers):
    laps = 200
    ring = relay_ring(3, laps=laps, messages=messages, peers=peers)
    assert ring.laps_per_second > 0
    # every timed lap and every warm-up lap went through both other relays, nothing was lost
    # or duplicated beyond the start-up's strays, and the last relay took all three keys
    assert all(laps + laps // 10 + 1 <= n <= laps + laps // 10 + 100 for n in ring.forwarded)
    assert 3 * (laps + laps // 10 + 1) <= ring.seen <= 3 * (laps + laps // 10 + 100)
    left = subprocess.run(["pgrep", "-f", "curiobot.bench import relay"], capture_output=True, text=True)
    assert left.stdout == ""


def test_the_checkpoint_bench_measures_every_checkpointed_core():
    import json

    from curiobot import registry
    from tests.conftest import run_cli

    done = run_cli("bench", "checkpoint", "--steps", "300", "--json")
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout)
    for name in [s.name for s in registry.SPECS if s.checkpoints] + ["motivation"]:
        assert figures[f"{name}_bytes"] > 0 and figures[f"{name}_ms"] >= 0, name
    assert 0 < figures["largest_share_of_period"] < 1
