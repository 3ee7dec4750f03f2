"""Types of the world's C ray-casting kernel (``_raykernel.c``; see its header)."""

import numpy as np

def cast(
    rays: np.ndarray,
    segments: np.ndarray,
    seg_ids: np.ndarray,
    circles: np.ndarray,
    circle_ids: np.ndarray,
    max_range: float,
    out_dist: np.ndarray,
    out_id: np.ndarray,
) -> None: ...
def place(x: float, y: float, heading: float, local: np.ndarray, out: np.ndarray) -> None: ...
def overlap(
    x: float,
    y: float,
    heading: float,
    x0: float,
    x1: float,
    y0: float,
    y1: float,
    polys: np.ndarray,
    poly_bits: np.ndarray,
    circles: np.ndarray,
    circle_bits: np.ndarray,
) -> int: ...
