"""Write docs/results/index.md, the index of every result, from the result folders
(``python docs/make_results.py``; ``--prune`` first deletes the plots no page shows).

Results are kept by the question they answer: ``docs/results/<question>/index.md`` is the
question's page (its title is the question, its first paragraph the answer), and every folder
under it with an ``experiment.json`` is one command's output. The index lists each question
with its answer, and each of its folders with the command that wrote it, the commit, the
settings it changed from the defaults, its seeds and its runs. A test checks that the
committed index is what this script writes, so it cannot go stale.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import re
import shlex
import sys
from pathlib import Path

from curiobot.shared.loading import load_run_config

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results"
OUT = RESULTS / "index.md"
QUESTIONS = ("paper", "rich-tutor", "fig2", "curiosity", "three-activity", "options", "ablations")
"""the question folders of docs/results, in the order the index gives them."""

HEAD = """\
# Results

Every result curiobot reports, by the question it answers. Each question has a page — its
answer, its tables with 95% intervals, its plots and what it does not show — and one or more
folders, each written by one command: `experiment.json` (the command, the commit, every
resolved setting), `results.csv` (one row a run: the same command writes the same bytes),
`summary.md` (every table of the experiment, each comparison with a bootstrap interval) and
the plots the page shows. A run is a pure function of its scenario, condition, settings and
seed, so any folder is one command away (`curiobot experiment ... --out DIR`, about 5 minutes
for 300 runs on a 2-core machine).

How they are measured: 20 seeds a cell or more; settings chosen on a block of seeds the
results are not reported on (seeds 100–119 unless a page says otherwise); a difference counts
only beyond the spread (its 95% bootstrap interval excludes 0). What was tried and not kept is
in the [research log](../research-log.md), with the commit that holds its folders.

A folder's settings are what its command changed from the defaults, and where its commit's
defaults differ from today's in a setting its runs depend on, their value then: that folder's
command gives other results now (since 4327f7f, issue 27, the defaults' scripted tutor is the
rich one watching every step; the plain tutor of before: `deploy/overlays/plain-tutor.toml`).

This page is generated from the folders by `python docs/make_results.py`; a test fails when it
is stale.
"""


def _title_and_answer(page: Path) -> tuple[str, str]:
    lines = page.read_text().splitlines()
    title = next(line[2:].strip() for line in lines if line.startswith("# "))
    start = next(i for i, line in enumerate(lines) if line.startswith("# ")) + 1
    para: list[str] = []
    for line in lines[start:]:
        if not line.strip():
            if para:
                break
            continue
        para.append(line.strip())
    return title, " ".join(para)


def _option(argv: list[str], name: str) -> list[str]:
    return [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == name]


def _flat(table: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for key, value in table.items():
        out.update(_flat(value, f"{prefix}{key}.") if isinstance(value, dict) else {f"{prefix}{key}": value})
    return out


def drift(meta: dict, conditions: set[str]) -> dict[str, object]:
    """The settings in which a folder's configuration (``experiment.json``, as its commit
    resolved its command's files) differs from what the same files resolve to today, each with
    its value then: what its command would run differently now. Swept settings are the cells'
    own; a tutor setting counts only where the folder ran the interactive condition."""
    files = [str(ROOT / c) for c in _option(shlex.split(meta["command"]), "--config")]  # the commands ran at ROOT
    swept = {key.rsplit(".", 1)[-1] for key in meta.get("sweep", {})}
    then: dict[str, object] = {}
    for scenario, resolved in meta["configuration"].items():
        now = _flat(json.loads(json.dumps(dataclasses.asdict(load_run_config(files, scenario=scenario)))))
        for key, value in _flat(resolved).items():
            section = key.partition(".")[0]
            if section in ("seed", "condition", "scenario") or key.rsplit(".", 1)[-1] in swept:
                continue
            if section == "tutor" and "interactive" not in conditions:
                continue
            if key in now and now[key] != value:
                then[key] = value
    return dict(sorted(then.items()))


def _folder_row(folder: Path) -> str:
    meta = json.loads((folder / "experiment.json").read_text())
    argv = shlex.split(meta["command"])
    first = int((_option(argv, "--first-seed") or ["0"])[0])
    seeds = int((_option(argv, "--seeds") or ["20"])[0])
    settings = [f"`{Path(c).name}`" for c in _option(argv, "--config")]
    settings += [f"`{k}` = {', '.join(json.dumps(v) for v in vs)}" for k, vs in meta.get("sweep", {}).items()]
    with open(folder / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    runs = len(rows)
    then = drift(meta, {row["condition"] for row in rows})
    if then:
        settings.append(
            "its commit's defaults, where " + ", ".join(f"`{k}` = {json.dumps(v)}" for k, v in then.items())
        )
    commit = (meta.get("commit") or meta.get("version") or "?")[:7]
    if meta.get("uncommitted_changes"):
        commit += " (with uncommitted changes)"
    command = meta["command"].replace("|", "\\|")
    rel = folder.relative_to(RESULTS).as_posix()
    return (
        f"| [{rel}]({rel}/summary.md) | `{command}` | {commit} | {'; '.join(settings) or 'the defaults'} "
        f"| {first}–{first + seeds - 1} | {runs} |"
    )


def page() -> str:
    lines = [HEAD]
    for question in QUESTIONS:
        title, answer = _title_and_answer(RESULTS / question / "index.md")
        lines += [f"## [{title}]({question}/index.md)", "", answer.strip("*").strip(), ""]
        folders = sorted(p.parent for p in (RESULTS / question).rglob("experiment.json"))
        if not folders:
            lines += [f"Its command writes no folder: it is on [the page]({question}/index.md).", ""]
        else:
            lines += ["| folder | command | commit | settings | seeds | runs |", "|---|---|---|---|---|---:|"]
            lines += [_folder_row(f) for f in folders]
            lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def unshown() -> list[Path]:
    """The plots under docs/results that no page shows (``--prune`` deletes them)."""
    shown: set[Path] = set()
    for md in (ROOT / "docs").rglob("*.md"):
        for target in re.findall(r"!\[[^\]]*\]\(([^)\s]+\.png)\)", md.read_text()):
            shown.add((md.parent / target).resolve())
    return sorted(p for p in RESULTS.rglob("*.png") if p.resolve() not in shown)


def main(argv: list[str]) -> int:
    if "--prune" in argv:
        for plot in unshown():
            plot.unlink()
            print(f"removed {plot.relative_to(ROOT)} (no page shows it)")
    OUT.write_text(page())
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
