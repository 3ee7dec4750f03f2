"""Sweeps beyond one machine: `curiobot experiment --scheduler` on a real Dask cluster on loopback.

A scheduler and two workers are started as the `dask` CLI starts them on other machines
(here bound to 127.0.0.1, no dashboard); the same matrix run locally and through the
cluster writes the same results.csv, byte for byte.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import ROOT, free_port, run_cli

pytestmark = pytest.mark.integration
DASK = [str(Path(sys.executable).parent / "dask")]
MATRIX = ("--scenarios", "reach_goal,gripping", "--conditions", "intrinsic,random", "--seeds", "1", "--first-seed", "5")


class Cluster:
    """A Dask scheduler on loopback and the workers started on it, as the `dask` CLI starts
    them on other machines (here in a directory of their own, so nothing is found relative
    to the client's), stopped at the end."""

    def __init__(self, where: Path) -> None:
        self.where, self.address = where, f"tcp://127.0.0.1:{free_port()}"
        self.procs: list[subprocess.Popen] = []
        port = self.address.rsplit(":", 1)[1]
        self._start([*DASK, "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"])

    def _start(self, command: list[str], env: dict[str, str] | None = None) -> subprocess.Popen:
        proc = subprocess.Popen(command, cwd=self.where, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, env=env)
        self.procs.append(proc)
        return proc

    def worker(self, port: int = 0, env: dict[str, str] | None = None) -> subprocess.Popen:
        """A worker of one thread and no nanny (a kill -9 ends it), listening on ``port``."""
        command = [*DASK, "worker", self.address, "--host", "127.0.0.1", "--nthreads", "1", "--no-dashboard"]
        return self._start([*command, "--no-nanny", "--worker-port", str(port or free_port())], env)

    def wait_for(self, workers: int, timeout: float = 60) -> None:
        import distributed  # the test's own client: only to wait until the workers have joined

        deadline = time.monotonic() + timeout
        with distributed.Client(self.address, timeout=30) as client:
            while len(client.scheduler_info()["workers"]) < workers:
                assert time.monotonic() < deadline, f"{workers} Dask workers did not join within {timeout} s"
                time.sleep(0.2)

    def stop(self) -> None:
        """The workers first, then the scheduler: a worker told to stop says goodbye to its
        scheduler, and one whose scheduler was stopping too waited 20 s for it to answer."""
        scheduler, *workers = self.procs
        for group in (workers, [scheduler]):
            for p in group:
                p.terminate()
            for p in group:
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory):
    c = Cluster(tmp_path_factory.mktemp("dask"))
    try:
        c.worker()
        c.worker()
        c.wait_for(2)
        yield c.address
    finally:
        c.stop()


