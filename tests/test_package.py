"""The package installs as packages do: a wheel, installed outside the checkout, runs from any directory.

Builds the wheel from this checkout with the dev environment's setuptools (no download),
installs it without its dependencies into a fresh virtual environment in a temporary
directory, and lends that environment the dependencies of the dev environment through a
path entry (a path in a .pth file is added to sys.path, but the .pth files inside it, the
dev environment's editable install among them, are not run): what is imported as
``curiobot`` there can only be the wheel.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.integration


def build_wheel(tmp_path_factory: pytest.TempPathFactory, env: dict[str, str] | None = None) -> tuple[Path, str]:
    """A wheel built from a copy of the checkout's sources (symlinks kept, so the build
    leaves nothing in the checkout), and the build's log."""
    out = tmp_path_factory.mktemp("dist")
    src = tmp_path_factory.mktemp("src") / "curiobot"
    junk = shutil.ignore_patterns(".venv", ".git", "runs", "build", "out", "*.egg-info", "__pycache__", "*.so", "docs")
    shutil.copytree(ROOT, src, symlinks=True, ignore=junk)
    build = subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(out), str(src)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, **(env or {})},
    )
    assert build.returncode == 0, build.stderr[-3000:]
    log = build.stdout + build.stderr
    # setuptools prints its deprecations and package-discovery problems in !!-framed boxes
    assert "Deprecat" not in log and "\n!!" not in log and "!!\n" not in log, log[-3000:]
    (found,) = out.glob("curiobot-*.whl")
    return found, log


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_wheel(tmp_path_factory)[0]


