"""The markdown summary of an experiment: one table per scenario and the paper's question."""

from __future__ import annotations

import numpy as np

from curiobot.experiment.model import MODEL_STEPS
from curiobot.experiment.stats import bootstrap_ci, cell, field_difference, median_difference, success_difference

PAPER = {
    "reach_goal": {"intrinsic": "~100", "extrinsic": "~40", "interactive": "~20"},
    "full": {"intrinsic": "~3000", "extrinsic": "~3000 (no gain)", "interactive": "no gain"},
    "gripping": {"intrinsic": "grips frequent from ~1050"},
}


def cells(rows: list[dict], scenarios: list[str], conditions: list[str]) -> dict:
    out = {}
    for s in scenarios:
        for c in conditions:
            sel = [r for r in rows if r["scenario"] == s and r["condition"] == c]
            if sel:
                out[f"{s}/{c}"] = cell(sel)
    return out


def label(condition: str, variant: str) -> str:
    """A cell's name in the tables: the condition, and the ``--set`` values of a sweep as a
    person reads them (``intrinsic [action.safety=restrict, motivation.k=5]``; results.csv
    keeps the TOML spelling, ``action.safety="restrict";motivation.k=5``)."""
    if not variant:
        return condition
    shown = []
    for part in variant.split(";"):
        name, _, value = part.partition("=")
        if len(value) >= 2 and value[0] == value[-1] == '"' and '"' not in value[1:-1]:
            value = value[1:-1]  # a plain string: no quotes needed to read it
        shown.append(f"{name}={value}")
    return f"{condition} [{', '.join(shown)}]"


def labelled(rows: list[dict]) -> list[dict]:
    """The rows with each condition named by its cell label (for tables and plots)."""
    return [{**r, "condition": label(r["condition"], r.get("settings") or "")} for r in rows]


def markdown(
    rows: list[dict], scenarios: list[str], conditions: list[str], command: str, variants: tuple[str, ...] = ("",)
) -> str:
    """The tables of ``labelled`` rows: a line per condition and ``--set`` variant."""
    lines = [
        f"Command: `{command}`",
        "",
        "Steps to goal (a run that does not reach the goal counts at its step limit).",
        "",
    ]
    for s in scenarios:
        lines += [
            f"### {s}",
            "",
            "| condition | runs | success | mean | median [95% CI] | IQR | splits (motor) a run "
            "| in goal room: runs, median step | min distance (m), median | stalled steps a run (on the object) "
            "| steps near an obstacle a run | grips a run | paper |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
        ]
        for c in (label(c, v) for c in conditions for v in variants):
            sel = [r for r in rows if r["scenario"] == s and r["condition"] == c]
            if not sel:
                continue
            k = cell(sel)
            splits = sum(int(r["splits"]) for r in sel) / len(sel)
            motor = sum(int(r["motor_splits"]) for r in sel) / len(sel)
            lines.append(
                f"| {c} | {k['runs']} | {k['success']:.0%} | {k['mean']:.0f} | "
                f"{k['median']:.0f} [{k['ci_low']:.0f}, {k['ci_high']:.0f}] | {k['q1']:.0f}–{k['q3']:.0f} | "
                f"{splits:.1f} ({motor:.1f}) | {_exploration(sel)} | {PAPER.get(s, {}).get(c, '')} |"
            )
        lines += [""] + _model_table(rows, s, [label(c, v) for c in conditions for v in variants])
        lines += [""] + _answers(rows, s, conditions, variants) + [""]
    return "\n".join(lines)


def _model_table(rows: list[dict], scenario: str, labels: list[str]) -> list[str]:
    """The learnt model's test-set error at each of ``MODEL_STEPS`` (mean [bootstrap 95% CI]),
    a line per cell; nothing for results from before the columns."""
    keys = [
        k for k in MODEL_STEPS if any(r.get(f"model_error_{k}") is not None for r in rows if r["scenario"] == scenario)
    ]
    if not keys:
        return []
    lines = [
        "The learnt model's error on the scenario's test set (`curiobot model-set`), mean [95% CI]:",
        "",
        "| condition | " + " | ".join(f"step {k:,}" for k in keys) + " |",
        "|---|" + "---:|" * len(keys),
    ]
    for c in labels:
        sel = [r for r in rows if r["scenario"] == scenario and r["condition"] == c]
        if not sel:
            continue
        cells = []
        for k in keys:
            v = np.array(_numbers(sel, f"model_error_{k}"))
            if len(v):
                lo, hi = bootstrap_ci(v, stat=np.mean)
                cells.append(f"{v.mean():.4f} [{lo:.4f}, {hi:.4f}]")
            else:
                cells.append("—")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return lines


def _numbers(sel: list[dict], key: str) -> list[float]:
    return [float(r[key]) for r in sel if r.get(key) not in (None, "", "None")]