def experiment(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """``curiobot experiment`` run from ``cwd``."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    command = [sys.executable, "-m", "curiobot", "experiment", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=cwd, env=env)


def test_a_matrix_on_the_cluster_writes_the_local_results_byte_for_byte(cluster, tmp_path):
    local = run_cli("experiment", *MATRIX, "--out", str(tmp_path / "local"), "--jobs", "2", timeout=600)
    assert local.returncode == 0, local.stderr
    remote = run_cli("experiment", *MATRIX, "--out", str(tmp_path / "dask"), "--scheduler", cluster, timeout=600)
    assert remote.returncode == 0, remote.stderr
    assert "4/4 runs" in remote.stderr  # the same progress bar
    a, b = (tmp_path / "local" / "results.csv").read_bytes(), (tmp_path / "dask" / "results.csv").read_bytes()
    assert a == b and len(a.splitlines()) == 5
    assert (tmp_path / "local" / "cells.json").read_text() == (tmp_path / "dask" / "cells.json").read_text()


def test_a_sweep_runs_on_the_cluster(cluster, tmp_path):
    args = ("--scenarios", "reach_goal", "--conditions", "intrinsic", "--seeds", "2", "--set", "motivation.k=3,5")
    local = run_cli("experiment", *args, "--out", str(tmp_path / "l"), "--quiet", "--jobs", "1", timeout=600)
    remote = run_cli("experiment", *args, "--out", str(tmp_path / "d"), "--quiet", "--scheduler", cluster, timeout=600)
    assert local.returncode == 0 and remote.returncode == 0, remote.stderr
    assert (tmp_path / "l" / "results.csv").read_bytes() == (tmp_path / "d" / "results.csv").read_bytes()


def test_an_unreachable_scheduler_is_a_one_line_error(tmp_path):
    out = run_cli(
        "experiment", "--seeds", "1", "--quiet", "--scheduler", f"tcp://127.0.0.1:{free_port()}", "--out", str(tmp_path)
    )
    assert out.returncode == 2 and "cannot reach the Dask scheduler" in out.stderr
    assert "Traceback" not in out.stderr and not (tmp_path / "results.csv").exists()


def test_a_relative_config_means_the_clients_file_and_the_cluster_runs_what_the_client_resolved(cluster, tmp_path):
    """The workers run from another directory, where ``my.toml`` is not: the client resolves
    every run's configuration and sends it whole."""
    (tmp_path / "my.toml").write_text("[motivation]\nk = 5\n")
    args = ("--scenarios", "reach_goal", "--conditions", "intrinsic", "--seeds", "2", "--quiet", "--config", "my.toml")
    local = experiment(*args, "--out", "local", "--jobs", "1", cwd=tmp_path)
    remote = experiment(*args, "--out", "dask", "--scheduler", cluster, cwd=tmp_path)
    assert local.returncode == 0 and remote.returncode == 0, remote.stderr
    assert (tmp_path / "local" / "results.csv").read_bytes() == (tmp_path / "dask" / "results.csv").read_bytes()
    default = experiment(*args[:-2], "--out", "default", "--jobs", "1", cwd=tmp_path)
    assert default.returncode == 0, default.stderr
    assert (tmp_path / "default" / "results.csv").read_bytes() != (tmp_path / "local" / "results.csv").read_bytes()
    made = json.loads((tmp_path / "dask" / "experiment.json").read_text())
    assert made["configuration"]["reach_goal"]["motivation"]["k"] == 5
    assert made["arguments"]["config"] == [str(tmp_path / "my.toml")]


def errors(stderr: str) -> list[str]:
    """The lines that are not the few-seeds warning."""
    return [line for line in stderr.strip().splitlines() if "warning:" not in line]


def _edited_copy(where: Path) -> Path:
    """The package as a worker may have it installed: the same version, other defaults (k = 7)."""
    copy = where / "site"
    for part in ("curiobot", "services", "shared", "deploy"):
        shutil.copytree(ROOT / part, copy / part, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
    toml = copy / "deploy" / "curiobot.toml"
    text = toml.read_text()
    assert "\nk = 3\n" in text
    toml.write_text(text.replace("\nk = 3\n", "\nk = 7\n"))
    return copy


def test_a_worker_with_other_installed_defaults_is_refused_by_name(tmp_path):
    c = Cluster(tmp_path)
    try:
        good, bad = free_port(), free_port()
        c.worker(good)
        c.worker(bad, env={**os.environ, "PYTHONPATH": str(_edited_copy(tmp_path))})
        c.wait_for(2)
        out = experiment(
            "--scenarios",
            "reach_goal",
            "--conditions",
            "intrinsic",
            "--seeds",
            "2",
            "--quiet",
            "--out",
            str(tmp_path / "out"),
            "--scheduler",
            c.address,
        )
    finally:
        c.stop()
    assert out.returncode == 2 and len(errors(out.stderr)) == 1, out.stderr
    assert f"127.0.0.1:{bad}" in out.stderr and f"127.0.0.1:{good}" not in out.stderr
    assert "other code" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "out" / "results.csv").exists()


def test_a_cluster_without_workers_is_a_one_line_error_after_the_timeout(tmp_path):
    c = Cluster(tmp_path)
    try:
        out = experiment(
            "--seeds", "1", "--quiet", "--out", str(tmp_path / "out"), "--scheduler", c.address, "--worker-timeout", "3"
        )
    finally:
        c.stop()
    assert out.returncode == 2 and "no Dask worker joined" in out.stderr and "within 3 s" in out.stderr
    assert len(errors(out.stderr)) == 1 and "Traceback" not in out.stderr


def test_a_cluster_that_loses_every_worker_keeps_what_finished_and_resume_runs_the_rest(tmp_path):
    """A kill -9 of the only worker once two runs are in: the experiment stops within the
    timeout, naming what it kept; a new worker and ``--resume`` run the rest, and the
    results are the local run's, byte for byte."""
    args = ("--scenarios", "gripping", "--conditions", "intrinsic,random", "--seeds", "2", "--quiet")
    local = experiment(*args, "--out", str(tmp_path / "local"), "--jobs", "2")
    assert local.returncode == 0, local.stderr
    c = Cluster(tmp_path)
    out = tmp_path / "dask"
    try:
        worker = c.worker()
        c.wait_for(1)
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        command = [sys.executable, "-m", "curiobot", "experiment", *args, "--out", str(out)]
        command += ["--scheduler", c.address, "--worker-timeout", "4"]
        client = subprocess.Popen(command, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while not (out / "runs.jsonl").exists() or len((out / "runs.jsonl").read_text().splitlines()) < 2:
            assert time.monotonic() < deadline and client.poll() is None, "no two runs finished"
            time.sleep(0.05)
        worker.send_signal(signal.SIGKILL)
        _, err = client.communicate(timeout=60)
        assert client.returncode == 2 and len(errors(err)) == 1, err
        assert "every Dask worker" in err and f"--resume {out}" in err and "Traceback" not in err
        kept = len((out / "runs.jsonl").read_text().splitlines())
        assert 2 <= kept < 4 and not (out / "results.csv").exists()
        c.worker()
        c.wait_for(1)
        again = experiment("--resume", str(out), "--scheduler", c.address, "--quiet")
    finally:
        c.stop()
    assert again.returncode == 0, again.stderr
    assert f"{kept} runs done, {4 - kept} to go" in again.stderr
    assert (out / "results.csv").read_bytes() == (tmp_path / "local" / "results.csv").read_bytes()
    assert len((out / "runs.jsonl").read_text().splitlines()) == 4
