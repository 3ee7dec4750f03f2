"""The paper's Fig. 2 question, measured: does learning progress rise around grips?

Fig. 2 shows the LP of the gripping activity rising as grips become frequent. Here the
question is asked of every grip of every run, of the cell (region, motor bin) being learnt
at the grip's step (its LP as a step function: the value of its latest update): did its
LP rise into the grip (just before minus ``window`` steps before), and is it higher in the
``window`` steps after than in those before? (Both chosen on seeds 100-119, which no
reported figure uses: LP rose into grips there and fell after them.)
Chance is the same rise measured at steps of the same run at which the same cell was
learnt and no grip happened, drawn with a seeded generator; a rise "beyond chance" is a
mean rise above the 97.5th percentile of the chance means (p one-sided). The interval
of the mean rise is a bootstrap over runs (a run's grips are not independent).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from curiobot.experiment.matrix import Trace
from curiobot.experiment.stats import bootstrap_ci

DRAWS = 2000


@dataclass(frozen=True)
class GripCell:
    run: int
    step: int
    times: np.ndarray
    """the steps at which the grip's cell was learnt, ascending."""
    values: np.ndarray
    """its LP after each of those updates."""
    others: np.ndarray
    """steps at which that cell was learnt and no grip happened (chance's draws)."""


def _cell_at(trace: Trace) -> dict[int, tuple[int, int]]:
    return {t: cell for cell, pts in trace.lp.items() for t, _ in pts}


def grip_cells(traces: list[Trace], window: int) -> list[GripCell]:
    """Every grip with a learnt cell and ``window`` steps of that cell's history either side."""
    out = []
    for run, trace in enumerate(traces):
        cell_at = _cell_at(trace)
        grips = set(trace.grips)
        for g in trace.grips:
            cell = cell_at.get(g)
            if cell is None:
                continue
            times = np.array([t for t, _ in trace.lp[cell]], dtype=np.int64)
            values = np.array([v for _, v in trace.lp[cell]], dtype=float)
            if times[0] > g - window or times[-1] < g + window:
                continue  # not enough of the cell's history on one side
            ok = (times >= times[0] + window) & (times <= times[-1] - window)
            others = np.array([t for t in times[ok] if t not in grips], dtype=np.int64)
            if len(others):
                out.append(GripCell(run, g, times, values, others))
    return out


def _level(cell: GripCell, steps: np.ndarray) -> np.ndarray:
    """The cell's LP at each step (the value of its latest update at or before it)."""
    i = np.searchsorted(cell.times, steps, side="right") - 1
    return cell.values[np.clip(i, 0, len(cell.values) - 1)]


def rise(cell: GripCell, at: int, window: int) -> float:
    """The cell's mean LP over the ``window`` steps after ``at`` minus over those before."""
    before = _level(cell, np.arange(at - window, at))
    after = _level(cell, np.arange(at + 1, at + window + 1))
    return float(after.mean() - before.mean())


def lead(cell: GripCell, at: int, window: int) -> float:
    """How much the cell's LP rose into ``at``: its value just before minus ``window`` steps before."""
    v = _level(cell, np.array([at - window, at - 1]))
    return float(v[1] - v[0])


STATISTICS = {"rise_into": lead, "after_minus_before": rise}
"""what is asked of each grip: did LP rise into it (Fig. 2's rising LP as grips come), and
is it higher after it than before."""


