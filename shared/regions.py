"""The learner's region tree as the services that follow it see it (action, rewards).

The motivation service splits SM space into regions (IAC's tree, DESIGN §6) and says so in
the ``Split`` of a ``learning`` message; a restarted follower fills its tree from a
``regions`` table instead. ``SplitTree`` is that follower's copy, in one place:

- the leaves' boxes (``ids``, ``lower``, ``upper``; upper bounds open, the space's edge 1.0
  inside), for eq. 3's exact selection and for containment;
- every split applied, so a region named at an earlier step can be followed down to the
  leaf that holds it now, with the learner's own comparison (``follow``);
- what a split message is to it (``apply``): applied, a repeat of one applied, or one it
  cannot place (its parent unknown, a child already known, a dimension out of range: the
  motivation service restarted from an older checkpoint, or a forgery), which changes nothing.
"""

from __future__ import annotations

import enum

import numpy as np

from .messages import Split


class Applied(enum.Enum):
    """What ``SplitTree.apply`` made of a split."""

    APPLIED = "applied"
    REPEAT = "repeat"
    """the split was applied before (a re-published message): nothing changes."""
    UNPLACEABLE = "unplaceable"
    """the split does not fit this tree: nothing changes, the follower should reload."""


class SplitTree:
    """The leaves of the learner's tree over ``sm_dim``-dimensional SM space, and its splits."""

    def __init__(self, sm_dim: int) -> None:
        self.sm_dim = sm_dim
        self.splits: dict[int, Split] = {}
        """region -> the split that made it an inner node (since the last ``load``)."""
        self._set([0], np.zeros((1, sm_dim)), np.ones((1, sm_dim)))

    def _set(self, ids: list[int], lower: np.ndarray, upper: np.ndarray) -> None:
        self.ids, self.lower, self.upper = ids, lower, upper
        """the leaves' ids and boxes, row by row."""
        self._known = set(ids)
        self.upper_open = np.where(upper >= 1.0, np.inf, upper)
        """upper bounds with the space's edge (1.0) opened to +inf, for containment tests."""

    def knows(self, rid: int) -> bool:
        """Whether ``rid`` is a leaf of this tree."""
        return rid in self._known

    def index(self, rid: int) -> int:
        """The row of leaf ``rid`` in ``ids``, ``lower`` and ``upper``."""
        return self.ids.index(rid)

    def fits(self, split: Split) -> Applied:
        """What ``apply`` would make of ``split``, changing nothing."""
        known = self._known
        if split.low in known and split.high in known and split.parent not in known:
            return Applied.REPEAT
        if split.parent not in known or split.low in known or split.high in known:
            return Applied.UNPLACEABLE
        return Applied.APPLIED if 0 <= split.dim < self.sm_dim else Applied.UNPLACEABLE

    def apply(self, split: Split) -> Applied:
        """Cut the parent leaf in two at ``split.value`` on ``split.dim`` (the children last);
        a repeat or a split this tree cannot place changes nothing."""
        fit = self.fits(split)
        if fit is not Applied.APPLIED:
            return fit
        parent, dim, value, low, high = split.parent, split.dim, split.value, split.low, split.high
        i = self.index(parent)
        lo_upper = self.upper[i].copy()
        lo_upper[dim] = value
        hi_lower = self.lower[i].copy()
        hi_lower[dim] = value
        lower = np.vstack([np.delete(self.lower, i, 0), self.lower[i], hi_lower])
        upper = np.vstack([np.delete(self.upper, i, 0), lo_upper, self.upper[i]])
        self._set(self.ids[:i] + self.ids[i + 1 :] + [low, high], lower, upper)
        self.splits[parent] = split
        return Applied.APPLIED

    def load(self, ids: list[int], lower: np.ndarray, upper: np.ndarray) -> None:
        """Replace the leaves with a table's (a restart); the splits before it are forgotten."""
        self.splits.clear()
        self._set(list(ids), np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64))

    def follow(self, region: int, sm: np.ndarray | None) -> int:
        """The leaf that holds, now, a point that fell in ``region`` when it was a leaf: down
        the splits since, comparing as the learner does (``float(sm[dim]) < value``, the
        exemplar as the learner kept it, float32). With no point (``sm`` None): the low child."""
        while region in self.splits:
            cut = self.splits[region]
            region = cut.low if sm is None or float(sm[cut.dim]) < cut.value else cut.high
        return region

    def leaf_of(self, sm: np.ndarray) -> int:
        """The leaf whose box holds ``sm`` (-1 if none does)."""
        inside = ((self.lower <= sm) & (sm < self.upper_open)).all(axis=1)
        hits = np.flatnonzero(inside)
        return self.ids[hits[0]] if len(hits) else -1
