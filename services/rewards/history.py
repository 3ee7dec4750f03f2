"""Eq. 2: a region's recent reward events of one kind, discounted by phi per step.

r_n^i(t) = sum over the kept events (t_n, K) of phi^(t - t_n) K. Only the last
``size`` events are kept (the paper's 15); a new one evicts the oldest.
"""

from __future__ import annotations

from collections import deque


class RewardHistory:
    __slots__ = ("events", "phi")

    def __init__(self, size: int, phi: float, events: deque[tuple[int, float]] | None = None) -> None:
        self.events: deque[tuple[int, float]] = deque(events or (), maxlen=size)
        self.phi = phi

    def add(self, t: int, value: float) -> None:
        self.events.append((t, value))

    def value(self, t: int) -> float:
        phi = self.phi
        return sum(phi ** (t - tn) * k for tn, k in self.events)

    def copy(self) -> RewardHistory:
        return RewardHistory(self.events.maxlen or 0, self.phi, self.events)