def install(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh virtual environment with only ``wheel`` installed (see the module's docstring)."""
    env = tmp_path_factory.mktemp("venv") / "v"
    subprocess.run([sys.executable, "-m", "venv", str(env)], check=True, timeout=120)
    py = env / "bin" / "python"
    subprocess.run(
        [str(py), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index", str(wheel)], check=True, timeout=120
    )
    site = Path(
        subprocess.run(
            [str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    )
    (site / "dev-dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")
    return env


@pytest.fixture(scope="module")
def venv(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return install(wheel, tmp_path_factory)


def _run(venv: Path, cwd: Path, *cmd: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{venv / 'bin'}:{env.get('PATH', '')}"
    return subprocess.run(list(cmd), cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_the_wheel_holds_one_top_level_package_with_its_data_and_kernel(wheel: Path):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names}
    assert tops == {"curiobot", wheel.name.split("-")[0] + "-" + wheel.name.split("-")[1] + ".dist-info"}
    for data in ("deploy/curiobot.toml", "deploy/scenarios/reach_goal.toml", "deploy/worlds/two_rooms.toml"):
        assert f"curiobot/{data}" in names
    assert "curiobot/deploy/zenoh/local.json5" in names
    # the kernel is built against the stable ABI: one wheel for every CPython from 3.11 on
    assert "curiobot/services/world/_raykernel.abi3.so" in names
    assert wheel.name.endswith("-cp311-abi3-linux_x86_64.whl"), wheel.name
    assert "curiobot/shared/messages.py" in names and "curiobot/services/motivation/learner.py" in names
    assert "curiobot/py.typed" in names  # type checkers read the package's annotations


def test_the_installed_wheel_runs_from_another_directory(venv: Path, tmp_path: Path):
    where = _run(
        venv,
        tmp_path,
        "python",
        "-c",
        "import curiobot, curiobot.shared.config as c; print(curiobot.__file__, c.DEPLOY)",
    )
    assert where.returncode == 0, where.stderr
    module, deploy = where.stdout.split()
    assert module.startswith(str(venv)) and deploy.startswith(str(venv)), where.stdout
    assert not Path(module).resolve().is_relative_to(ROOT)

    run = _run(venv, tmp_path, "curiobot", "run", "--scenario", "reach_goal", "--json")
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout)
    assert summary["steps"] > 0 and "goal_reached" in summary

    same = _run(venv, tmp_path, "python", "-m", "curiobot", "run", "--scenario", "reach_goal", "--json")
    assert same.returncode == 0, same.stderr
    volatile = ("steps_per_second", "wall_seconds")
    assert {k: v for k, v in json.loads(same.stdout).items() if k not in volatile} == {
        k: v for k, v in summary.items() if k not in volatile
    }

    gym = _run(
        venv,
        tmp_path,
        "python",
        "-c",
        "import gymnasium, curiobot; env = gymnasium.make('curiobot/Pioneer-v0'); "
        "obs, info = env.reset(seed=0); print(obs.shape, type(env.unwrapped).__module__)",
    )
    assert gym.returncode == 0, gym.stderr
    assert gym.stdout.split() == ["(25,)", "curiobot.env"]


def test_a_file_of_ones_own_overrides_the_package_data(venv: Path, tmp_path: Path):
    (tmp_path / "mine.toml").write_text("[motivation]\nk = 0\n")
    bad = _run(venv, tmp_path, "curiobot", "run", "--config", "mine.toml", "--steps", "5")
    assert bad.returncode != 0 and "k" in bad.stderr and "Traceback" not in bad.stderr
    (tmp_path / "short.toml").write_text((ROOT / "deploy" / "scenarios" / "reach_goal.toml").read_text())
    ok = _run(venv, tmp_path, "curiobot", "run", "--scenario", "short.toml", "--steps", "20", "--json")
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["steps"] == 20


def test_without_a_compiler_the_wheel_builds_and_runs_the_same_with_numpy(
    venv: Path, tmp_path_factory: pytest.TempPathFactory, tmp_path: Path
):
    plain, log = build_wheel(tmp_path_factory, env={"CC": str(tmp_path / "no-compiler")})
    assert "C ray-casting kernel was not built" in log and "casts its rays with numpy" in log
    assert not any(n.endswith(".so") for n in zipfile.ZipFile(plain).namelist())
    fallback = install(plain, tmp_path_factory)
    args = ("curiobot", "run", "--scenario", "gripping", "--steps", "300", "--json")
    runs = [_run(env, tmp_path, *args) for env in (fallback, venv)]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr
    volatile = ("steps_per_second", "wall_seconds")
    numpy_run, kernel_run = ({k: v for k, v in json.loads(r.stdout).items() if k not in volatile} for r in runs)
    assert numpy_run == kernel_run


ABSENT = (
    "import sys\n"
    "EXTRAS = {'zenoh', 'supervisor', 'prompt_toolkit', 'rerun', 'rerun_bindings', 'matplotlib', 'distributed'}\n"
    "class Absent:\n"
    "    @staticmethod\n"
    "    def find_spec(name, path=None, target=None):\n"
    "        if name.split('.')[0] in EXTRAS:\n"
    "            raise ModuleNotFoundError(f'No module named {name!r}', name=name)\n"
    "sys.meta_path.insert(0, Absent)\n"
)
"""keeps the extras' modules out of an environment that is lent the dev environment's packages."""


@pytest.fixture(scope="module")
def base_venv(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel with its base dependencies only: the extras' packages are not importable."""
    env = install(wheel, tmp_path_factory)
    (site,) = (env / "lib").glob("python3*/site-packages")
    (site / "_absent_extras.py").write_text(ABSENT)
    (site / "zz-absent-extras.pth").write_text("import _absent_extras\n")
    return env


def test_the_base_install_runs_the_learner_the_loop_and_the_environment_and_names_a_missing_extra(
    base_venv: Path, tmp_path: Path
):
    absent = _run(base_venv, tmp_path, "python", "-c", "import zenoh")
    assert absent.returncode != 0 and "No module named 'zenoh'" in absent.stderr  # the extras really are out
    library = (
        "from curiobot.services.motivation.learner import Learner; import numpy as np; "
        "learner = Learner(4, 1); "
        "print(learner.observe(np.full(4, 0.5), np.full(1, 0.5)).region)"
    )
    gym = (
        "import gymnasium, curiobot; env = gymnasium.make('curiobot/Pioneer-v0'); env.reset(seed=0); "
        "print(env.step(env.action_space.sample())[0].shape)"
    )
    for code in (library, gym):
        done = _run(base_venv, tmp_path, "python", "-c", code)
        assert done.returncode == 0, done.stderr
    run = _run(base_venv, tmp_path, "curiobot", "run", "--scenario", "reach_goal", "--steps", "50", "--json")
    assert run.returncode == 0 and json.loads(run.stdout)["steps"] == 50, run.stderr
    experiment = ("curiobot", "experiment", "--scenarios", "reach_goal", "--conditions", "random", "--seeds", "1")
    swept = _run(base_venv, tmp_path, *experiment, "--out", "out", "--jobs", "1", "--quiet")
    assert swept.returncode == 0, swept.stderr
    assert (tmp_path / "out" / "results.csv").exists() and "no plots: matplotlib is not installed" in swept.stderr
    for command, extra in ((("up", "--steps", "10"), "set"), (("report", "x.rrd"), "viz")):
        refused = _run(base_venv, tmp_path, "curiobot", *command)
        assert refused.returncode == 2 and len(refused.stderr.strip().splitlines()) == 1, refused.stderr
        assert f"pip install 'curiobot[{extra}]'" in refused.stderr
