"""Every way a set stops: Ctrl-C, SIGTERM, the end of a lock-step run, ``up`` killed, ``down``
of a detached set, and each of them when supervisord's socket appears late.

supervisord is made slow for real: a ``sitecustomize`` on PYTHONPATH sleeps before
``python -m supervisor.supervisord`` runs (and does nothing in any other process), so the
first polls of ``up`` come before the socket exists, as on a busy machine.
"""

from __future__ import annotations

import http.client
import json
import os
import signal
import subprocess
import sys
import time
import xmlrpc.client
from datetime import datetime
from pathlib import Path

import pytest
from supervisor.xmlrpc import SupervisorTransport

from curiobot.commands.supervisor import Supervisor, socket_for
from curiobot.services.world.snapshot import Checkpoint
from tests.conftest import CURIOBOT, ROOT, free_port, run_cli
from tests.procset import ProcessSet, leftover_processes, pids_mentioning
from tests.test_procset import rerun_verify

pytestmark = pytest.mark.integration

LATE = 3.0
"""seconds supervisord sleeps before it starts, in the tests of a late socket."""


def slow_supervisord(tmp: Path, delay: float = LATE) -> dict[str, str]:
    """The environment of an ``up`` whose supervisord starts ``delay`` s late."""
    site = tmp / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(
        f"import sys, time\nif sys.orig_argv[1:3] == ['-m', 'supervisor.supervisord']:\n    time.sleep({delay})\n"
    )
    return {"PYTHONPATH": os.pathsep.join(filter(None, [str(site), os.environ.get("PYTHONPATH")]))}


def gone_within(run_dir: Path, seconds: float) -> float:
    """Seconds until no process names the run directory (at most ``seconds`` + a little)."""
    start = time.monotonic()
    while leftover_processes(str(run_dir)) and time.monotonic() - start < seconds:
        time.sleep(0.05)
    return time.monotonic() - start


def test_the_link_answers_once_a_late_socket_appears_where_one_proxy_stays_wedged(tmp_path):
    conf = tmp_path / "supervisord.conf"
    conf.write_text(
        f"[unix_http_server]\nfile={socket_for(tmp_path)}\n\n"
        f"[supervisord]\nnodaemon=true\nsilent=true\nlogfile={tmp_path / 'sup.log'}\n"
        f"pidfile={tmp_path / 'sup.pid'}\n\n"
        "[rpcinterface:supervisor]\n"
        "supervisor.rpcinterface_factory = supervisor.rpcinterface:make_main_rpcinterface\n\n"
        f"[program:sleeper]\ncommand=sleep 60 {tmp_path}\nstartsecs=0\n"
    )
    link = Supervisor(tmp_path)
    assert link.processes() is None and not link.ready()
    # the old way: one proxy for the whole run, its first request before the socket exists
    proxy = xmlrpc.client.ServerProxy(
        "http://127.0.0.1", transport=SupervisorTransport(None, None, f"unix://{socket_for(tmp_path)}")
    )
    with pytest.raises(OSError):
        proxy.supervisor.getState()
    sup = subprocess.Popen([sys.executable, "-m", "supervisor.supervisord", "-c", str(conf)])
    try:
        deadline = time.monotonic() + 30
        while not link.ready():
            assert time.monotonic() < deadline, "supervisord never answered the link"
            time.sleep(0.1)
        assert link.processes()["sleeper"]["statename"] in ("STARTING", "RUNNING")
        with pytest.raises(http.client.CannotSendRequest):  # wedged for good, as `up` was
            proxy.supervisor.getState()
        link.stop([["sleeper"]])
        assert sup.wait(timeout=10) == 0
    finally:
        if sup.poll() is None:
            sup.kill()
    assert leftover_processes(str(tmp_path)) == []


def test_sigterm_while_supervisord_starts_late_stops_the_start_without_a_traceback(tmp_path):
    runs = tmp_path / "runs"
    ps = ProcessSet(tmp_path, "--mode", "realtime", env={**slow_supervisord(tmp_path), "CURIOBOT_RUNS": str(runs)})
    try:
        deadline = time.monotonic() + 60
        while not (ps.run_dir / "supervisord.conf").exists():
            assert time.monotonic() < deadline and ps.proc.poll() is None, ps.output()
            time.sleep(0.05)
        time.sleep(0.5)  # supervisord runs now, asleep, its socket not there yet
        assert not os.path.exists(socket_for(ps.run_dir))
        ps.proc.send_signal(signal.SIGTERM)
        ps.wait(30)
    finally:
        ps.kill()
    assert gone_within(ps.run_dir, 10) < 10, leftover_processes(str(ps.run_dir))
    assert "Traceback" not in ps.output(), ps.output()
    assert "stopping services (SIGTERM)" in ps.output()
    assert json.loads((ps.run_dir / "summary.json").read_text())["ended"] == "stopped"
    assert not (runs / "current").exists()  # `status`, `tutor`, `down` never meet a set that did not start


