"""``curiobot bench action``: the exact eq.-3 selector against the 100,000-candidate oracle.

Region tables of 10, 100 and 1,000 leaves are grown by random splits on sensor and
motor dimensions, with the default motor bins (sign v × sign w × gripper level) and a
random LP per (leaf, bin); both selectors decide for the same S(t) in the same run, so
the ratio is meaningful on a noisy machine.
"""

from __future__ import annotations

import time

import numpy as np

from curiobot.services.action.mirror import RegionMirror
from curiobot.services.action.select import MotorSpace, select_exact, select_sampled
from curiobot.shared.bins import MotorBins
from curiobot.shared.messages import Learning, Split


class _LP:
    name = "lp"
    greedy = True

    def value(self, mirror: RegionMirror, rid: int, b: int, t: int) -> float:
        return mirror.lp.get((rid, b), 0.0)


def grown_mirror(leaves: int, rng: np.random.Generator, bins: MotorBins | None = None) -> RegionMirror:
    """A mirror of ``leaves`` leaves by random splits, every (leaf, bin) with a random LP."""
    mirror = RegionMirror(bins=bins)
    next_id = 1
    while len(mirror.ids) < leaves:
        i = int(rng.integers(len(mirror.ids)))
        dim = int(rng.integers(28))
        lo, hi = mirror.lower[i, dim], min(mirror.upper[i, dim], 1.0)
        value = float(rng.uniform(lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo)))
        split = Split(parent=mirror.ids[i], dim=dim, value=value, low=next_id, high=next_id + 1)
        mirror.on_learning(Learning(t=0, region=-1, error=0, mean_error=0, lp=0, region_count=0, split=split))
        next_id += 2
    for rid in mirror.ids:
        for b in range(mirror.bins.count):
            mirror.lp[(rid, b)] = float(rng.normal())
    return mirror


def bench_action(args: object) -> dict[str, float]:
    rng = np.random.default_rng(0)
    out = {}
    for n in (10, 100, 1000):
        mirror = grown_mirror(n, rng, MotorBins(offset=25))
        states = rng.uniform(0, 1, (200, 25))
        start = time.perf_counter()
        for s in states:
            select_exact(mirror, s, 0, _LP(), MotorSpace(), rng)
        exact = (time.perf_counter() - start) / len(states)
        reps = 20 if n < 1000 else 5
        start = time.perf_counter()
        for s in states[:reps]:
            select_sampled(mirror, s, 0, _LP(), MotorSpace(), rng, candidates=100_000)
        oracle = (time.perf_counter() - start) / reps
        out[f"exact_us_{n}_regions"] = round(1e6 * exact, 1)
        out[f"oracle_ms_{n}_regions"] = round(1e3 * oracle, 2)
        out[f"speedup_{n}_regions"] = round(oracle / exact, 1)
    return out
