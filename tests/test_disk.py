"""A read-only or full run directory: one line naming the file, nothing torn, nothing lost.

The test mounts small tmpfs file systems of its own (needs root, like the namespace
test): one read-only, one of 256 KiB that a lock-step set fills within a few dozen steps.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from curiobot.services.world.snapshot import Checkpoint
from curiobot.shared.journal import Journal
from tests.conftest import run_cli
from tests.procset import ProcessSet, leftover_processes

pytestmark = pytest.mark.integration


def mount(where: Path, options: str) -> None:
    where.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True, text=True)
    assert done.returncode == 0, f"mount tmpfs at {where}: {done.stderr.strip()}"


@pytest.fixture
def disks(tmp_path: Path):
    ro, full = tmp_path / "ro", tmp_path / "full"
    mount(ro, "ro,size=1m")
    mount(full, "size=256k")
    try:
        yield ro, full
    finally:
        for where in (ro, full):
            subprocess.run(["umount", "-l", str(where)], capture_output=True)


def one_line_error(done: subprocess.CompletedProcess, *said: str) -> None:
    assert done.returncode != 0
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    for part in said:
        assert part in lines[0], lines[0]


def test_commands_refuse_a_read_only_directory_in_one_line(disks, tmp_path: Path):
    ro, _ = disks
    one_line_error(
        run_cli("up", "--run-dir", str(ro / "run"), "--mode", "lockstep", "--steps", "5"),
        f"{ro / 'run'}",
        "Read-only file system",
    )
    one_line_error(
        run_cli(
            "experiment",
            "--seeds",
            "1",
            "--scenarios",
            "reach_goal",
            "--conditions",
            "random",
            "--quiet",
            "--out",
            str(ro / "exp"),
        ),
        "Read-only file system",
    )
    one_line_error(run_cli("secure", "init", "--dir", str(ro / "sec")), "Read-only file system")


def test_a_full_disk_stops_the_set_with_the_file_named_and_keeps_what_was_written(disks, tmp_path: Path):
    _, full = disks
    run = full / "run"
    ps = ProcessSet(tmp_path, "--mode", "lockstep", "--steps", "3000", "--condition", "extrinsic", run_dir=run)
    try:
        assert ps.wait(120) == 1, ps.output()
    finally:
        ps.kill()
    out = ps.output()
    said = [line for line in out.splitlines() if line.startswith("curiobot up: error:")]
    assert said and "cannot write" in said[0] and str(run) in said[0] and "No space left" in said[0], out
    assert "segments are kept" in out or (run / "recording.rrd").exists()
    logs = list((run / "logs").glob("*.log"))
    assert logs and not [p.name for p in logs if "Traceback" in p.read_text(errors="replace")]
    # what was written is whole: every journal ends on a complete record, the world's
    # checkpoint holds a step, and the recording's segment is there
    for path in (run / "journal").glob("*.bin"):
        size = path.stat().st_size
        journal = Journal(path)
        assert journal._good == size, path.name  # nothing torn to cut off
        journal.close()
    snap = Checkpoint(run / "world.json").load()
    assert snap is not None and snap["t"] > 0
    parts = list((run).glob("recording*.rrd"))
    assert parts and all(p.stat().st_size > 0 for p in parts)
    assert not list((run).glob("*.tmp*"))  # no half-written temporary file left
    assert leftover_processes(str(run)) == []
