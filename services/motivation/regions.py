"""Regions of the sensorimotor space and IAC's split (criteria C1 and C2).

A region is a node of a binary tree over the normalised SM space; leaves hold a
memory (exemplars) and an error history. C1: a leaf splits when it holds more than
``split_threshold`` exemplars. C2: the cut (dimension j, value v) minimises
|G1|·var(S of G1) + |G2|·var(S of G2) over all dimensions and all values between
consecutive distinct exemplars, with each child keeping at least
``min_child_fraction`` of them. Children inherit the exemplars on their side and a
copy of the parent's error history.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from curiobot.services.motivation.expert import Memory
from curiobot.services.motivation.progress import ErrorHistory


@dataclass
class Region:
    id: int
    lower: np.ndarray
    upper: np.ndarray
    history: ErrorHistory
    """the leaf's whole error history (children inherit it)."""
    bins: list[ErrorHistory]
    """one error history per motor bin: the errors of the exemplars whose M(t) fell in it."""
    memory: Memory | None = None
    """a leaf's exemplars (None once split)."""
    dim: int = -1
    value: float = 0.0
    low: Region | None = None
    high: Region | None = None
    uncuttable_at: int = -1
    """exemplar count at which no valid cut existed (do not retry until it changes)."""

    @property
    def is_leaf(self) -> bool:
        return self.low is None

    @property
    def mem(self) -> Memory:
        """A leaf's memory (an inner node has handed its exemplars to its children)."""
        assert self.memory is not None, f"region {self.id} is not a leaf"
        return self.memory

    def children(self) -> tuple[Region, Region]:
        """An inner node's two children, high first (the order of a depth-first stack)."""
        assert self.low is not None and self.high is not None, f"region {self.id} is a leaf"
        return self.high, self.low


def best_cut(x: np.ndarray, y: np.ndarray, min_fraction: float) -> tuple[int, float, float] | None:
    """IAC's C2 over every dimension of ``x``: (dim, value, cost) or None if none is valid."""
    n, dims = x.shape
    m = max(1, math.ceil(min_fraction * n))
    if n < 2 * m:
        return None
    x64 = x.astype(np.float64)
    y64 = y.astype(np.float64)
    order = np.argsort(x64, axis=0, kind="stable")  # (n, dims)
    xs = np.take_along_axis(x64, order, axis=0)
    ys = y64[order]  # (n, dims, ydim): S sorted along each input dimension
    csum = np.cumsum(ys, axis=0)
    csq = np.cumsum(np.einsum("ndk,ndk->nd", ys, ys), axis=0)
    total, total_sq = csum[-1], csq[-1]
    i = np.arange(m, n - m + 1)  # size of the low side
    left_sum, left_sq = csum[i - 1], csq[i - 1]
    right_sum, right_sq = total[None] - left_sum, total_sq[None] - left_sq
    ni = i[:, None].astype(np.float64)
    # n·var = sum of squared norms - |sum|² / n, per side
    cost = (left_sq - np.einsum("idk,idk->id", left_sum, left_sum) / ni) + (
        right_sq - np.einsum("idk,idk->id", right_sum, right_sum) / (n - ni)
    )
    distinct = xs[i - 1] < xs[i]  # a cut must fall between different values
    cost = np.where(distinct, cost, np.inf)
    flat = int(np.argmin(cost))
    row, dim = divmod(flat, dims)
    if not np.isfinite(cost[row, dim]):
        return None
    k = i[row]
    value = 0.5 * (xs[k - 1, dim] + xs[k, dim])
    return dim, float(value), float(cost[row, dim])


def split(region: Region, dim: int, value: float, next_id: int, limit: int) -> tuple[Region, Region]:
    """Cut a leaf in two; the children take the exemplars on their side and every history."""
    mem = region.memory
    assert mem is not None
    x, y = mem.x[: mem.n], mem.y[: mem.n]
    # Compare in float64: the cut lies between two float32 values, and a float64 midpoint
    # cast back to float32 can land on one of them, sending everything to one side.
    below = x[:, dim].astype(np.float64) < value
    children = []
    for child_id, mask, bound in ((next_id, below, "upper"), (next_id + 1, ~below, "lower")):
        lower, upper = region.lower.copy(), region.upper.copy()
        (upper if bound == "upper" else lower)[dim] = value
        memory = Memory.from_arrays(x[mask], y[mask], limit=limit, e=mem.e[: mem.n][mask])
        bins = [h.copy() for h in region.bins]
        children.append(Region(child_id, lower, upper, region.history.copy(), bins, memory))
    region.dim, region.value = dim, value
    region.low, region.high = children
    region.memory = None
    return children[0], children[1]
