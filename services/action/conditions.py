"""The reward settings (conditions): what a region is worth to action selection.

Eq. 1 over the kinds a condition admits (``shared/reward_kinds.py``): intrinsic (LP only),
extrinsic (+ the extrinsic kinds: collision, grip, fiducial), interactive (+ every kind: the
tutor's too). The baselines: max_error (IAC's MAX: the
region with the highest mean error) and random (no greedy choice at all).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

from curiobot.services.action.mirror import RegionMirror
from curiobot.shared import reward_kinds
from curiobot.shared.config import RewardsConfig


@dataclass(frozen=True)
class RewardSum:
    """Eq. 1 for one (region n, motor bin): alpha_lp · LP + sum over admitted kinds of alpha_i · r_n^i(t - 1)
    (LP with the revisit bonus when ``rewards.revisit`` > 0), plus gamma · the cell's
    continuation when ``[action.horizon] gamma`` > 0 (RegionMirror.continuation)."""

    name: str
    kinds: tuple[str, ...]
    rewards: RewardsConfig
    greedy: bool = True

    @cached_property
    def alphas(self) -> tuple[tuple[str, float], ...]:
        """(kind, alpha_kind) of the admitted kinds (looked up once, not per value)."""
        weight = {k.name: k for k in reward_kinds.KINDS}
        return tuple((kind, weight[kind].alpha(self.rewards)) for kind in self.kinds)

    def value(self, mirror: RegionMirror, rid: int, b: int, t: int) -> float:
        cell = (rid, b)
        lp = mirror.lp.get(cell, mirror.prior)
        beta = self.rewards.revisit
        if beta:  # the revisit bonus (RewardsConfig.revisit)
            lp += beta * math.sqrt(math.log1p(max(t, 0)) / (1 + mirror.seen.get(cell, 0)))
        v = self.rewards.alpha_lp * lp
        terms = mirror.terms.get(cell)
        if terms:  # a term valued at t0 is worth value · phi^(t - t0) at t (exact: see RegionMirror)
            phi = self.rewards.phi
            for kind, alpha in self.alphas:
                entry = terms.get(kind)
                if entry is not None:
                    v += alpha * (entry[0] * phi ** (t - entry[1]))
        if mirror.horizon:
            v += mirror.horizon * mirror.continuation.get(cell, 0.0)
        return v


@dataclass(frozen=True)
class MaxError:
    """IAC's MAX baseline: go where the prediction error is highest."""

    name: str = "max_error"
    greedy: bool = True

    def value(self, mirror: RegionMirror, rid: int, b: int, t: int) -> float:
        return mirror.mean_error.get((rid, b), 0.0)


@dataclass(frozen=True)
class RandomActions:
    name: str = "random"
    greedy: bool = False

    def value(self, mirror: RegionMirror, rid: int, b: int, t: int) -> float:
        return 0.0


class Valuation(Protocol):
    """What a region is worth to action selection under one condition."""

    @property
    def name(self) -> str: ...

    @property
    def greedy(self) -> bool:
        """False: no greedy choice at all (the random baseline)."""
        ...

    def value(self, mirror: RegionMirror, rid: int, b: int, t: int) -> float: ...


def condition(name: str, rewards: RewardsConfig) -> Valuation:
    """The valuation of a condition name (chosen once, at the entry point)."""
    extrinsic, every = reward_kinds.extrinsic(), tuple(k.name for k in reward_kinds.KINDS)
    table: dict[str, Callable[[], Valuation]] = {
        "intrinsic": lambda: RewardSum("intrinsic", (), rewards),
        "extrinsic": lambda: RewardSum("extrinsic", extrinsic, rewards),
        "interactive": lambda: RewardSum("interactive", every, rewards),
        "max_error": MaxError,
        "random": RandomActions,
    }
    if name not in table:
        raise ValueError(f"unknown condition {name!r}")
    return table[name]()
