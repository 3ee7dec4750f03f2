"""Experiment plots: steps to goal per condition, the paper's Fig. 2 and Fig. 4, goal-room entry,
exploration against stalls, the learnt model's error against steps."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from curiobot.experiment import tables
from curiobot.experiment.matrix import Trace
from curiobot.experiment.model import MODEL_STEPS
from curiobot.experiment.stats import bootstrap_ci, steps_to_goal
from curiobot.services.recorder.plots import pyplot, save_figure
from curiobot.shared.worlds import load_arena


def plot_steps_to_goal(rows: list[dict], scenarios: list[str], conditions: list[str], out: Path) -> Path:
    plt = pyplot()
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.5 * len(scenarios), 4), squeeze=False)
    for ax, scen in zip(axes[0], scenarios):
        data, labels = [], []
        for cond in conditions:
            cell = [r for r in rows if r["scenario"] == scen and r["condition"] == cond]
            if cell:
                data.append(steps_to_goal(cell))
                labels.append(cond)
        ax.boxplot(data, showfliers=False)
        ax.set_xticks(range(1, len(labels) + 1), labels, rotation=20)
        rng = np.random.default_rng(0)
        for i, values in enumerate(data, start=1):
            ax.plot(i + rng.uniform(-0.12, 0.12, len(values)), values, "o", ms=3, alpha=0.6)
        limit = max(r["step_limit"] for r in rows if r["scenario"] == scen)
        ax.axhline(limit, color="tab:red", lw=0.8, ls="--", label="step limit (goal not reached)")
        ax.set(title=scen, ylabel="steps to goal")
        ax.legend(fontsize=7, loc="upper right")
    return save_figure(fig, out / "steps_to_goal.png")


def plot_model_error(rows: list[dict], scenarios: list[str], labels: list[str], out: Path) -> Path | None:
    """The learnt model's error on the scenario's test set against steps (``model_error_<step>``),
    a line per cell (``labelled`` rows): the mean with its bootstrap 95 % interval. None when no
    run has the columns (a results table from before them)."""
    steps = [k for k in MODEL_STEPS if any(r.get(f"model_error_{k}") is not None for r in rows)]
    if not steps:
        return None
    plt = pyplot()
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.8 * len(scenarios), 4), squeeze=False)
    for ax, scen in zip(axes[0], scenarios):
        for label in labels:
            cell = [r for r in rows if r["scenario"] == scen and r["condition"] == label]
            xs, means, los, his = [], [], [], []
            for k in steps:
                values = np.array([r[f"model_error_{k}"] for r in cell if r.get(f"model_error_{k}") is not None])
                if len(values):
                    lo, hi = bootstrap_ci(values, stat=np.mean)
                    xs.append(k)
                    means.append(float(values.mean()))
                    los.append(lo)
                    his.append(hi)
            if xs:
                (line,) = ax.plot(xs, means, "o-", ms=3, label=f"{label} ({len(cell)})")
                ax.fill_between(xs, los, his, color=line.get_color(), alpha=0.15)
        ax.set(title=scen, xlabel="step", ylabel="test-set error (mean, 95% CI)")
        ax.legend(fontsize=7)
    return save_figure(fig, out / "model_error.png")


def plot_goal_room(rows: list[dict], labels: list[str], out: Path) -> Path | None:
    """Exploration across runs: the share of full runs that have entered the goal object's
    room by each step, a line per cell (``labelled`` rows); None without full runs."""
    full = [r for r in rows if r["scenario"] == "full"]
    if not full:
        return None
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.2))
    limit = max(int(r["step_limit"]) for r in full)
    steps = np.arange(limit + 1)
    for name in labels:
        cell = [r for r in full if r["condition"] == name]
        if not cell:
            continue
        entered = np.sort([int(r["goal_room_step"]) for r in cell if r["goal_room_step"] not in (None, "", "None")])
        share = np.searchsorted(entered, steps, side="right") / len(cell)
        style = "--" if name.startswith("random") else "-"  # the baseline dashed
        ax.step(steps, share, style, where="post", lw=1.4, label=f"{name} ({len(entered)}/{len(cell)} runs)")
    ax.set(xlabel="step", ylabel="share of runs that entered", ylim=(0, 1.02), xlim=(0, limit))
    ax.set_title("Entering the goal object's room (full)")
    ax.legend(fontsize=7, loc="upper left")
    return save_figure(fig, out / "goal_room.png")


def plot_gripping(trace: Trace, out: Path, title: str, window: int = 100, top: int = 4) -> Path:
    """Fig. 2: LP of the busiest (region, motor bin) cells over time, and how often the gripper is closed."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 4.5))
    busiest = sorted(trace.lp, key=lambda r: -len(trace.lp[r]))[:top]
    for cell in busiest:
        t, v = zip(*trace.lp[cell])
        ax.plot(t, v, lw=0.9, label=f"LP region {cell[0]}, bin {cell[1]}")
    values = [v for rid in busiest for _, v in trace.lp[rid]]
    if values:  # the first few errors of a fresh region swing LP wildly: scale to the bulk
        lo, hi = np.quantile(values, [0.01, 0.99])
        pad = 0.1 * (hi - lo or 1.0)
        ax.set_ylim(lo - pad, hi + pad)
    ax.set(xlabel="step", ylabel="learning progress", title=title)
    ax2 = ax.twinx()
    steps = max((t for pts in trace.lp.values() for t, _ in pts), default=0) + 1
    closes = np.zeros(steps)
    closes[[t for t in trace.closes if t < steps]] = 1.0
    kernel = np.ones(window) / window
    ax2.plot(np.convolve(closes, kernel, mode="same"), color="k", lw=1.4, label=f"gripper closing ({window}-step mean)")
    if trace.grips:
        ax2.plot(trace.grips, [1.02] * len(trace.grips), "v", color="tab:red", ms=4, label="grip")
    ax2.set(ylabel="frequency of closing actions", ylim=(0, 1.08))
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], fontsize=7, loc="upper left")
    return save_figure(fig, out / "gripping_lp.png")


