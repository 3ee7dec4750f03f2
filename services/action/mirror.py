"""Action selection's copy of the region table and of the reward terms.

Kept up to date from ``learning`` (LP, mean error, splits) and ``rewards`` (eq.-2
terms valued at a step t0; a term's value at t is value · phi^(t - t0), exact because
a history only changes when it gets an event, which sends a new term). A restarted
node fills it from a ``regions`` table instead.
"""

from __future__ import annotations

import numpy as np

from shared.layout import SENSOR_DIM, SM_DIM
from shared.messages import Learning, RegionTable, Rewards


class RegionMirror:
    def __init__(self, sm_dim: int = SM_DIM) -> None:
        self.sm_dim = sm_dim
        self.ids: list[int] = [0]
        self.lower = np.zeros((1, sm_dim))
        self.upper = np.ones((1, sm_dim))
        self.upper_open = np.full((1, sm_dim), np.inf)
        """upper bounds with the space's edge (1.0) opened to +inf, for containment tests."""
        self._set(self.ids, self.lower, self.upper)
        self.lp: dict[int, float] = {0: 0.0}
        self.mean_error: dict[int, float] = {0: 0.0}
        self.terms: dict[int, dict[str, tuple[float, int]]] = {}
        self.stale = False
        """set when a message names a region this mirror cannot place (the motivation node
        restarted from an older checkpoint): the node then reloads the region table."""

    def index(self, rid: int) -> int:
        return self.ids.index(rid)

    def on_learning(self, msg: Learning) -> None:
        if msg.region >= 0 and msg.region not in self.lp:
            self.stale = True
        if msg.region >= 0:
            self.lp[msg.region] = msg.lp
            self.mean_error[msg.region] = msg.mean_error
        if msg.split is not None:
            self._split(msg.split.parent, msg.split.dim, msg.split.value, msg.split.low, msg.split.high)

    def _split(self, parent: int, dim: int, value: float, low: int, high: int) -> None:
        if low in self.ids and high in self.ids and parent not in self.ids:
            return  # already applied (a repeated message)
        if parent not in self.ids or low in self.ids or high in self.ids:
            self.stale = True  # a split this mirror cannot place
            return
        i = self.index(parent)
        lo_upper = self.upper[i].copy()
        lo_upper[dim] = value
        hi_lower = self.lower[i].copy()
        hi_lower[dim] = value
        lower = np.vstack([np.delete(self.lower, i, 0), self.lower[i], hi_lower])
        upper = np.vstack([np.delete(self.upper, i, 0), lo_upper, self.upper[i]])
        self._set(self.ids[:i] + self.ids[i + 1 :] + [low, high], lower, upper)
        for child in (low, high):
            self.lp[child] = self.lp.get(parent, 0.0)
            self.mean_error[child] = self.mean_error.get(parent, 0.0)
        self.lp.pop(parent, None)
        self.mean_error.pop(parent, None)

    def _set(self, ids: list[int], lower: np.ndarray, upper: np.ndarray) -> None:
        self.ids, self.lower, self.upper = ids, lower, upper
        self.upper_open = np.where(upper >= 1.0, np.inf, upper)
        self._sensor_lower = np.ascontiguousarray(lower[:, :SENSOR_DIM])
        self._sensor_upper = np.ascontiguousarray(self.upper_open[:, :SENSOR_DIM])

    def on_rewards(self, msg: Rewards) -> None:
        for term in msg.terms:
            self.terms.setdefault(term.region, {})[term.kind] = (term.value, msg.t)

    def load(self, table: RegionTable) -> None:
        """Replace the regions with a table's (a restart); reward terms start empty."""
        regions = sorted(table.regions, key=lambda r: r.id)
        self._set([r.id for r in regions], np.array([r.lower for r in regions]), np.array([r.upper for r in regions]))
        self.lp = {r.id: r.lp for r in regions}
        self.mean_error = {r.id: r.mean_error for r in regions}
        self.stale = False

    def term(self, rid: int, kind: str, t: int, phi: float) -> float:
        entry = self.terms.get(rid, {}).get(kind)
        if entry is None:
            return 0.0
        value, t0 = entry
        return value * phi ** (t - t0)

    def containing(self, s: np.ndarray) -> np.ndarray:
        """Indices of the leaves whose box contains S(t) on the sensor dimensions."""
        inside = (self._sensor_lower <= s) & (s < self._sensor_upper)
        return np.flatnonzero(inside.all(axis=1))

    def leaf_of(self, sm: np.ndarray) -> int:
        inside = ((self.lower <= sm) & (sm < self.upper_open)).all(axis=1)
        hits = np.flatnonzero(inside)
        return self.ids[hits[0]] if len(hits) else -1
