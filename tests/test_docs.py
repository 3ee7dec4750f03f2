"""The Python examples of the README and of every documentation page run as written (each in a
fresh interpreter, in a scratch folder); the README stays a front page."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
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
    assert {p.name for p in PAGES[1:]} - {"index.md"} <= linked  # one line per page (index.md: the site's home)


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


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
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


def test_the_api_page_is_what_its_generator_writes_from_the_docstrings():
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_api", ROOT / "docs" / "make_api.py")
    assert spec is not None and spec.loader is not None
    make_api = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_api)
    assert (ROOT / "docs" / "api.md").read_text() == make_api.page(), "run: python docs/make_api.py"
    assert (ROOT / "docs" / "configuration.md").read_text() == make_api.configuration(), "run: python docs/make_api.py"
