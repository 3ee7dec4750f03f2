"""Action selection's copy of the region table and of the reward terms, per motor bin.

Kept up to date from ``learning`` (LP and mean error of one (region, bin), splits) and
``rewards`` (eq.-2 terms of a (region, bin) valued at a step t0; a term's value at t
is value · phi^(t - t0), exact because a history only changes when it gets an event,
which sends a new term). A restarted node fills it from a ``regions`` table instead.
"""

from __future__ import annotations

import numpy as np

from curiobot.shared.bins import MotorBins, one_bin
from curiobot.shared.layout import MOTOR_DIM, SM_DIM
from curiobot.shared.messages import Learning, RegionTable, Rewards, Split

Pair = tuple[int, int]
"""(region id, motor bin)."""


class RegionMirror:
    def __init__(
        self, sm_dim: int = SM_DIM, bins: MotorBins | None = None, prior: float = 0.0, horizon: float = 0.0
    ) -> None:
        self.sm_dim = sm_dim
        self.s_dim = sm_dim - MOTOR_DIM
        """the sensor part of SM comes first, the motor part last."""
        self.prior = prior
        """LP of a cell no message has named yet: the learner's r^l of an empty history."""
        self.bins = bins or one_bin(sm_dim - MOTOR_DIM)
        self.bin_lower, self.bin_upper = self.bins.boxes()
        """every bin's motor box (count, 3), upper bounds open (+inf at the space's edge)."""
        self.ids: list[int] = [0]
        self._known: set[int] = {0}
        self.lower = np.zeros((1, sm_dim))
        self.upper = np.ones((1, sm_dim))
        self.upper_open = np.full((1, sm_dim), np.inf)
        """upper bounds with the space's edge (1.0) opened to +inf, for containment tests."""
        self._set(self.ids, self.lower, self.upper)
        self.lp: dict[Pair, float] = {}
        self.mean_error: dict[Pair, float] = {}
        self.seen: dict[Pair, int] = {}
        """errors each cell has seen (the revisit bonus; a cell not named has seen none)."""
        self.terms: dict[Pair, dict[str, tuple[float, int]]] = {}
        self.horizon = horizon
        """``[action.horizon] gamma``: a cell is worth eq. 1 plus gamma · its continuation."""
        self.continuation: dict[Pair, float] = {}
        """action selection's own estimate of the best value found after each cell (a cell
        not tried has 0; a split's children start from their parent's, like held histories)."""
        self.cells: dict[tuple[int, object], list[tuple[int, float, float, float]]] = {}
        """(region, motor space) -> [(bin, measure > 0, the cell's v range)]: action selection's
        cache (boxes are immutable)."""
        self.stale = False
        """set when a message names a region this mirror cannot place (the motivation node
        restarted from an older checkpoint): the node then reloads the region table."""

    def index(self, rid: int) -> int:
        return self.ids.index(rid)

    def on_learning(self, msg: Learning) -> None:
        if msg.region >= 0:
            if msg.region not in self._known or not 0 <= msg.bin < self.bins.count:
                self.stale = True
            self.lp[(msg.region, msg.bin)] = msg.lp
            self.mean_error[(msg.region, msg.bin)] = msg.mean_error
            self.seen[(msg.region, msg.bin)] = msg.seen
        if msg.split is not None:
            self._split(msg.split)

    def _split(self, split: Split) -> None:
        parent, dim, value, low, high = split.parent, split.dim, split.value, split.low, split.high
        known = self._known
        if low in known and high in known and parent not in known:
            return  # already applied (a repeated message)
        if parent not in known or low in known or high in known or not 0 <= dim < self.sm_dim:
            self.stale = True  # a split this mirror cannot place
            return
        if split.carries_children and len(split.low_bin_lp) != self.bins.count:
            self.stale = True  # binned otherwise than this mirror
            return
        i = self.index(parent)
        for b in range(self.bins.count):  # each child starts from its parent's continuation
            if (parent, b) in self.continuation:
                self.continuation[(low, b)] = self.continuation[(high, b)] = self.continuation.pop((parent, b))
        lo_upper = self.upper[i].copy()
        lo_upper[dim] = value
        hi_lower = self.lower[i].copy()
        hi_lower[dim] = value
        lower = np.vstack([np.delete(self.lower, i, 0), self.lower[i], hi_lower])
        upper = np.vstack([np.delete(self.upper, i, 0), lo_upper, self.upper[i]])
        self._set(self.ids[:i] + self.ids[i + 1 :] + [low, high], lower, upper)
        if split.carries_children:  # each child's own statistics (split_histories = "own" or "held")
            for b in range(self.bins.count):
                for store in (self.lp, self.mean_error, self.seen):
                    store.pop((parent, b), None)
                for child, lps, errors, seen in (
                    (low, split.low_bin_lp, split.low_bin_mean_error, split.low_bin_seen),
                    (high, split.high_bin_lp, split.high_bin_mean_error, split.high_bin_seen),
                ):
                    self.lp[(child, b)], self.mean_error[(child, b)] = lps[b], errors[b]
                    self.seen[(child, b)] = seen[b]
            return
        for b in range(self.bins.count):  # the children inherit every bin's statistics
            for store in (self.lp, self.mean_error):
                if (parent, b) in store:
                    store[(low, b)] = store[(high, b)] = store.pop((parent, b))
            if (parent, b) in self.seen:
                self.seen[(low, b)] = self.seen[(high, b)] = self.seen.pop((parent, b))

    def _set(self, ids: list[int], lower: np.ndarray, upper: np.ndarray) -> None:
        self.ids, self.lower, self.upper = ids, lower, upper
        self._known = set(ids)
        self.upper_open = np.where(upper >= 1.0, np.inf, upper)
        self._sensor_lower = np.ascontiguousarray(lower[:, : self.s_dim])
        self._sensor_upper = np.ascontiguousarray(self.upper_open[:, : self.s_dim])

    def on_rewards(self, msg: Rewards) -> None:
        for term in msg.terms:
            self.terms.setdefault((term.region, term.bin), {})[term.kind] = (term.value, msg.t)

    def load(self, table: RegionTable) -> None:
        """Replace the regions with a table's (a restart); reward terms start empty."""
        if table.bins != self.bins.count:
            self.stale = True  # the motivation node bins differently: nothing here would match
            return
        regions = sorted(table.regions, key=lambda r: r.id)
        self.cells.clear()  # ids of another learner may name other boxes
        self.continuation.clear()
        self._set([r.id for r in regions], np.array([r.lower for r in regions]), np.array([r.upper for r in regions]))
        self.lp = {(r.id, b): v for r in regions for b, v in enumerate(r.bin_lp)}
        self.mean_error = {(r.id, b): v for r in regions for b, v in enumerate(r.bin_mean_error)}
        self.seen = {(r.id, b): n for r in regions for b, n in enumerate(r.bin_seen)}
        self.stale = False

    def containing(self, s: np.ndarray) -> np.ndarray:
        """Indices of the leaves whose box contains S(t) on the sensor dimensions."""
        inside = (self._sensor_lower <= s) & (s < self._sensor_upper)
        return np.flatnonzero(inside.all(axis=1))

    def leaf_of(self, sm: np.ndarray) -> int:
        inside = ((self.lower <= sm) & (sm < self.upper_open)).all(axis=1)
        hits = np.flatnonzero(inside)
        return self.ids[hits[0]] if len(hits) else -1

    def cell_of(self, sm: np.ndarray) -> Pair:
        """The (leaf, bin) of a whole SM vector."""
        return self.leaf_of(sm), self.bins.of(sm)
