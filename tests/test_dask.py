"""Sweeps beyond one machine: `curiobot experiment --scheduler` on a real Dask cluster on loopback.

A scheduler and two workers are started as the `dask` CLI starts them on other machines
(here bound to 127.0.0.1, no dashboard); the same matrix run locally and through the
cluster writes the same results.csv, byte for byte.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import free_port, run_cli

pytestmark = pytest.mark.integration
DASK = [str(Path(sys.executable).parent / "dask")]
MATRIX = ("--scenarios", "reach_goal,gripping", "--conditions", "intrinsic,random", "--seeds", "2", "--first-seed", "5")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory):
    where = tmp_path_factory.mktemp("dask")
    address = f"tcp://127.0.0.1:{free_port()}"
    common = {"cwd": where, "stdout": subprocess.DEVNULL, "stderr": subprocess.STDOUT}
    procs = [
        subprocess.Popen(
            [*DASK, "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1], "--no-dashboard"],
            **common,
        )
    ]
    for _ in range(2):
        procs.append(
            subprocess.Popen(
                [*DASK, "worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-dashboard"],
                **common,
            )
        )
    try:
        import distributed  # the test's own client: only to wait until both workers have joined

        deadline = time.monotonic() + 60
        with distributed.Client(address, timeout=30) as client:
            while len(client.scheduler_info()["workers"]) < 2:
                assert time.monotonic() < deadline, "the two Dask workers did not join within 60 s"
                time.sleep(0.2)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_a_matrix_on_the_cluster_writes_the_local_results_byte_for_byte(cluster, tmp_path):
    local = run_cli("experiment", *MATRIX, "--out", str(tmp_path / "local"), "--jobs", "2", timeout=600)
    assert local.returncode == 0, local.stderr
    remote = run_cli("experiment", *MATRIX, "--out", str(tmp_path / "dask"), "--scheduler", cluster, timeout=600)
    assert remote.returncode == 0, remote.stderr
    assert "8/8 runs" in remote.stderr  # the same progress bar
    a, b = (tmp_path / "local" / "results.csv").read_bytes(), (tmp_path / "dask" / "results.csv").read_bytes()
    assert a == b and len(a.splitlines()) == 9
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