def plot_closing(traces: list[Trace], out: Path, title: str, window: int = 100) -> Path:
    """The paper's Fig. 2 question across runs: the share of closing commands in a moving
    window, mean over runs with a 10-90% band, and where the grips fall."""
    plt = pyplot()
    steps = max((max(t.closes, default=0) for t in traces), default=0) + 1
    kernel = np.ones(window) / window
    rows = []
    for trace in traces:
        closes = np.zeros(steps)
        closes[trace.closes] = 1.0
        rows.append(np.convolve(closes, kernel, mode="valid"))
    freq = np.array(rows)
    x = np.arange(freq.shape[1]) + window // 2
    fig, ax = plt.subplots(figsize=(9, 4))
    lo, hi = np.quantile(freq, [0.1, 0.9], axis=0)
    ax.fill_between(x, lo, hi, color="tab:blue", alpha=0.2, lw=0, label="10-90% of runs")
    ax.plot(
        x, freq.mean(axis=0), color="tab:blue", lw=1.5, label=f"mean share of closing commands ({window}-step window)"
    )
    ax.axhline(1 / 3, color="0.5", lw=0.8, ls="--", label="a uniform choice (1/3)")
    grips = [g for t in traces for g in t.grips]
    if grips:
        ax.plot(grips, np.full(len(grips), 0.98), "|", color="tab:red", ms=8, label="grips (all runs)")
    ax.set(xlabel="step", ylabel="share of closing commands", ylim=(0, 1), xlim=(0, steps), title=title)
    ax.legend(fontsize=7, loc="upper left")
    return save_figure(fig, out / "closing.png")


def plot_path(trace: Trace, world: str, goal: tuple[float, float], out: Path, title: str) -> Path:
    """Fig. 4: one path through the arena."""
    plt = pyplot()
    arena = load_arena(world)
    fig, ax = plt.subplots(figsize=(8, 5))
    for box in arena.boxes:
        xs, ys = zip(*box.corners)
        ax.fill(xs, ys, color="0.35" if box.kind == "wall" else "tab:green", alpha=0.85)
    if trace.path:
        xs, ys = zip(*trace.path)
        ax.plot(xs, ys, lw=0.7, color="tab:blue")
        ax.plot(xs[0], ys[0], "o", color="tab:blue", label="start")
        ax.plot(xs[-1], ys[-1], "s", color="tab:blue", label="end")
    ax.plot(*goal, "o", color="tab:red", ms=7, label="goal object")
    ax.set_aspect("equal")
    ax.set(title=title, xlabel="x (m)", ylabel="y (m)")
    ax.legend(fontsize=8, loc="upper right")
    return save_figure(fig, out / "full_path.png")