def test_ctrl_c_stops_a_set_whose_supervisord_came_late_within_3_seconds(tmp_path):
    ps = ProcessSet(tmp_path, "--mode", "realtime", env=slow_supervisord(tmp_path))
    try:
        ps.wait_step(5, timeout=90)
        ps.proc.send_signal(signal.SIGINT)
        elapsed = gone_within(ps.run_dir, 10)
        assert ps.wait(30) == 0, ps.output()
    finally:
        ps.kill()
    assert leftover_processes(str(ps.run_dir)) == []
    assert elapsed < 3.0, ps.output()
    assert "Traceback" not in ps.output()
    assert rerun_verify(ps.run_dir / "recording.rrd").returncode == 0


def test_a_lockstep_up_whose_supervisord_came_late_ends_by_itself(tmp_path):
    runs = tmp_path / "runs"
    env = {**slow_supervisord(tmp_path), "CURIOBOT_RUNS": str(runs)}
    ps = ProcessSet(tmp_path, "--mode", "lockstep", "--steps", "60", "--progress-every", "0.5", env=env)
    try:
        assert ps.wait(120) == 0, ps.output()
    finally:
        ps.kill()
    out = ps.output()
    assert "curiobot up: run complete" in out and "Traceback" not in out
    summary = json.loads((ps.run_dir / "summary.json").read_text())
    assert summary["ended"] == "complete" and summary["steps"] == 60 and summary["status"] == 0
    assert summary["recording"] == str(ps.run_dir / "recording.rrd")
    assert leftover_processes(str(ps.run_dir)) == []
    assert (runs / "current").resolve() == ps.run_dir.resolve()
    # supervisord's socket was late, and `up` said so in its log, not on the terminal
    assert "supervisor.getAllProcessInfo" not in out


def test_a_killed_up_takes_its_whole_set_with_it(tmp_path):
    ps = ProcessSet(tmp_path, "--mode", "realtime", "--view")
    try:
        ps.wait_step(5, timeout=90)
        view = json.loads((ps.run_dir / "view.json").read_text())
        port = view["grpc"].rsplit(":", 1)[1].split("/")[0]
        assert [c for c in leftover_processes("--serve-web") if port in c]  # the viewer runs
        os.kill(ps.proc.pid, signal.SIGKILL)
        ps.proc.wait()
        elapsed = gone_within(ps.run_dir, 10)
        viewers = [c for c in leftover_processes("--serve-web") if port in c]
    finally:
        for pid in pids_mentioning(str(ps.run_dir)):
            os.kill(pid, signal.SIGKILL)
    assert leftover_processes(str(ps.run_dir)) == [] and viewers == []
    assert elapsed < 10
    # the dead-man stopped it as `down` does: every service in its phase, the recording merged
    assert "the dead-man stops the set" in (ps.run_dir / "logs" / "deadman.log").read_text()
    assert rerun_verify(ps.run_dir / "recording.rrd").returncode == 0


