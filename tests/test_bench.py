"""The benchmarks' own machinery (their figures are printed by ``curiobot bench``, not asserted)."""

from __future__ import annotations

import subprocess

import pytest

from curiobot.bench import ring_steps_per_second


@pytest.mark.integration
@pytest.mark.parametrize(
    ("messages", "peers"), [(False, False), (True, False), (False, True)], ids=["bytes", "percepts", "peers"]
)
def test_the_relay_ring_passes_a_message_round_its_processes_and_leaves_none_behind(messages, peers):
    rate = ring_steps_per_second(3, laps=200, messages=messages, peers=peers)
    assert 1.0 < rate < 1e6
    left = subprocess.run(["pgrep", "-f", "curiobot.bench import relay"], capture_output=True, text=True)
    assert left.stdout == ""
