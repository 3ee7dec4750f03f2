"""PNG plots of a run: learning progress per region, rewards, the robot's path."""

from __future__ import annotations

from pathlib import Path

from services.recorder import entities as E
from services.recorder.reader import Recording


def pyplot():  # noqa: ANN201 (matplotlib.pyplot)
    """matplotlib's pyplot on the Agg backend, on first use."""
    import matplotlib  # heavy (~0.3 s) and only for plots: not at module level

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy, as above

    return plt


def plot_lp(rec: Recording, out: Path, top: int = 8) -> Path:
    """LP of the (region, motor bin) cells that learnt most often, over steps; other cells in grey."""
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
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set(xlabel="step", ylabel="learning progress", title="Learning progress per (region, motor bin)")
    if busiest:
        ax.legend(fontsize=7, ncol=2)
    return save_figure(fig, out / "learning_progress.png")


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
    ax.set(xlabel="step", ylabel="cumulative reward", title="Rewards earned, by kind")
    if ax.lines:
        ax.legend(fontsize=8)
    return save_figure(fig, out / "rewards.png")


def plot_path(rec: Recording, out: Path, title: str = "Robot path") -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 5))
    for entity, colour in ((E.WALLS, "0.3"), (E.OBSTACLES, "tab:green")):
        for strip in rec.strips.get(entity, []):
            xs, ys = zip(*strip)
            ax.fill(xs, ys, color=colour, alpha=0.8)
    path = [p[0] for _, p in sorted(rec.points.get(E.ROBOT, []))]
    if path:
        xs, ys = zip(*path)
        ax.plot(xs, ys, color="tab:blue", lw=0.8)
        ax.plot(xs[0], ys[0], "o", color="tab:blue", label="start")
    goal = sorted(rec.points.get(E.GOAL, []))
    if goal:
        ax.plot(*goal[0][1][0], "o", color="tab:red", label="goal object")
    ax.set_aspect("equal")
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