@pytest.mark.parametrize(
    "pipeline",
    [
        "make --no-print-directory up UP='{up}' 2>&1 | tee {log}",
        "{curiobot} up {up} | cat > {log}",
    ],
    ids=["make-up-tee", "up-cat"],
)
def test_ctrl_c_to_the_whole_group_of_a_piped_up(tmp_path, pipeline):
    """A terminal's Ctrl-C reaches every process of the foreground group: make, up and tee (or
    cat). The reader dies first, so up's next line meets a closed pipe; up still stops every
    service within 3 s, leaves a merged, verified recording holding every step, and writes the
    summary it can no longer print into the run directory."""
    run_dir, port, log = tmp_path / "run", free_port(), tmp_path / "log"
    up = f"--scenario gripping --no-view --run-dir {run_dir} --port {port} --progress-every 0.5"
    command = pipeline.format(up=up, log=log, curiobot=" ".join(CURIOBOT))
    shell = subprocess.Popen(["bash", "-c", command], cwd=ROOT, stdout=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while (Checkpoint(run_dir / "world.json").load() or {"t": -1})["t"] < 8:
            assert shell.poll() is None and time.monotonic() < deadline, log.read_text() if log.exists() else ""
            time.sleep(0.1)
        os.killpg(shell.pid, signal.SIGINT)
        elapsed = gone_within(run_dir, 10)
        shell.wait(timeout=30)
    finally:
        if shell.poll() is None:
            os.killpg(shell.pid, signal.SIGKILL)
        for pid in pids_mentioning(str(run_dir)):
            os.kill(pid, signal.SIGKILL)
    assert leftover_processes(str(run_dir)) == []
    assert elapsed < 3.0
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["ended"] == "stopped" and summary["steps"] >= 8
    recording = run_dir / "recording.rrd"
    assert rerun_verify(recording).returncode == 0
    last = Checkpoint(run_dir / "world.json").load()["t"]
    report = json.loads(run_cli("report", str(recording), "--json").stdout)
    assert report["steps"] >= last - 1  # the world saves step t before it publishes it
    assert "Traceback" not in log.read_text()


def test_a_detached_set_outlives_its_terminal_and_down_stops_it(tmp_path):
    run_dir, port = tmp_path / "run", free_port()
    up = run_cli("up", "--detach", "--mode", "realtime", "--run-dir", str(run_dir), "--port", str(port), timeout=90)
    try:
        assert up.returncode == 0, up.stdout + up.stderr
        assert "curiobot up: detached" in up.stdout and "run directory" in up.stdout
        assert any("supervisord" in c for c in leftover_processes(str(run_dir)))
        deadline = time.monotonic() + 60
        while (Checkpoint(run_dir / "world.json").load() or {"t": -1})["t"] < 5:  # it steps, recorded
            assert time.monotonic() < deadline, (run_dir / "logs" / "up.out").read_text()
            time.sleep(0.1)
        assert any("curiobot up" in c for c in leftover_processes(str(run_dir)))  # its terminal is gone
        down = run_cli("down", "--run-dir", str(run_dir), timeout=90)
        assert down.returncode == 0 and "stopped" in down.stdout, down.stdout + down.stderr
    finally:
        for pid in pids_mentioning(str(run_dir)):
            os.kill(pid, signal.SIGKILL)
    assert leftover_processes(str(run_dir)) == []
    assert json.loads((run_dir / "summary.json").read_text())["ended"] == "stopped"
    assert rerun_verify(run_dir / "recording.rrd").returncode == 0
    assert "stopping services (SIGTERM)" in (run_dir / "logs" / "up.out").read_text()


def test_a_port_taken_while_the_router_is_down_stops_the_set_in_one_line(tmp_path):
    """Any local process may take the router's port in the moment after the router dies; the
    router then can never listen again. ``up`` notices within seconds, names who holds the
    port, and stops the set (before, it waited with a set that could not move). The race is
    won for certain here: supervisord is stopped while the router is killed and the port taken."""
    import socket

    from tests.procset import fast_realtime_set

    ps = fast_realtime_set(tmp_path)
    squatter = socket.socket()
    squatter.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # past the dead router's TIME_WAITs
    try:
        ps.wait_step(5)
        link = Supervisor(ps.run_dir)
        supervisord, router = int(link.call("getPID")), ps.pid_of("router")
        os.kill(supervisord, signal.SIGSTOP)
        try:
            os.kill(router, signal.SIGKILL)
            deadline = time.monotonic() + 5
            while True:
                try:
                    squatter.bind(("127.0.0.1", ps.port))
                    break
                except OSError:
                    assert time.monotonic() < deadline, "the dead router's port never came free"
                    time.sleep(0.01)
            squatter.listen()
        finally:
            os.kill(supervisord, signal.SIGCONT)
        taken = datetime.now()
        assert ps.wait(90) == 1, ps.output()  # before, a set that could not move, for ever
    finally:
        squatter.close()
        ps.kill()
    said = [line for line in ps.output().splitlines() if "is held by another process" in line]
    assert len(said) == 1 and f"pid {os.getpid()}" in said[0] and "the set stops" in said[0], ps.output()
    # noticed within HELD_FOR and a few polls (up's log has when; stopping the services with
    # no router left to close their sessions on takes longer, and is not what this measures)
    logged = [line for line in (ps.run_dir / "logs" / "up.log").read_text().splitlines() if "is held by" in line]
    noticed = datetime.strptime(logged[0][:23], "%Y-%m-%d %H:%M:%S,%f") - taken
    assert noticed.total_seconds() < 10, noticed
    assert json.loads((ps.run_dir / "summary.json").read_text())["ended"] == "port taken"
    assert leftover_processes(str(ps.run_dir)) == []