def plot_grip_lp(curves: dict[str, np.ndarray], out: Path, title: str) -> Path:
    """Fig. 2's question: the LP of the grip's cell around grips, against chance steps."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(curves["offsets"], curves["grips"], color="tab:red", lw=1.6, label="around grips")
    ax.plot(curves["offsets"], curves["chance"], color="0.4", lw=1.2, ls="--", label="around chance steps, same cells")
    ax.axvline(0, color="k", lw=0.6)
    ax.axhline(0, color="k", lw=0.4)
    ax.set(xlabel="steps from the grip", ylabel="LP of the grip's (region, bin), from just before", title=title)
    ax.legend(fontsize=8)
    return save_figure(fig, out / "grip_lp.png")


def add_points(out: list[dict], rows: list[dict], name: str, conditions: tuple[str, ...] = ()) -> None:
    """Append the points of one folder's ``rows`` (of one scenario) to ``out``."""
    cells = dict.fromkeys((r["condition"], r.get("settings") or "") for r in rows)
    for condition, variant in cells:
        if conditions and condition not in conditions:
            continue
        cell = [r for r in rows if (r["condition"], r.get("settings") or "") == (condition, variant)]
        runs = sorted((r["seed"], r["goal_room_step"], r["stalled_steps"]) for r in cell)
        twin = next((p for p in out if p["condition"] == condition and p["_runs"] == runs), None)
        if twin is not None:  # the same runs in another folder or variant (random ignores motivation)
            twin["same_runs"].append(f"{name}: {tables.label(condition, variant)}")
            continue
        entered = np.array([r["goal_room_step"] is not None for r in cell], dtype=float)
        stalled = np.array([r["stalled_steps"] for r in cell], dtype=float)
        apart = [r["stalled_elsewhere"] for r in tables.with_stalls_elsewhere(cell) if "stalled_elsewhere" in r]
        elsewhere = float(np.mean(apart)) if len(apart) == len(cell) else None
        out.append(
            {
                "_runs": runs,
                "same_runs": [],
                "folder": name,
                "condition": condition,
                "cell": tables.label(condition, variant),
                "runs": len(cell),
                "goal_room": float(entered.mean()),
                "goal_room_ci": bootstrap_ci(entered, np.mean),
                "stalled": float(stalled.mean()),
                "stalled_ci": bootstrap_ci(stalled, np.mean),
                "stalled_elsewhere": elsewhere,
            }
        )


def plot_tradeoff_of(rows: list[dict], out: Path) -> Path | None:
    """``tradeoff.png`` (``curiobot tradeoff``) of one experiment's (or pool's) full runs in ``out``; None without them."""
    pts: list[dict] = []
    add_points(pts, [r for r in rows if r["scenario"] == "full"], out.name)
    return plot_tradeoff(pts, out / "tradeoff.png", "full") if pts else None


def plot_tradeoff(pts: list[dict], out: Path, scenario: str) -> Path:
    """Goal-room share against stalled steps (log scale), a marker per folder, random hollow."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 5.6))
    folders = list(dict.fromkeys(p["folder"] for p in pts))
    markers = "osD^vP*X<>"
    for p in pts:
        i = folders.index(p["folder"])
        colour = f"C{i % 10}"
        x, (xlo, xhi) = max(p["stalled"], 0.5), p["stalled_ci"]
        y, (ylo, yhi) = p["goal_room"], p["goal_room_ci"]
        ax.errorbar(
            x,
            y,
            xerr=[[x - max(xlo, 0.5)], [max(xhi, 0.5) - x]],
            yerr=[[y - ylo], [yhi - y]],
            fmt=markers[i % len(markers)],
            color=colour,
            mfc="white" if p["condition"] == "random" else colour,
            ms=7,
            capsize=2,
            lw=0.8,
        )
        ax.annotate(p["cell"], (x, y), xytext=(4, 3), textcoords="offset points", fontsize=6, color=colour)
    for i, folder in enumerate(folders):
        ax.plot([], [], markers[i % len(markers)], color=f"C{i % 10}", label=folder)
    ax.plot([], [], "o", color="grey", mfc="white", label="random (hollow)")
    reference = next((p for p in pts if p["condition"] == "random"), None)
    if reference is not None:  # issue 11's bound: at most twice random's stalls
        ax.axvline(max(2 * reference["stalled"], 0.5), color="grey", ls=":", lw=1)
        ax.annotate(
            f"2x the stalls of {reference['folder']}: {reference['cell']}",
            (max(2 * reference["stalled"], 0.5), 1.03),
            xytext=(3, -8),
            textcoords="offset points",
            fontsize=6,
            color="grey",
        )
    ax.set_xscale("log")
    ax.set(xlabel="stalled steps a run, mean (log scale)", ylabel="share of runs that entered the goal's room")
    ax.set_ylim(-0.02, 1.05)
    ax.set_title(f"Exploration against stalls ({scenario}), 95% intervals over runs")
    ax.legend(fontsize=7, loc="lower right")
    return save_figure(fig, out)
