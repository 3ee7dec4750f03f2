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
from curiobot.shared.regions import Applied, SplitTree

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
        self.tree = SplitTree(sm_dim)
        """the leaves' boxes, from the splits (``shared/regions.py``)."""
        self._sensor_boxes()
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

    @property
    def ids(self) -> list[int]:
        """The leaves' ids, in the rows of ``lower``, ``upper`` and ``upper_open``."""
        return self.tree.ids

    @property
    def lower(self) -> np.ndarray:
        return self.tree.lower

    @property
    def upper(self) -> np.ndarray:
        return self.tree.upper

    @property
    def upper_open(self) -> np.ndarray:
        return self.tree.upper_open

    def index(self, rid: int) -> int:
        return self.tree.index(rid)

    def on_learning(self, msg: Learning) -> None:
        if msg.region >= 0:
            if not self.tree.knows(msg.region) or not 0 <= msg.bin < self.bins.count:
                self.stale = True
            self.lp[(msg.region, msg.bin)] = msg.lp
            self.mean_error[(msg.region, msg.bin)] = msg.mean_error
            self.seen[(msg.region, msg.bin)] = msg.seen
        if msg.split is not None:
            self._split(msg.split)

    def _split(self, split: Split) -> None:
        parent, low, high = split.parent, split.low, split.high
        fit = self.tree.fits(split)
        if fit is Applied.REPEAT:
            return  # already applied (a repeated message)
        binned_otherwise = split.carries_children and len(split.low_bin_lp) != self.bins.count
        if fit is Applied.UNPLACEABLE or binned_otherwise:
            self.stale = True  # a split this mirror cannot place, or binned otherwise than it
            return
        self.tree.apply(split)
        self._sensor_boxes()
        for b in range(self.bins.count):  # each child starts from its parent's continuation
            if (parent, b) in self.continuation:
                self.continuation[(low, b)] = self.continuation[(high, b)] = self.continuation.pop((parent, b))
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

    def _sensor_boxes(self) -> None:
        """The leaves' boxes on the sensor dimensions, contiguous (``containing``'s hot path)."""
        self._sensor_lower = np.ascontiguousarray(self.tree.lower[:, : self.s_dim])
        self._sensor_upper = np.ascontiguousarray(self.tree.upper_open[:, : self.s_dim])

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
        self.tree.load(
            [r.id for r in regions], np.array([r.lower for r in regions]), np.array([r.upper for r in regions])
        )
        self._sensor_boxes()
        self.lp = {(r.id, b): v for r in regions for b, v in enumerate(r.bin_lp)}
        self.mean_error = {(r.id, b): v for r in regions for b, v in enumerate(r.bin_mean_error)}
        self.seen = {(r.id, b): n for r in regions for b, n in enumerate(r.bin_seen)}
        self.stale = False

    def containing(self, s: np.ndarray) -> np.ndarray:
        """Indices of the leaves whose box contains S(t) on the sensor dimensions."""
        inside = (self._sensor_lower <= s) & (s < self._sensor_upper)
        return np.flatnonzero(inside.all(axis=1))

    def leaf_of(self, sm: np.ndarray) -> int:
        return self.tree.leaf_of(sm)

    def cell_of(self, sm: np.ndarray) -> Pair:
        """The (leaf, bin) of a whole SM vector."""
        return self.leaf_of(sm), self.bins.of(sm)
