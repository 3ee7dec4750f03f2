"""A region's error history and its learning progress (IAC; paper §III).

Errors are kept in the region's own clock. The mean error <e(t)> is taken over the
last theta + 1 errors, and the signed learning progress is
LP(t) = <e(t - tau)> - <e(t)>: a fall in error is progress, a rise is negative
progress. Until a region has seen more than tau errors its LP is 0.

What a region is worth to curiosity (its intrinsic reward r^l) is one of three measures,
built once from ``[motivation.progress]`` (its ``kind`` picks the class, ``MEASURES``):
- ``PaperLP`` ("paper", the default): r^l = LP, as the paper and IAC define it. Greedy
  eq. 3 then prefers a perfectly predicted situation (LP exactly 0: a stall against a
  wall, the mastered) to any region whose error is rising or merely fluctuating.
- ``RobustLP`` ("robust", an option): only progress beyond its own noise counts, and
  what has been tried little is worth trying. r^l = max(0, LP - z·SE) + β / sqrt(1 + n),
  SE the standard error of the difference of the two window means (so fluctuation in
  noise counts as 0), n the errors the cell has seen (a count-based exploration bonus,
  as MBIE-EB's β/√n: never-tried and mastered cells are no longer tied, the mastered
  one having been tried). Measured (the results pages): it ends the wall trap, but on the
  three-activity test it spreads its choices almost evenly, noise included — a 26-error
  window sees too little of a slow learner's progress to tell it from noise.
- ``TrendLP`` ("trend", an option): the fall of the error's least-squares trend over the
  cell's last ``window`` errors, beyond z standard errors, plus the same bonus.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from curiobot.shared.config import PaperProgress, ProgressSettings, RobustProgress, TrendProgress


class ErrorHistory:
    """The last theta + tau + 1 errors, in a compact array of doubles (a leaf holds one
    history per motor bin: a deque of float objects would cost ~4x the memory)."""

    __slots__ = ("errors", "held", "seen", "size", "tau", "theta")

    def __init__(
        self,
        theta: int,
        tau: int,
        errors: Iterable[float] | None = None,
        seen: int | None = None,
        keep: int = 0,
    ) -> None:
        self.theta = theta
        self.tau = tau
        self.size = max(theta + tau + 1, keep)
        self.errors = array("d", errors or ())
        self.seen = len(self.errors) if seen is None else seen
        """every error this history has been given (the kept ones are the last ``size``)."""
        self.held: tuple[float, float] | None = None
        """(mean error, r^l) to report instead of this history's own until its next error
        (``split_histories = "held"``: a new leaf's cell keeps its parent's value until tried)."""
        if len(self.errors) > self.size:
            del self.errors[: len(self.errors) - self.size]

    def add(self, e: float) -> None:
        self.held = None
        self.errors.append(e)
        self.seen += 1
        if len(self.errors) > self.size:
            del self.errors[0]

    def copy(self) -> ErrorHistory:
        twin = ErrorHistory(self.theta, self.tau, self.errors, self.seen, self.size)
        twin.held = self.held
        return twin

    def stats(self) -> tuple[float, float]:
        """(<e(t)>, LP): the mean of the last theta + 1 errors and
        LP = <e(t - tau)> - <e(t)> (windows shorter at the start; LP 0 until n > tau)."""
        errs = list(self.errors)
        n = len(errs)
        if n == 0:
            return 0.0, 0.0
        w = self.theta + 1
        now = errs[-w:]
        mean = sum(now) / len(now)
        if n <= self.tau:
            return mean, 0.0
        past = errs[max(0, n - self.tau - w) : n - self.tau]
        return mean, sum(past) / len(past) - mean


class Progress(Protocol):
    """What a region (or cell) is worth to curiosity: (mean error, intrinsic reward r^l)."""

    @property
    def prior(self) -> float:
        """r^l of a cell that has seen nothing yet."""
        ...

    @property
    def keep(self) -> int:
        """How many errors a cell's history keeps beyond the paper's windows."""
        ...

    def __call__(self, history: ErrorHistory) -> tuple[float, float]: ...


@dataclass(frozen=True)
class PaperLP:
    """r^l = LP(t) = <e(t - tau)> - <e(t)>, signed (the paper, IAC)."""

    prior: float = 0.0
    full_windows: bool = False
    """LP 0 until both windows are full (n >= tau + theta + 1), not from n > tau on partial,
    overlapping windows."""
    keep: int = 0

    def __call__(self, history: ErrorHistory) -> tuple[float, float]:
        mean, lp = history.stats()
        if self.full_windows and len(history.errors) < history.tau + history.theta + 1:
            return mean, 0.0
        return mean, lp


@dataclass(frozen=True)
class _Counted:
    """Progress counted beyond z standard errors, plus the count-based exploration bonus
    optimism / sqrt(1 + n) (n every error the cell has seen; a new cell is worth ``prior``)."""

    z: float = 1.0
    optimism: float = 0.01

    @property
    def prior(self) -> float:
        return self.optimism

    @property
    def keep(self) -> int:
        return 0

    def bonus(self, history: ErrorHistory) -> float:
        return self.optimism / math.sqrt(1.0 + history.seen)


@dataclass(frozen=True)
class RobustLP(_Counted):
    """r^l = max(0, LP - z·SE) + optimism / sqrt(1 + n) (see the module docstring)."""

    def __call__(self, history: ErrorHistory) -> tuple[float, float]:
        mean, lp = history.stats()
        errs = history.errors
        n = len(errs)
        bonus = self.bonus(history)
        if n <= history.tau:
            return mean, bonus
        w = history.theta + 1
        now, past = errs[-w:], errs[max(0, n - history.tau - w) : n - history.tau]
        both = list(now) + list(past)
        centre = sum(both) / len(both)
        var = sum((e - centre) ** 2 for e in both) / max(1, len(both) - 1)
        se = math.sqrt(var * (1.0 / len(now) + 1.0 / len(past)))
        return mean, max(0.0, lp - self.z * se) + bonus


@dataclass(frozen=True)
class TrendLP(_Counted):
    """r^l = max(0, (-slope - z·SE)·n) + optimism / sqrt(1 + n'): the fall of the error's
    least-squares trend over the cell's last n <= window errors (in error units over those
    n), counted only beyond z standard errors of the slope, plus RobustLP's bonus (n' every
    error the cell has seen). Noise has no trend and a mastered cell a flat one; a slow
    learner's fall shows over hundreds of errors where two 26-error windows miss it."""

    window: int = 200
    absolute: bool = False
    """count a significant rise of the error as well as a fall."""

    @property
    def keep(self) -> int:
        return self.window

    def __call__(self, history: ErrorHistory) -> tuple[float, float]:
        errs = history.errors
        n = min(len(errs), self.window)
        w = history.theta + 1
        now = errs[-w:] if errs else errs
        mean = sum(now) / len(now) if len(now) else 0.0
        bonus = self.bonus(history)
        if n < 10:
            return mean, bonus
        e = np.frombuffer(errs, dtype=np.float64)[len(errs) - n :]  # the array's own memory, no copy
        t = np.arange(n) - (n - 1) / 2.0
        stt = n * (n * n - 1) / 12.0  # the sum of t^2
        slope = float(t @ e) / stt
        resid = e - e.mean() - slope * t
        se = math.sqrt(float(resid @ resid) / (n - 2) / stt)
        change = abs(slope) if self.absolute else -slope
        return mean, max(0.0, (change - self.z * se) * n) + bonus


MEASURES: dict[type, Any] = {
    PaperProgress: lambda s: PaperLP(full_windows=s.full_windows),
    RobustProgress: lambda s: RobustLP(s.z, s.optimism),
    TrendProgress: lambda s: TrendLP(s.z, s.optimism, s.window, s.absolute),
}
"""each kind of ``[motivation.progress]``'s table: how its measure is built from it."""


def progress_for(settings: ProgressSettings) -> Progress:
    """The measure ``[motivation.progress]`` describes (built once, here)."""
    measure: Progress = MEASURES[type(settings)](settings)
    return measure
