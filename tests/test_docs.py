"""The Python examples of the README and of every documentation page run as written (each in a
fresh interpreter, in a scratch folder); the README stays a front page."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
TOP = [p for p in PAGES if p.parent == ROOT / "docs"]  # the site's pages beside its home
BLOCKS = [
    (page.relative_to(ROOT), code)
    for page in PAGES
    for code in re.findall(r"```python\n(.*?)```", page.read_text(), re.S)
]


def test_the_pages_have_their_examples():
    assert len(BLOCKS) >= 3


def test_the_readme_is_a_front_page():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.encode()) <= 25 * 1024
    assert "make up" in readme and "make test" in readme
    linked = set(re.findall(r"\]\(docs/([a-z-]+\.md)\)", readme))
    assert {p.name for p in TOP} - {"index.md"} <= linked  # one line per page (index.md: the site's home)
    assert "](docs/results/index.md)" in readme


def test_the_documentation_site_builds_strictly(tmp_path):
    """`make docs`: a broken link or a page missing from the navigation fails the build."""
    done = subprocess.run(
        [str(Path(sys.executable).parent / "mkdocs"), "build", "--strict", "-q", "-d", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "site" / "getting-started" / "index.html").exists()
    assert (tmp_path / "site" / "configuration" / "index.html").exists()


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_of_a_page_is_there(page):
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)  # links, not code
    targets = re.findall(r"\]\(([^)\s]+)\)", text)
    missing = [
        t for t in targets if not re.match(r"^(https?:|#|mailto:)", t) and not (page.parent / t.split("#")[0]).exists()
    ]
    assert missing == []


@pytest.mark.parametrize("code", [code for _, code in BLOCKS], ids=[f"{p}:{c.splitlines()[0][:30]}" for p, c in BLOCKS])
def test_an_example_runs(code, tmp_path):
    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg"},
    )
    assert done.returncode == 0, done.stderr[-2000:]


def _script(name: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "docs" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_api_page_is_what_its_generator_writes_from_the_docstrings():
    make_api = _script("make_api")
    assert (ROOT / "docs" / "api.md").read_text() == make_api.page(), "run: python docs/make_api.py"
    assert (ROOT / "docs" / "configuration.md").read_text() == make_api.configuration(), "run: python docs/make_api.py"


def test_every_public_name_of_the_library_has_its_own_docstring():
    assert _script("make_api").undocumented() == []


def test_the_results_index_is_what_its_generator_writes_from_the_folders():
    make_results = _script("make_results")
    assert (ROOT / "docs" / "results" / "index.md").read_text() == make_results.page(), (
        "run: python docs/make_results.py"
    )


def test_the_index_names_the_defaults_a_folder_ran_with_where_they_have_changed_since():
    make_results = _script("make_results")
    meta = json.loads((ROOT / "docs" / "results" / "paper" / "experiment.json").read_text())
    assert make_results.drift(meta, {"interactive", "intrinsic"}) == {}  # made under today's defaults
    meta["configuration"]["full"]["rewards"]["phi"] = 0.5
    meta["configuration"]["gripping"]["tutor"]["attention"] = 0.3
    assert make_results.drift(meta, {"interactive", "intrinsic"}) == {"rewards.phi": 0.5, "tutor.attention": 0.3}
    assert make_results.drift(meta, {"intrinsic"}) == {"rewards.phi": 0.5}  # no tutor in its runs
    meta["sweep"] = {"rewards.phi": [0.5, 0.9]}
    assert make_results.drift(meta, {"intrinsic"}) == {}  # a swept setting is the cells' own


def test_results_are_kept_by_question_each_folder_whole_each_plot_shown():
    results = ROOT / "docs" / "results"
    make_results = _script("make_results")
    questions = {p.name for p in results.iterdir() if p.is_dir()}
    assert questions == set(make_results.QUESTIONS)  # every question folder is in the index, in its order
    assert all((results / q / "index.md").exists() for q in questions)
    folders = [p.parent for p in results.rglob("experiment.json")]
    assert len(folders) >= 10
    for folder in folders:
        assert {"results.csv", "summary.md"} <= {p.name for p in folder.iterdir()}, folder
        meta = json.loads((folder / "experiment.json").read_text())
        assert meta["command"].endswith(f"--out {folder.relative_to(ROOT).as_posix()}"), folder  # its own command
    assert make_results.unshown() == [], "run: python docs/make_results.py --prune"


def test_docs_stay_small():
    size = sum(p.stat().st_size for p in (ROOT / "docs").rglob("*") if p.is_file() and "__pycache__" not in p.parts)
    assert size <= 5 * 1024 * 1024


def test_no_other_test_reads_a_file_under_docs():
    """Docs move freely: fixtures live in tests/data."""
    readers = [
        p.name
        for p in (ROOT / "tests").glob("*.py")
        if p.name != "test_docs.py" and re.search(r"""["']docs/|/ ["']docs["']""", p.read_text())
    ]
    assert readers == []