def lp_around_grips(traces: list[Trace], window: int = 50, seed: int = 0) -> dict[str, object]:
    cells = grip_cells(traces, window)
    found: dict[str, object] = {"grips": len(cells), "runs": len({c.run for c in cells}), "window": window}
    if not cells:
        return found
    rng = np.random.default_rng(seed)
    runs = np.array([c.run for c in cells])
    ids = np.unique(runs)
    for name, stat in STATISTICS.items():
        observed = np.array([stat(c, c.step, window) for c in cells])
        chance = np.array(
            [np.mean([stat(c, int(rng.choice(c.others)), window) for c in cells]) for _ in range(DRAWS // 10)]
        )
        boots = [
            np.concatenate([observed[runs == r] for r in rng.choice(ids, size=len(ids))]).mean() for _ in range(DRAWS)
        ]
        lo, hi = np.quantile(boots, [0.025, 0.975])
        mean = float(observed.mean())
        found[name] = {
            "mean": mean,
            "ci_low": float(lo),
            "ci_high": float(hi),
            "chance_mean": float(chance.mean()),
            "chance_high": float(np.quantile(chance, 0.975)),
            "p_one_sided": float((1 + np.sum(chance >= mean)) / (1 + len(chance))),
            "positive_share": float(np.mean(observed > 0)),
        }
    return found


def triggered_average(traces: list[Trace], window: int = 50, seed: int = 0) -> dict[str, np.ndarray]:
    """Offsets -window..window and the mean LP of the grip's cell there minus its value just
    before the grip, at the grips and at chance steps of the same cells (20 a grip)."""
    cells = grip_cells(traces, window)
    offsets = np.arange(-window, window + 1)
    if not cells:
        return {"offsets": offsets, "grips": np.zeros(len(offsets)), "chance": np.zeros(len(offsets))}
    rng = np.random.default_rng(seed)

    def curve(c: GripCell, at: int) -> np.ndarray:
        return _level(c, at + offsets) - _level(c, np.array([at - 1]))[0]

    grips = np.mean([curve(c, c.step) for c in cells], axis=0)
    chance = np.mean([curve(c, int(t)) for c in cells for t in rng.choice(c.others, size=20)], axis=0)
    return {"offsets": offsets, "grips": grips, "chance": chance}


def closing_rise(traces: list[Trace], steps: int, seed: int = 0) -> dict[str, float | int]:
    """Fig. 2's other half: does a run close the gripper more often late than early? Each
    run's share of closing commands in the last third of its ``steps`` minus that in the
    first third (thirds fixed before any run was looked at: no seeds chose them), the mean
    over runs with a bootstrap 95% interval over runs, and how many runs rose."""
    third = steps // 3
    early, late = [], []
    for trace in traces:
        closes = np.asarray(trace.closes, dtype=np.int64)
        early.append(float(((closes >= 0) & (closes < third)).sum() / third))
        late.append(float(((closes >= steps - third) & (closes < steps)).sum() / third))
    e, la = np.array(early), np.array(late)
    if len(e) == 0:
        return {"runs": 0, "steps": steps}
    lo, hi = bootstrap_ci(la - e, stat=np.mean, seed=seed)
    return {
        "runs": len(e),
        "steps": steps,
        "early_share": float(e.mean()),
        "late_share": float(la.mean()),
        "late_minus_early": float((la - e).mean()),
        "ci_low": float(lo),
        "ci_high": float(hi),
        "runs_rising": int(np.sum(la > e)),
    }


def closing_verdict(found: dict[str, float | int]) -> str:
    if not found.get("runs"):
        return "no gripping run"
    third = int(found["steps"]) // 3
    rises = "beyond the interval" if found["ci_low"] > 0 else "not beyond the interval"
    return (
        f"share of closing commands over {found['runs']} runs: {found['early_share']:.3f} in steps 0-{third - 1}, "
        f"{found['late_share']:.3f} in the last {third}; late minus early {found['late_minus_early']:+.3f} "
        f"[{found['ci_low']:+.3f}, {found['ci_high']:+.3f}], rising in {found['runs_rising']} of {found['runs']} runs "
        f"— {rises}"
    )


def verdict(found: dict[str, object]) -> str:
    if not found.get("grips"):
        return "no grip with enough of its cell's history on both sides"
    lines = [f"{found['grips']} grips in {found['runs']} runs, window {found['window']} steps:"]
    for name, what in (("rise_into", "LP rise into the grip"), ("after_minus_before", "LP after minus before")):
        f = found[name]
        assert isinstance(f, dict)
        beyond = "beyond chance" if f["mean"] > f["chance_high"] else "not beyond chance"
        lines.append(
            f"- {what}: {f['mean']:+.4f} [{f['ci_low']:+.4f}, {f['ci_high']:+.4f}] against chance "
            f"{f['chance_mean']:+.4f} (97.5%: {f['chance_high']:+.4f}), p = {f['p_one_sided']:.3f}, "
            f"positive at {f['positive_share']:.0%} of grips — {beyond}"
        )
    return "\n".join(lines)
