"""Motor bins: a motor choice inside every region (DESIGN §6, "measured since").

With C2 on S(t) every cut lands on a sensor dimension, so every region that contains
S(t) spans the whole motor space and eq. 3 has one candidate. Keeping learning
progress and every reward history per (leaf, motor bin) gives action selection a
choice in every region while the tree, C1/C2 and the experts stay IAC's.

The bins are boxes of the normalised motor space M = (v, w, gripper) in [0, 1]³:
``translational`` equal-width bins of v, ``rotational`` of w, and the gripper by level
(open 0, none 0.5, close 1) when ``gripper`` is set. The default 2 × 2 × 3 is sign of
v × sign of w × gripper level (v = 0.5 is v = 0 m/s). ``OneBin`` (1 × 1, no gripper)
is IAC as published. A bin's box is closed below and open above, the space's upper
edge (1.0) being inside, the same convention as a region's box.

Motivation (LP per bin), the reward hub (histories per bin) and action selection
(eq. 3 over (leaf, bin)) must agree on the bins, so they live here.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field

import numpy as np

from .config import MotivationConfig
from .layout import MOTOR_DIM, SENSOR_DIM

_GRIPPER_EDGES = (0.0, 0.25, 0.75)
"""lower edges of the three gripper-level bins: each holds exactly one level."""


@dataclass(frozen=True)
class MotorBins:
    translational: int = 2
    """equal-width bins of normalised v (2: backward / forward)."""
    rotational: int = 2
    """equal-width bins of normalised w (2: right / left)."""
    gripper: bool = True
    """one bin per gripper level (else the gripper is not binned)."""
    offset: int = 0
    """index of v in the vectors given to ``of`` (the sensor dimensions come first in SM)."""
    _edges: tuple[tuple[float, ...], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.translational < 1 or self.rotational < 1:
            raise ValueError("motor bins: translational and rotational must be at least 1")
        edges = (
            tuple(i / self.translational for i in range(self.translational)),
            tuple(i / self.rotational for i in range(self.rotational)),
            _GRIPPER_EDGES if self.gripper else (0.0,),
        )
        object.__setattr__(self, "_edges", edges)

    @property
    def shape(self) -> tuple[int, int, int]:
        return (len(self._edges[0]), len(self._edges[1]), len(self._edges[2]))

    @property
    def count(self) -> int:
        a, b, c = self.shape
        return a * b * c

    def of(self, sm: np.ndarray | tuple[float, ...]) -> int:
        """The bin of the motor part ``sm[offset:offset + 3]`` (bisect on the same edges as ``box``)."""
        o = self.offset
        idx = [bisect.bisect_right(e, float(sm[o + d])) - 1 for d, e in enumerate(self._edges)]
        _, nw, ng = self.shape
        return (max(idx[0], 0) * nw + max(idx[1], 0)) * ng + max(idx[2], 0)

    def of_motor(self, motor: np.ndarray) -> np.ndarray:
        """The bins of many normalised motor vectors (n, 3) at once (the same edges as ``of``)."""
        _, nw, ng = self.shape
        idx = [np.maximum(np.searchsorted(e, motor[:, d], side="right") - 1, 0) for d, e in enumerate(self._edges)]
        out: np.ndarray = (idx[0] * nw + idx[1]) * ng + idx[2]
        return out

    def boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """Every bin's motor box: lower bounds (count, 3) and open upper bounds (+inf at the edge)."""
        lower = np.zeros((self.count, MOTOR_DIM))
        upper = np.full((self.count, MOTOR_DIM), np.inf)
        for b in range(self.count):
            lower[b], upper[b] = self.box(b)
        return lower, upper

    def box(self, b: int) -> tuple[np.ndarray, np.ndarray]:
        if not 0 <= b < self.count:
            raise ValueError(f"motor bin {b} outside 0..{self.count - 1}")
        _, nw, ng = self.shape
        index = (b // (nw * ng), (b // ng) % nw, b % ng)
        lo, hi = np.zeros(MOTOR_DIM), np.full(MOTOR_DIM, np.inf)
        for d, i in enumerate(index):
            e = self._edges[d]
            lo[d] = e[i]
            hi[d] = e[i + 1] if i + 1 < len(e) else np.inf
        return lo, hi

    def name(self, b: int, allowed: tuple[bool, bool, bool] = (True, True, True)) -> str:
        """A person's name for a bin, e.g. 'v+ w- close' (v-/v+ and w-/w+ with two bins each).
        ``allowed``: which of v, w and the gripper the scenario lets the robot use; a pinned
        one is left out of the name (in gripping, where v is 0, a bin is 'w+ close')."""
        nv, nw, ng = self.shape
        iv, iw, ig = b // (nw * ng), (b // ng) % nw, b % ng
        parts = []
        if nv > 1 and allowed[0]:
            parts.append(("v-", "v+")[iv] if nv == 2 else f"v{iv}")
        if nw > 1 and allowed[1]:
            parts.append(("w-", "w+")[iw] if nw == 2 else f"w{iw}")
        if ng > 1 and allowed[2]:
            parts.append(("open", "none", "close")[ig])
        return " ".join(parts) or "all"


def one_bin(offset: int = 0) -> MotorBins:
    """IAC as published: LP and rewards per leaf only."""
    return MotorBins(1, 1, False, offset)


def motor_bins(cfg: MotivationConfig, offset: int = SENSOR_DIM) -> MotorBins:
    """The robot's bins from the [motivation] settings (M(t) follows S(t) in SM)."""
    return MotorBins(cfg.bins_translational, cfg.bins_rotational, cfg.bins_gripper, offset)
