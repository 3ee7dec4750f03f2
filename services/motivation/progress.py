"""A region's error history and its learning progress (IAC; paper §III).

Errors are kept in the region's own clock. The mean error <e(t)> is taken over the
last theta + 1 errors, and the signed learning progress is
LP(t) = <e(t - tau)> - <e(t)>: a fall in error is progress, a rise is negative
progress. Until a region has seen more than tau errors its LP is 0.
"""

from __future__ import annotations

from array import array
from collections.abc import Iterable


class ErrorHistory:
    """The last theta + tau + 1 errors, in a compact array of doubles (a leaf holds one
    history per motor bin: a deque of float objects would cost ~4x the memory)."""

    __slots__ = ("errors", "size", "tau", "theta")

    def __init__(self, theta: int, tau: int, errors: Iterable[float] | None = None) -> None:
        self.theta = theta
        self.tau = tau
        self.size = theta + tau + 1
        self.errors = array("d", errors or ())
        if len(self.errors) > self.size:
            del self.errors[: len(self.errors) - self.size]

    def add(self, e: float) -> None:
        self.errors.append(e)
        if len(self.errors) > self.size:
            del self.errors[0]

    def copy(self) -> ErrorHistory:
        return ErrorHistory(self.theta, self.tau, self.errors)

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
