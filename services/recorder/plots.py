"""PNG plots of a run: learning progress per region, rewards, the robot's path."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from curiobot.services.recorder import entities as E
from curiobot.services.recorder.reader import Recording, splits_at
from curiobot.shared.lazy import require


def pyplot():  # noqa: ANN201 (matplotlib.pyplot)
    """matplotlib's pyplot on the Agg backend, on first use (``MissingExtra`` without curiobot[viz])."""
    require("matplotlib")
    import matplotlib  # heavy (~0.3 s) and only for plots: not at module level

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy, as above

    return plt


def plot_lp(rec: Recording, out: Path, top: int = 8) -> Path:
    """LP of the (region, motor bin) cells that learnt most often, over steps; other cells in
    grey; splits as dotted lines. The y range leaves out the extreme 1% (an early spike would
    flatten every other curve); what it clips is said on the plot."""
    plt = pyplot()
    series = {e[len(E.LP) + 1 :]: rec.series(e) for e in rec.scalars if e.startswith(E.LP + "/")}
    busiest = sorted(series, key=lambda k: -len(series[k][0]))[:top]
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for rid, (t, v) in series.items():
        if rid not in busiest:
            ax.plot(t, v, color="0.85", lw=0.6)
    for rid in busiest:
        t, v = series[rid]
        region, _, b = rid.partition("/")
        ax.plot(t, v, lw=1.1, label=f"region {region}, bin {b}" if b else f"region {region}")
    for i, split in enumerate(splits_at(rec)):
        ax.axvline(split, color="0.4", lw=0.6, ls=":", label="split" if i == 0 else None)
    ax.axhline(0.0, color="k", lw=0.5)
    values = np.concatenate([np.asarray(v, dtype=float) for _, v in series.values()]) if series else np.zeros(1)
    low, high = robust_limits(values)
    clipped = int(np.sum((values < low) | (values > high)))
    ax.set_ylim(low, high)
    ax.set_xlim(left=0, right=max(rec_steps(rec), 1))
    title = "Learning progress per (region, motor bin)"
    if clipped:
        title += f" ({clipped} of {values.size} values beyond the range shown)"
    ax.set(xlabel="step", ylabel="learning progress (eq. 2)", title=title)
    if busiest:
        ax.legend(fontsize=7, ncol=2)
    return save_figure(fig, out / "learning_progress.png")


def robust_limits(values: np.ndarray, tail: float = 1.0) -> tuple[float, float]:
    """y limits holding all but the ``tail`` % most extreme values (both ends), and 0."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return -1.0, 1.0
    low, high = np.percentile(finite, [tail, 100.0 - tail])
    low, high = min(float(low), 0.0), max(float(high), 0.0)
    pad = 0.08 * (high - low) or 0.1
    return low - pad, high + pad


def rec_steps(rec: Recording) -> int:
    robot = rec.points.get(E.ROBOT, [])
    return max((t for t, _ in robot), default=0)


def plot_rewards(rec: Recording, out: Path) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 3.5))
    for entity in sorted(e for e in rec.scalars if e.startswith(E.REWARD_EVENTS + "/")):
        t, v = rec.series(entity)
        total, cum = 0.0, []
        for x in v:
            total += x
            cum.append(total)
        ax.step(t, cum, where="post", label=entity.rsplit("/", 1)[1])
    ax.set_xlim(left=0, right=max(rec_steps(rec), 1))
    ax.set(xlabel="step", ylabel="cumulative reward", title="Rewards earned, by kind; tutor rewards")
    handles = list(ax.lines)
    tutor = [(E.TUTOR, "v", "tutor reward sent"), (E.TUTOR_CREDITED, "D", "tutor reward credited (its step)")]
    if any(rec.scalars.get(entity) for entity, *_ in tutor):
        each = ax.twinx()  # one point a reward, at its own scale beside the cumulative sums
        each.set_ylabel("tutor reward")
        for (entity, marker, label), colour in zip(tutor, ("tab:orange", "goldenrod"), strict=True):
            t, v = rec.series(entity)
            if len(t):
                # the credited hollow, so a sent reward under it still shows
                face = "none" if entity == E.TUTOR_CREDITED else colour
                handles.append(
                    each.scatter(t, v, marker=marker, s=26, facecolors=face, edgecolors=colour, label=label, zorder=3)
                )
    if handles:
        ax.legend(handles=handles, fontsize=8, loc="upper left")
    return save_figure(fig, out / "rewards.png")


def plot_path(rec: Recording, out: Path, title: str = "Robot path") -> Path:
    """The arena, and the path coloured by step (colour bar), from its start to its end."""
    plt = pyplot()
    from matplotlib.collections import LineCollection  # heavy, with pyplot (see pyplot())

    fig, ax = plt.subplots(figsize=(8, 5))
    for entity, colour in ((E.WALLS, "0.3"), (E.OBSTACLES, "tab:green")):
        for strip in rec.strips.get(entity, []):
            xs, ys = zip(*strip)
            ax.fill(xs, ys, color=colour, alpha=0.8)
    rows = sorted(rec.points.get(E.ROBOT, []))
    if rows:
        steps = np.array([t for t, _ in rows], dtype=float)
        xy = np.array([p[0] for _, p in rows], dtype=float)
        if len(xy) > 1:
            segments = np.stack([xy[:-1], xy[1:]], axis=1)
            line = LineCollection(list(segments), cmap="viridis", linewidths=1.0)
            line.set_array(steps[1:])
            ax.add_collection(line)
            fig.colorbar(line, ax=ax, label="step", fraction=0.035, pad=0.02)
        ax.plot(*xy[0], "o", ms=7, mfc="white", mec="k", label=f"start (step {int(steps[0])})")
        ax.plot(*xy[-1], "s", ms=7, color="k", label=f"end (step {int(steps[-1])})")
    goal = sorted(rec.points.get(E.GOAL, []))
    if goal:
        ax.plot(*goal[0][1][0], "*", ms=12, color="tab:red", label="goal object")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set(title=title, xlabel="x (m)", ylabel="y (m)")
    ax.legend(fontsize=8, loc="upper right")
    return save_figure(fig, out / "path.png")


def save_figure(fig, path: Path) -> Path:
    """Write a figure as PNG (creating its folder) and close it."""
    plt = pyplot()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
