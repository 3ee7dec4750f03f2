"""Really several hosts: the set across two network namespaces joined by a veth pair.

The test makes two namespaces, "robot" (router, world, recorder) and "brain" (fusion,
motivation, rewards, action), with addresses that exist inside them only (10.231.x.1 and
.2 on the veth pair), and runs the secured multi-host profile: TLS to the router's
certificate, a login per service, the access-control list. A lock-step run across the
two ends as `curiobot run` with the same seed; a client without credentials and a
service publishing on the tutor's key are refused. Nothing listens outside the
namespaces. Needs root (CAP_NET_ADMIN), as network namespaces do.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from curiobot.services.recorder.node import finalise
from tests.conftest import ROOT, run_cli
from tests.procset import leftover_processes

pytestmark = pytest.mark.integration
PY = sys.executable
PORT = 7447  # a fresh namespace has every port free


def ip(*args: str) -> None:
    done = subprocess.run(["ip", *args], capture_output=True, text=True)
    assert done.returncode == 0, f"ip {' '.join(args)}: {done.stderr.strip()}"


@pytest.fixture
def hosts():
    """Two namespaces, "robot" and "brain", and their two addresses."""
    tag = f"{os.getpid() % 10000}"
    robot, brain = f"cb-robot-{tag}", f"cb-brain-{tag}"
    subnet = f"10.231.{os.getpid() % 250}"
    made = []
    try:
        for ns in (robot, brain):
            ip("netns", "add", ns)
            made.append(ns)
            ip("-n", ns, "link", "set", "lo", "up")
        ip("link", "add", f"cbr{tag}", "netns", robot, "type", "veth", "peer", "name", f"cbb{tag}", "netns", brain)
        ip("-n", robot, "addr", "add", f"{subnet}.1/24", "dev", f"cbr{tag}")
        ip("-n", brain, "addr", "add", f"{subnet}.2/24", "dev", f"cbb{tag}")
        ip("-n", robot, "link", "set", f"cbr{tag}", "up")
        ip("-n", brain, "link", "set", f"cbb{tag}", "up")
        yield {"robot": robot, "brain": brain, "router": f"{subnet}.1"}
    finally:
        for ns in made:
            subprocess.run(["ip", "netns", "pids", ns], capture_output=True)
            for pid in subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True).stdout.split():
                try:
                    os.kill(int(pid), 9)
                except ProcessLookupError:
                    pass
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def in_ns(ns: str, *cmd: str, log: Path | None = None) -> subprocess.Popen:
    out = open(log, "w") if log else subprocess.DEVNULL
    return subprocess.Popen(["ip", "netns", "exec", ns, *cmd], cwd=ROOT, stdout=out, stderr=subprocess.STDOUT)


def run_in_ns(ns: str, *cmd: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", "netns", "exec", ns, *cmd], cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def test_a_secured_set_across_two_hosts_runs_as_one_process_and_keeps_strangers_out(hosts, tmp_path: Path):
    secure, run_dir = tmp_path / "secure", tmp_path / "run"
    (run_dir / "logs").mkdir(parents=True)
    made = run_cli("secure", "init", "--dir", str(secure), "--address", hosts["router"])
    assert made.returncode == 0, made.stderr
    endpoint = f"tls/{hosts['router']}:{PORT}"
    router_conf = str(ROOT / "deploy" / "zenoh" / "secure_multi_host_router.json5")
    client_conf = str(ROOT / "deploy" / "zenoh" / "secure_multi_host.json5")
    run = ("--mode", "lockstep", "--steps", "200", "--seed", "4", "--scenario", "full", "--condition", "extrinsic")
    where = {"world": "robot", "recorder": "robot", "fusion": "brain", "motivation": "brain"}
    where |= {"rewards": "brain", "action": "brain"}
    procs = {
        "router": in_ns(
            hosts["robot"],
            PY,
            "-m",
            "curiobot",
            "service",
            "router",
            "--zenoh",
            router_conf,
            "--listen",
            endpoint,
            "--secure",
            str(secure),
            log=run_dir / "logs" / "router.log",
        )
    }
    for name, host in where.items():
        cmd = [PY, "-m", "curiobot", "service", name, "--zenoh", client_conf, "--connect", endpoint]
        cmd += ["--secure", str(secure), "--run-dir", str(run_dir), *run]
        if name == "world":
            cmd += [arg for other in where if other != "world" for arg in ("--wait-for", other)]
        procs[name] = in_ns(hosts[host], *cmd, log=run_dir / "logs" / f"{name}.log")
    try:
        assert procs["world"].wait(timeout=240) == 0, (run_dir / "logs" / "world.log").read_text()[-3000:]
        world = json.loads((run_dir / "world.json").read_text())
        inproc = json.loads(run_cli("run", *run[2:], "--json").stdout)
        assert world["t"] == 200 and [round(v, 6) for v in world["pose"]] == inproc["final_pose"]
        assert procs["recorder"].wait(timeout=60) == 0, (run_dir / "logs" / "recorder.log").read_text()[-3000:]
        rrd = finalise(run_dir)  # what `up` does with the recorder's segments at the end
        assert rrd is not None
        verify = subprocess.run([str(Path(PY).parent / "rerun"), "rrd", "verify", str(rrd)], capture_output=True)
        assert verify.returncode == 0
        report = json.loads(run_cli("report", str(rrd), "--json").stdout)
        assert report["steps"] == 200 and report["collisions"] == inproc["collisions"]

        # strangers: no credentials, or plain tcp to the TLS port, from the other host
        for url, extra in ((endpoint, ()), (f"tcp/{hosts['router']}:{PORT}", ("--secure", str(secure)))):
            stranger = run_in_ns(hosts["brain"], PY, "-m", "curiobot", "topic", "list", "--connect", url, *extra)
            assert stranger.returncode == 2 and "refused this session" in stranger.stderr, stranger.stderr
            assert "Traceback" not in stranger.stderr
        # a service with good credentials may not put on the tutor's key; the tutor may
        probe = [PY, "-m", "tests.netns_probe"]
        listener = subprocess.Popen(
            ["ip", "netns", "exec", hosts["robot"], *probe, "listen", endpoint, str(secure), "6"],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            text=True,
        )
        assert listener.stdout is not None and listener.stdout.readline().strip() == "listening"
        for user in ("action", "tutor"):
            put = run_in_ns(hosts["brain"], *probe, "put", endpoint, str(secure), user)
            assert put.returncode == 0, put.stderr
        out, _ = listener.communicate(timeout=30)
        seen = json.loads(out.strip().splitlines()[-1])
        assert [sender for sender, _ in seen] == ["tutor"] * 5
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.terminate()
        for p in procs.values():
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
    time.sleep(0.2)
    assert leftover_processes(str(run_dir)) == []