def _median(values: list[float]) -> float:
    v = sorted(values)
    n = len(v)
    return (v[n // 2] + v[(n - 1) // 2]) / 2 if n else float("nan")


def _exploration(sel: list[dict]) -> str:
    """The exploration columns: goal room reached (runs, median first step), closest approach,
    stalls, steps near an obstacle (a dash for results from before it was counted), grips."""
    room = _numbers(sel, "goal_room_step")
    room_text = f"{len(room)}/{len(sel)}, {_median(room):.0f}" if room else f"0/{len(sel)}, -"
    dist = _numbers(sel, "min_goal_distance")
    stalled = _numbers(sel, "stalled_steps")
    on_goal = _numbers(sel, "stalled_on_goal")  # (results from before it was counted lack it)
    grips = _numbers(sel, "grips")
    mean = lambda v: sum(v) / len(v) if v else float("nan")  # noqa: E731
    stalls = f"{mean(stalled):.0f} ({mean(on_goal):.0f})" if on_goal else f"{mean(stalled):.0f}"
    near = _numbers(sel, "near_obstacle_steps")
    near_text = f"{mean(near):.0f}" if near else "—"
    return f"{room_text} | {_median(dist):.2f} | {stalls} | {near_text} | {mean(grips):.1f}"


def _answers(rows: list[dict], scenario: str, conditions: list[str], variants: tuple[str, ...] = ("",)) -> list[str]:
    """Does adding extrinsic rewards, then the tutor, cut the steps to the goal beyond the
    spread (within each variant)? In a sweep: does each variant differ from the first, and
    does each variant's intrinsic motivation beat the first variant's random actions?"""
    pairs = [
        (label(base, v), label(more, v))
        for v in variants
        for base, more in (("intrinsic", "extrinsic"), ("extrinsic", "interactive"), ("random", "intrinsic"))
    ]
    pairs += [(label(c, variants[0]), label(c, v)) for c in conditions for v in variants[1:]]
    # and each variant's curiosity against the baseline as the first settings have it
    pairs += [(label("random", variants[0]), label("intrinsic", v)) for v in variants[1:]]
    out = []
    for base, more in pairs:
        a = [r for r in rows if r["scenario"] == scenario and r["condition"] == base]
        b = [r for r in rows if r["scenario"] == scenario and r["condition"] == more]
        if a and b:
            out += comparison(base, a, more, b)
    return out


def comparison(base: str, a: list[dict], more: str, b: list[dict]) -> list[str]:
    """How the runs ``b`` (named ``more``) differ from ``a`` (``base``): the steps to the goal,
    the success rate and the exploration columns, each with its bootstrap 95% interval."""
    d, lo, hi = median_difference(a, b)
    if hi < 0:
        verdict = "yes: fewer steps, and the 95% interval of the difference excludes 0"
    elif lo > 0:
        verdict = "no: more steps, beyond the spread"
    else:
        verdict = "no difference beyond the spread (the 95% interval includes 0)"
    sd, slo, shi = success_difference(a, b)
    beyond = "beyond the spread" if slo > 0 or shi < 0 else "within the spread"
    return [
        f"- {more} vs {base}: median difference {d:+.0f} steps [{lo:+.0f}, {hi:+.0f}] — {verdict}",
        f"  success rate {sd:+.0%} [{slo:+.0%}, {shi:+.0%}] ({beyond})",
        "  " + _exploration_differences(a, b),
    ]


def with_stalls_elsewhere(rows: list[dict]) -> list[dict]:
    """The rows with ``stalled_elsewhere``: stalled steps against walls and obstacles (where
    a run counted the ones against the object)."""
    out = []
    for r in rows:
        on_goal, stalled = r.get("stalled_on_goal"), r.get("stalled_steps")
        if on_goal in (None, "", "None") or stalled in (None, "", "None"):
            out.append(r)
        else:
            out.append({**r, "stalled_elsewhere": float(stalled) - float(on_goal)})
    return out


def _exploration_differences(a: list[dict], b: list[dict]) -> str:
    """The exploration columns compared, each with its bootstrap interval (issue 11's criteria)."""
    parts = []
    a, b = with_stalls_elsewhere(a), with_stalls_elsewhere(b)
    for what, key, stat, censor, fmt in (
        ("first entry into the goal's room (never: the limit), median", "goal_room_step", np.median, True, ".0f"),
        ("closest to the object (m), median", "min_goal_distance", np.median, False, ".2f"),
        ("stalled steps a run, mean", "stalled_steps", np.mean, False, ".0f"),
        ("of them not against the object, mean", "stalled_elsewhere", np.mean, False, ".0f"),
        ("steps near an obstacle (sonar < 0.25 m), mean", "near_obstacle_steps", np.mean, False, ".0f"),
        (
            "the learnt model's test error (a test set over the whole floor), median",
            "model_error",
            np.median,
            False,
            ".5f",
        ),
        *(
            (f"the learnt model's test error at step {k:,}, mean", f"model_error_{k}", np.mean, False, ".5f")
            for k in MODEL_STEPS
        ),
    ):
        d, lo, hi = field_difference(a, b, key, stat, censor_at_limit=censor)
        if np.isnan(d):
            continue
        beyond = "beyond the spread" if lo > 0 or hi < 0 else "within the spread"
        parts.append(f"{what} {d:+{fmt}} [{lo:+{fmt}}, {hi:+{fmt}}] ({beyond})")
    return "; ".join(parts)
