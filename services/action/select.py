"""Eq. 3: the (action, region) of greatest expected reward for the current S(t).

The paper samples 100,000 actions, finds the region each falls in given S(t) and
takes the argmax of its region's value. S(t) is fixed within a step, so only leaves
whose box contains S(t) on the sensor dimensions can be hit, and the argmax over
uniform samples is (up to sampling) "the best such region, ties shared in proportion
to the motor volume each offers, then a uniform action inside its motor box".
``select_exact`` does that; ``select_sampled`` is the literal sampled version, kept as
the test oracle and the benchmark's baseline.

Motor coordinates are normalised: v and w continuous in [0, 1], the gripper one of
three levels (open 0, none 0.5, close 1), each level a third of that dimension's
measure. A scenario may pin a dimension at 0.5 (w = 0, or gripper "none").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from curiobot.services.action.conditions import Valuation
from curiobot.services.action.mirror import RegionMirror
from curiobot.shared.layout import LEVELS


@dataclass(frozen=True)
class MotorSpace:
    """Which motor dimensions the scenario lets the robot use (others pinned at 0.5), and
    which translational commands: [v_low, v_high] of the normalised v (the whole [0, 1]
    unless the safety filter's bounds at S(t) restrict it, ``[action.safety] kind = "restrict"``)."""

    translational: bool = True
    rotational: bool = True
    gripper: bool = True
    v_low: float = 0.0
    v_high: float = 1.0

    @property
    def unrestricted(self) -> MotorSpace:
        """The same space with every translational command allowed."""
        if self.v_low == 0.0 and self.v_high == 1.0:
            return self
        return dataclasses.replace(self, v_low=0.0, v_high=1.0)

    def allows(self, action: np.ndarray) -> bool:
        """Whether ``action`` (normalised) is one this space can choose."""
        for d, free in ((0, self.translational), (1, self.rotational), (2, self.gripper)):
            if not free and action[d] != 0.5:
                return False
        return self.v_low <= action[0] <= self.v_high if self.translational else True

    def _range(self, d: int) -> tuple[float, float]:
        return (self.v_low, self.v_high) if d == 0 else (0.0, 1.0)

    def measure(self, lo: np.ndarray, hi_open: np.ndarray) -> float:
        """Measure of (box ∩ allowed actions), each dimension's total being 1."""
        m = 1.0
        for d, free in ((0, self.translational), (1, self.rotational)):
            if free:
                low, high = self._range(d)
                m *= max(0.0, min(hi_open[d], high) - max(lo[d], low))
            elif not lo[d] <= 0.5 < hi_open[d]:
                return 0.0
        if self.gripper:
            m *= sum(1 for g in LEVELS if lo[2] <= g < hi_open[2]) / 3.0
        elif not lo[2] <= 0.5 < hi_open[2]:
            return 0.0
        return m

    def measure_many(self, lo: np.ndarray, hi_open: np.ndarray) -> np.ndarray:
        """``measure`` of many boxes at once: lo, hi_open of shape (n, 3) -> (n,), the same arithmetic."""
        m = np.ones(len(lo))
        for d, free in ((0, self.translational), (1, self.rotational)):
            if free:
                low, high = self._range(d)
                m = m * np.maximum(0.0, np.minimum(hi_open[:, d], high) - np.maximum(lo[:, d], low))
            else:
                m = np.where((lo[:, d] <= 0.5) & (0.5 < hi_open[:, d]), m, 0.0)
        if self.gripper:
            levels = sum(((lo[:, 2] <= g) & (g < hi_open[:, 2])).astype(float) for g in LEVELS)
            m = m * (levels / 3.0)
        else:
            m = np.where((lo[:, 2] <= 0.5) & (0.5 < hi_open[:, 2]), m, 0.0)
        return m

    def sample_in(self, rng: np.random.Generator, lo: np.ndarray, hi_open: np.ndarray) -> np.ndarray:
        """A uniform action inside (box ∩ allowed); the box must have positive measure.

        One draw of three uniforms serves all dimensions (a generator call costs more
        than the arithmetic here)."""
        u = rng.random(3).tolist()
        a = [0.5, 0.5, 0.5]
        for d, free in ((0, self.translational), (1, self.rotational)):
            if free:
                low, high = self._range(d)
                low, high = max(lo[d], low), min(hi_open[d], high)
                a[d] = low + u[d] * (high - low)
        if self.gripper:
            levels = [g for g in LEVELS if lo[2] <= g < hi_open[2]]
            a[2] = levels[min(int(u[2] * len(levels)), len(levels) - 1)]
        return np.array(a)

    def sample(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        """Uniform allowed actions: one (3,) or n of them (n, 3)."""
        size = 1 if n is None else n
        a = np.full((size, 3), 0.5)
        if self.translational:
            a[:, 0] = rng.uniform(self.v_low, self.v_high, size)
        if self.rotational:
            a[:, 1] = rng.uniform(0.0, 1.0, size)
        if self.gripper:
            a[:, 2] = np.asarray(LEVELS)[rng.integers(0, 3, size)]
        return a[0] if n is None else a


@dataclass(frozen=True)
class Choice:
    region: int
    action: np.ndarray
    value: float
    bin: int = 0


def select_exact(
    mirror: RegionMirror,
    s: np.ndarray,
    t: int,
    valuation: Valuation,
    motor: MotorSpace,
    rng: np.random.Generator,
    keep: np.ndarray | None = None,
) -> Choice | None:
    """The exact fast form of eq. 3 over (leaf, motor bin) cells (None if no cell admits an
    allowed action). A cell is the leaf's motor box cut by the bin's box.

    ``keep`` (``[action] persist``): an allowed action returned as it is, with no draw, when
    its cell is one of the best: every action of a best cell maximises eq. 3, so this
    breaks the tie toward it instead of by a uniform draw."""
    best, best_value = _best_cells(mirror, s, t, valuation, motor)
    if not best:
        return None
    if keep is not None and motor.allows(keep):
        rid, b = mirror.cell_of(np.concatenate([s, keep]))
        if any(mirror.ids[i] == rid and kb == b for i, kb, _ in best):
            return Choice(rid, keep.copy(), float(best_value), b)
    if len(best) == 1:
        i, b, _ = best[0]
    else:  # the first of many uniform samples to land in a tied cell lands in proportion to volume
        weights = np.array([m for _, _, m in best])
        i, b, _ = best[int(rng.choice(len(best), p=weights / weights.sum()))]
    ns = len(s)
    lo = np.maximum(mirror.lower[i, ns:], mirror.bin_lower[b])
    hi = np.minimum(mirror.upper_open[i, ns:], mirror.bin_upper[b])
    action = motor.sample_in(rng, lo, hi)
    return Choice(mirror.ids[i], action, float(best_value), b)


def best_value(mirror: RegionMirror, s: np.ndarray, t: int, valuation: Valuation, motor: MotorSpace) -> float | None:
    """Eq. 3's maximum at S(t) without choosing (no draw): None if no cell admits an allowed action."""
    best, value = _best_cells(mirror, s, t, valuation, motor)
    return float(value) if best else None


def _best_cells(
    mirror: RegionMirror, s: np.ndarray, t: int, valuation: Valuation, motor: MotorSpace
) -> tuple[list[tuple[int, int, float]], float]:
    """The cells of greatest value at S(t) as (leaf index, bin, allowed measure), and that value."""
    ns = len(s)
    best: list[tuple[int, int, float]] = []
    best_value = -np.inf
    one_bin = mirror.bins.count == 1
    for i in mirror.containing(s).tolist():
        rid = mirror.ids[i]
        lo_leaf, hi_leaf = mirror.lower[i, ns:], mirror.upper_open[i, ns:]
        if one_bin:  # IAC as published: the cell is the leaf
            cells = [(0, motor.measure(lo_leaf, hi_leaf))]
        else:  # a region's box never changes (a split makes new ids): its cells' measures are cached
            cells = _cells(mirror, rid, motor, lo_leaf, hi_leaf)
        for b, m in cells:
            if m <= 0.0:
                continue
            v = valuation.value(mirror, rid, b, t)
            if v > best_value:
                best, best_value = [(i, b, m)], v
            elif v == best_value:
                best.append((i, b, m))
    return best, best_value


def _cells(
    mirror: RegionMirror, rid: int, motor: MotorSpace, lo_leaf: np.ndarray, hi_leaf: np.ndarray
) -> list[tuple[int, float]]:
    """(bin, measure > 0) of a leaf's cells in ``motor``: cached for the unrestricted space
    with each cell's v range, so a restriction of v (a new one every step) only rescales."""
    whole = motor.unrestricted
    cached = mirror.cells.get((rid, whole))
    if cached is None:
        lo, hi = np.maximum(lo_leaf, mirror.bin_lower), np.minimum(hi_leaf, mirror.bin_upper)
        measures = whole.measure_many(lo, hi)
        cached = [
            (b, float(measures[b]), float(max(lo[b, 0], 0.0)), float(min(hi[b, 0], 1.0)))
            for b in np.flatnonzero(measures > 0.0).tolist()
        ]
        mirror.cells[(rid, whole)] = cached
    if motor == whole or not motor.translational:
        return [(b, m) for b, m, _, _ in cached]
    out = []
    for b, m, v_lo, v_hi in cached:
        kept = min(v_hi, motor.v_high) - max(v_lo, motor.v_low)
        if kept > 0.0:
            out.append((b, m * kept / (v_hi - v_lo)))
    return out


def select_sampled(
    mirror: RegionMirror,
    s: np.ndarray,
    t: int,
    valuation: Valuation,
    motor: MotorSpace,
    rng: np.random.Generator,
    candidates: int = 100_000,
) -> Choice | None:
    """The literal form: sample candidate actions, value each by its (region, bin), take the argmax.

    The sensor part of every candidate SM is S(t), so each leaf's sensor-side test is
    done once per leaf rather than once per candidate; the motor side per candidate.
    """
    ns = len(s)
    actions = motor.sample(rng, candidates)
    values = np.full(candidates, -np.inf)
    region = np.full(candidates, -1)
    cell_bin = mirror.bins.of_motor(actions)
    sensor_in = np.asarray(((mirror.lower[:, :ns] <= s) & (s < mirror.upper_open[:, :ns])).all(axis=1))
    for i in range(len(mirror.ids)):
        if not sensor_in[i]:
            continue
        inside = ((mirror.lower[i, ns:] <= actions) & (actions < mirror.upper_open[i, ns:])).all(axis=1)
        for b in np.unique(cell_bin[inside]).tolist():
            here = inside & (cell_bin == b)
            values[here] = valuation.value(mirror, mirror.ids[i], b, t)
            region[here] = mirror.ids[i]
    j = int(np.argmax(values))
    if region[j] < 0:
        return None
    return Choice(int(region[j]), actions[j], float(values[j]), int(cell_bin[j]))
