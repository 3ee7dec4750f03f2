"""Statistics of a results table: steps to goal per cell, and condition differences.

Runs that do not reach the goal count at their step limit (right-censored), so the
mean and median of "steps to goal" are lower bounds when the success rate is below
1; the success rate is reported beside them. Confidence intervals are percentile
bootstraps with a fixed seed (the same results give the same table).
"""

from __future__ import annotations

import numpy as np

BOOTSTRAP = 2000


def steps_to_goal(rows: list[dict]) -> np.ndarray:
    return np.array([r["goal_step"] if r["goal_reached"] else r["step_limit"] for r in rows], dtype=float)


def bootstrap_ci(values: np.ndarray, stat=np.median, seed: int = 0, level: float = 0.95) -> tuple[float, float]:
    if len(values) == 0:
        return (float("nan"), float("nan"))
    rng = np.random.default_rng(seed)
    draws = rng.choice(values, size=(BOOTSTRAP, len(values)), replace=True)
    stats = stat(draws, axis=1)
    lo, hi = np.quantile(stats, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(lo), float(hi)


def cell(rows: list[dict]) -> dict:
    x = steps_to_goal(rows)
    lo, hi = bootstrap_ci(x)
    q1, q3 = np.quantile(x, [0.25, 0.75])
    return {
        "runs": len(rows),
        "success": float(np.mean([r["goal_reached"] for r in rows])),
        "mean": float(x.mean()),
        "median": float(np.median(x)),
        "q1": float(q1),
        "q3": float(q3),
        "ci_low": lo,
        "ci_high": hi,
    }


def median_difference(a: list[dict], b: list[dict], seed: int = 0) -> tuple[float, float, float]:
    """median(b) - median(a) with a bootstrap 95% interval (b is the condition compared to a)."""
    xa, xb = steps_to_goal(a), steps_to_goal(b)
    rng = np.random.default_rng(seed)
    da = np.median(rng.choice(xa, size=(BOOTSTRAP, len(xa))), axis=1)
    db = np.median(rng.choice(xb, size=(BOOTSTRAP, len(xb))), axis=1)
    lo, hi = np.quantile(db - da, [0.025, 0.975])
    return float(np.median(xb) - np.median(xa)), float(lo), float(hi)


def success_difference(a: list[dict], b: list[dict], seed: int = 0) -> tuple[float, float, float]:
    """success rate of b minus that of a, with a bootstrap 95% interval."""
    sa = np.array([bool(r["goal_reached"]) for r in a], dtype=float)
    sb = np.array([bool(r["goal_reached"]) for r in b], dtype=float)
    rng = np.random.default_rng(seed)
    da = rng.choice(sa, size=(BOOTSTRAP, len(sa))).mean(axis=1)
    db = rng.choice(sb, size=(BOOTSTRAP, len(sb))).mean(axis=1)
    lo, hi = np.quantile(db - da, [0.025, 0.975])
    return float(sb.mean() - sa.mean()), float(lo), float(hi)


def field_difference(
    a: list[dict], b: list[dict], key: str, stat=np.median, censor_at_limit: bool = False, seed: int = 0
) -> tuple[float, float, float]:
    """stat(b) - stat(a) of a results column, with a bootstrap 95% interval; with
    ``censor_at_limit`` a run without a value (never got there) counts at its step limit."""

    def values(rows: list[dict]) -> np.ndarray:
        out = []
        for r in rows:
            v = r.get(key)
            if v in (None, "", "None"):
                if not censor_at_limit:
                    continue
                v = r["step_limit"]
            out.append(float(v))
        return np.array(out)

    xa, xb = values(a), values(b)
    if len(xa) == 0 or len(xb) == 0:
        return float("nan"), float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    da = stat(rng.choice(xa, size=(BOOTSTRAP, len(xa))), axis=1)
    db = stat(rng.choice(xb, size=(BOOTSTRAP, len(xb))), axis=1)
    lo, hi = np.quantile(db - da, [0.025, 0.975])
    return float(stat(xb) - stat(xa)), float(lo), float(hi)
