"""A region's expert: memory-based k-nearest-neighbour regression over its exemplars.

Exact search: a leaf holds at most a few hundred exemplars, and a KD-tree would have
to be rebuilt on every insertion (``curiobot bench learner`` measures both). Squared
distances use ||x||² - 2 x·q + ||q||² with cached norms, so a prediction is one
matrix-vector product plus a partial sort. Exemplars are stored as float32
(53 floats = 212 bytes for SM 28-d -> S 25-d), and beside each its error on arrival (8 bytes).
"""

from __future__ import annotations

import numpy as np


class Memory:
    """Growable exemplar storage of one leaf: inputs X, outputs Y, cached squared norms."""

    __slots__ = ("e", "limit", "n", "norms", "x", "y")

    def __init__(self, x_dim: int, y_dim: int, capacity: int = 32, limit: int = 1 << 30) -> None:
        """``limit``: the most rows this memory will ever hold (growth stops there)."""
        capacity = min(capacity, limit)
        self.limit = limit
        self.x = np.empty((capacity, x_dim), dtype=np.float32)
        self.y = np.empty((capacity, y_dim), dtype=np.float32)
        self.norms = np.empty(capacity, dtype=np.float32)
        self.e = np.zeros(capacity, dtype=np.float64)
        """the error each exemplar was recorded with when it arrived (its cell's history value)."""
        self.n = 0

    @classmethod
    def from_arrays(
        cls, x: np.ndarray, y: np.ndarray, slack: int = 16, limit: int = 1 << 30, e: np.ndarray | None = None
    ) -> Memory:
        mem = cls(x.shape[1], y.shape[1], capacity=max(len(x), min(len(x) + slack, limit)), limit=limit)
        mem.n = len(x)
        mem.x[: mem.n] = x
        mem.y[: mem.n] = y
        mem.norms[: mem.n] = _squared_norms(mem.x[: mem.n])
        if e is not None:
            mem.e[: mem.n] = e
        return mem

    def add(self, x: np.ndarray, y: np.ndarray, e: float = 0.0) -> None:
        if self.n == len(self.x):
            self._grow()
        i = self.n
        self.x[i] = x
        self.y[i] = y
        self.norms[i] = _squared_norms(self.x[i : i + 1])[0]
        self.e[i] = e
        self.n = i + 1

    def drop_oldest(self) -> None:
        """Forget the oldest exemplar (a leaf that cannot be cut stays bounded)."""
        n = self.n
        self.x[: n - 1] = self.x[1:n]
        self.y[: n - 1] = self.y[1:n]
        self.norms[: n - 1] = self.norms[1:n]
        self.e[: n - 1] = self.e[1:n]
        self.n = n - 1

    def _grow(self) -> None:
        cap = max(len(self.x) + 1, min(2 * len(self.x), self.limit))
        for name in ("x", "y"):
            old = getattr(self, name)
            new = np.empty((cap, old.shape[1]), dtype=np.float32)
            new[: self.n] = old[: self.n]
            setattr(self, name, new)
        norms = np.empty(cap, dtype=np.float32)
        norms[: self.n] = self.norms[: self.n]
        self.norms = norms
        e = np.zeros(cap, dtype=np.float64)
        e[: self.n] = self.e[: self.n]
        self.e = e

    def nbytes(self) -> int:
        return self.x.nbytes + self.y.nbytes + self.norms.nbytes + self.e.nbytes


def _squared_norms(rows: np.ndarray) -> np.ndarray:
    """Row norms computed one way everywhere, so a reloaded memory predicts bit for bit the same."""
    norms: np.ndarray = np.einsum("ij,ij->i", rows, rows)
    return norms


def predict(
    mem: Memory, q: np.ndarray, k: int, weighted: bool, default: np.ndarray, rows: np.ndarray | None = None
) -> np.ndarray:
    """The kNN estimate of y at q (``default`` when the memory is empty); ``rows``: from
    those exemplars only."""
    n = mem.n
    if n == 0:
        return default
    if rows is None:
        d2 = mem.norms[:n] - 2.0 * (mem.x[:n] @ q)
    else:
        d2 = mem.norms[rows] - 2.0 * (mem.x[rows] @ q)
    m = len(d2)
    if m > k:
        idx = np.argpartition(d2, k - 1)[:k]
    else:
        idx = np.arange(m)
    ys = mem.y[idx] if rows is None else mem.y[rows[idx]]
    if not weighted:
        mean: np.ndarray = ys.mean(axis=0, dtype=np.float64)
        return mean
    # ||q||² was left out of d2; add it back before taking distances.
    dist = np.sqrt(np.maximum(d2[idx] + q @ q, 0.0)) + 1e-6
    w = 1.0 / dist
    estimate: np.ndarray = (w @ ys) / w.sum()
    return estimate


def loo_errors(mem: Memory, rows: np.ndarray, k: int, weighted: bool, default: np.ndarray) -> np.ndarray:
    """The squared error of the kNN estimate of each exemplar in ``rows`` from the memory's
    other exemplars (leave-one-out), the same estimate as ``predict`` gives a new point."""
    n = mem.n
    x, y = mem.x[:n], mem.y[:n]
    target = y[rows].astype(np.float64)
    if n < 2:
        diff = target - default
        return np.asarray(np.einsum("ij,ij->i", diff, diff))
    q = x[rows]
    d2 = mem.norms[None, :n] - 2.0 * (q @ x.T)
    d2[np.arange(len(rows)), rows] = np.inf  # never its own neighbour
    kk = min(k, n - 1)
    idx = np.argpartition(d2, kk - 1, axis=1)[:, :kk] if n - 1 > kk else np.argsort(d2, axis=1)[:, :kk]
    ys = y[idx]  # (m, kk, ydim)
    if weighted:
        near = np.take_along_axis(d2, idx, axis=1)
        dist = np.sqrt(np.maximum(near + _squared_norms(q)[:, None], 0.0)) + 1e-6
        w = 1.0 / dist
        estimate = np.einsum("mk,mkd->md", w, ys) / w.sum(axis=1, keepdims=True)
    else:
        estimate = ys.mean(axis=1, dtype=np.float64)
    diff = target - estimate
    return np.asarray(np.einsum("ij,ij->i", diff, diff))
