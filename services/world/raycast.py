"""Batched ray casting against the arena's static geometry and circular objects.

pymunk's ``segment_query_first`` costs about 7 µs a ray on this machine and a numpy
batch about 100 µs (numpy's per-call overhead), so 16 sonars alone would cap the world
well under 10,000 steps/s. ``RayCaster`` therefore runs a small C kernel
(``_raykernel.c``, built by pip) and keeps ``cast_numpy`` as the reference
implementation and the fallback when the kernel is not built. Tests check the two
against each other and against pymunk.

Rays are rows (ox, oy, ux, uy) with unit directions; segments rows (x1, y1, x2, y2);
circles rows (cx, cy, radius).
"""

from __future__ import annotations

import numpy as np

try:
    from curiobot.services.world import _raykernel
except ImportError:  # pragma: no cover - exercised only where the kernel is not built
    _raykernel = None  # type: ignore[assignment]


class RayCaster:
    """Casts many rays at once against fixed segments and movable circles."""

    def __init__(self, segments: np.ndarray, segment_ids: np.ndarray, max_rays: int = 64) -> None:
        self.segments = np.ascontiguousarray(segments, dtype=np.float64).reshape(-1, 4)
        self.segment_ids = np.ascontiguousarray(segment_ids, dtype=np.int64)
        self._dist = np.empty(max_rays)
        self._ids = np.empty(max_rays, dtype=np.int64)
        self.native = _raykernel is not None

    def cast(
        self, rays: np.ndarray, max_range: float, circles: np.ndarray, circle_ids: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Distance to the first hit of each ray (``max_range`` if none) and the hit's id (-1)."""
        if not self.native:
            return cast_numpy(rays, self.segments, self.segment_ids, circles, circle_ids, max_range)
        n = len(rays)
        if n > len(self._dist):
            self._dist, self._ids = np.empty(n), np.empty(n, dtype=np.int64)
        _raykernel.cast(rays, self.segments, self.segment_ids, circles, circle_ids, max_range, self._dist, self._ids)
        return self._dist[:n], self._ids[:n]


def place_rays(x: float, y: float, heading: float, local: np.ndarray, out: np.ndarray) -> None:
    """Robot-frame rays (lx, ly, angle) to world rows (ox, oy, ux, uy), written into ``out``."""
    if _raykernel is not None:
        _raykernel.place(x, y, heading, local, out)
        return
    c, s = np.cos(heading), np.sin(heading)  # pragma: no cover - fallback path
    n = len(local)
    out[:n, 0] = x + local[:, 0] * c - local[:, 1] * s
    out[:n, 1] = y + local[:, 0] * s + local[:, 1] * c
    out[:n, 2] = np.cos(heading + local[:, 2])
    out[:n, 3] = np.sin(heading + local[:, 2])


def cast_numpy(
    rays: np.ndarray,
    segments: np.ndarray,
    segment_ids: np.ndarray,
    circles: np.ndarray,
    circle_ids: np.ndarray,
    max_range: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The reference implementation: ray o + s·u meets segment p + r·d at
    s = cross(p - o, d) / cross(u, d), r = cross(p - o, u) / cross(u, d)."""
    o, u = rays[:, None, 0:2], rays[:, None, 2:4]
    p, d = segments[None, :, 0:2], segments[None, :, 2:4] - segments[None, :, 0:2]
    q = p - o
    den = u[..., 0] * d[..., 1] - u[..., 1] * d[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (q[..., 0] * d[..., 1] - q[..., 1] * d[..., 0]) / den
        r = (q[..., 0] * u[..., 1] - q[..., 1] * u[..., 0]) / den
    hit = (np.abs(den) >= 1e-12) & (s >= 0) & (r >= 0) & (r <= 1)
    dist = np.where(hit, s, np.inf)
    ids = np.broadcast_to(segment_ids[None, :], dist.shape)
    for (cx, cy, rad), cid in zip(circles, circle_ids):
        qx, qy = cx - rays[:, 0], cy - rays[:, 1]
        b = qx * rays[:, 2] + qy * rays[:, 3]
        c = qx * qx + qy * qy - rad * rad
        disc = b * b - c
        root = np.sqrt(np.maximum(disc, 0.0))
        cd = np.where((disc >= 0) & (b + root >= 0), np.where(c <= 0, 0.0, b - root), np.inf)
        dist = np.concatenate([dist, cd[:, None]], axis=1)
        ids = np.concatenate([ids, np.full((len(rays), 1), cid)], axis=1)
    best = np.argmin(dist, axis=1)
    rows = np.arange(len(rays))
    bd, bi = dist[rows, best], ids[rows, best]
    far = bd > max_range
    return np.where(far, max_range, bd), np.where(far, -1, bi)
