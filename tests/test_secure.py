"""Secured sets: logins, the router's access-control list, TLS, and the `curiobot secure` command.

Real router processes and real zenoh sessions on loopback: a login that is refused, a
service that may not put on another's key, a secured lock-step set that ends as the
in-process run, and the tools that find a secured set's credentials on their own.
"""

from __future__ import annotations

import json
import stat
import subprocess
import time
from pathlib import Path

import pytest

from curiobot.registry import SPECS, USERS, access_list
from curiobot.shared import codec
from curiobot.shared import messages as m
from curiobot.shared.bus import open_zenoh_bus
from curiobot.shared.config import ConfigError
from curiobot.shared.keys import BY_USER
from curiobot.shared.secure import read_credentials
from tests.conftest import CURIOBOT, ROOT, free_port, run_cli
from tests.procset import ProcessSet, fast_realtime_set, leftover_processes

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def secure_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("sec") / "secure"
    done = run_cli("secure", "init", "--dir", str(folder), "--address", "127.0.0.1")
    assert done.returncode == 0, done.stderr
    return folder


def start_secure_router(endpoint: str, folder: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [*CURIOBOT, "service", "router", "--listen", endpoint, "--secure", str(folder)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


@pytest.fixture(scope="module")
def router(secure_dir: Path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    proc = start_secure_router(endpoint, secure_dir)
    yield endpoint
    proc.terminate()
    proc.wait(timeout=10)


def test_init_writes_private_credentials_for_every_user_and_a_certificate(secure_dir: Path):
    users = read_credentials(secure_dir)
    assert list(users) == list(USERS) and len(set(users.values())) == len(users)
    assert all(len(p) >= 32 for p in users.values())
    for name in ("credentials.txt", "ca.key", "router.key"):
        assert stat.S_IMODE((secure_dir / name).stat().st_mode) == 0o600, name
    shown = run_cli("secure", "show", "--dir", str(secure_dir))
    assert "IP Address:127.0.0.1" in shown.stdout and "notAfter=" in shown.stdout
    assert not any(p in shown.stdout for p in users.values())
    again = run_cli("secure", "init", "--dir", str(secure_dir))
    assert again.returncode == 2 and "holds credentials already" in again.stderr


def test_rotate_changes_the_passwords_it_names_and_no_other(tmp_path: Path):
    folder = tmp_path / "s"
    assert run_cli("secure", "init", "--dir", str(folder)).returncode == 0
    before = read_credentials(folder)
    done = run_cli("secure", "rotate", "tutor", "--dir", str(folder))
    assert done.returncode == 0, done.stderr
    after = read_credentials(folder)
    assert after["tutor"] != before["tutor"]
    assert {u: p for u, p in after.items() if u != "tutor"} == {u: p for u, p in before.items() if u != "tutor"}
    bad = run_cli("secure", "rotate", "mallory", "--dir", str(folder))
    assert bad.returncode == 2 and "no user 'mallory'" in bad.stderr
    missing = run_cli("secure", "show", "--dir", str(tmp_path / "none"))
    assert missing.returncode == 2 and "curiobot secure init" in missing.stderr


def test_the_access_list_lets_each_service_put_on_its_own_keys_only():
    acl = access_list()
    assert acl["default_permission"] == "deny" and acl["enabled"] is True
    rules = {r["id"]: r for r in acl["rules"]}
    for spec in SPECS:
        if not spec.needs_bus:
            continue
        puts = rules.get(f"put-{spec.name}", {"key_exprs": []})["key_exprs"]
        own = [f"{k}/{spec.name}" if k in BY_USER else k for k in spec.publishes]
        assert puts == [f"curiobot/*/{k}" for k in own], spec.name
        assert rules[f"alive-{spec.name}"]["key_exprs"] == [f"curiobot/*/alive/{spec.name}"]
    assert "put-observer" not in rules
    # a person rewards under its own user only: never the scripted tutor's verdicts or rewards
    assert rules["put-person"]["key_exprs"] == ["curiobot/*/tutor/reward/person"]
    puts = [k for r in rules.values() if r["id"].startswith("put-") for k in r["key_exprs"]]
    assert puts.count("curiobot/*/tutor/seen") == 1 and "curiobot/*/tutor/reward" not in puts
    services = {s.name for s in SPECS}  # the scripted tutor logs in as its service; a person is no service
    assert m.TUTOR_USER in services and m.PERSON_USER in set(USERS) - services


def test_export_gives_another_host_only_the_users_it_runs(router: str, secure_dir: Path, tmp_path: Path):
    dest = tmp_path / "pat"
    done = run_cli("secure", "export", "person", "--dir", str(secure_dir), "--to", str(dest))
    assert done.returncode == 0, done.stderr
    assert read_credentials(dest) == {"person": read_credentials(secure_dir)["person"]}
    assert stat.S_IMODE(dest.stat().st_mode) == 0o700
    assert stat.S_IMODE((dest / "credentials.txt").stat().st_mode) == 0o600
    assert (dest / "ca.pem").exists() and not (dest / "ca.key").exists()
    open_zenoh_bus("p2dx", connect=[router], wait=15, secure=dest, user="person").close()
    with pytest.raises(ConfigError, match="no password for user 'tutor'"):
        open_zenoh_bus("p2dx", connect=[router], wait=15, secure=dest, user="tutor")
    again = run_cli("secure", "export", "person", "--dir", str(secure_dir), "--to", str(dest))
    assert again.returncode == 2 and "holds credentials already" in again.stderr
    unknown = run_cli("secure", "export", "mallory", "--dir", str(secure_dir), "--to", str(tmp_path / "m"))
    assert unknown.returncode == 2 and "no user 'mallory'" in unknown.stderr


def test_a_login_without_or_with_wrong_credentials_is_refused_in_one_line(router: str, tmp_path: Path):
    for secure, said in ((None, "without credentials"), (_wrong(tmp_path), "as user 'observer'")):
        start = time.monotonic()
        with pytest.raises(ConfigError) as err:
            open_zenoh_bus("p2dx", connect=[router], wait=20, secure=secure, user="observer")
        assert "refused this session" in str(err.value) and said in str(err.value)
        assert time.monotonic() - start < 10  # said at once, not after the 20 s a dead router gets
    # a dead router is still "cannot reach", not a refused login
    with pytest.raises(ConfigError) as err:
        open_zenoh_bus("p2dx", connect=[f"tcp/127.0.0.1:{free_port()}"], secure=None)
    assert "cannot reach zenoh" in str(err.value)
    cli = run_cli("topic", "list", "--connect", router)
    assert cli.returncode == 2 and "refused this session" in cli.stderr and "Traceback" not in cli.stderr


def _wrong(tmp_path: Path) -> Path:
    folder = tmp_path / "wrong"
    folder.mkdir()
    (folder / "credentials.txt").write_text("observer:not-the-password\n")
    return folder


def _collect(bus, cls) -> list:
    got: list = []
    bus.subscribe(cls, got.append)
    return got


def _pump(buses, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for b in buses:
            b.process(0.05)


def test_the_router_drops_what_a_user_may_not_put(router: str, secure_dir: Path):
    def login(user: str):
        return open_zenoh_bus("p2dx", connect=[router], wait=15, secure=secure_dir, user=user)

    observer, action, tutor, other, person = (login(u) for u in ("observer", "action", "tutor", "observer", "person"))
    try:
        rewards, motors = _collect(observer, m.TutorReward), _collect(observer, m.Motor)
        verdicts = _collect(observer, m.TutorSeen)
        _pump([observer], 0.5)  # the subscriptions reach the router
        action.publish(m.TutorReward(t=3, value=1.0, sender="action", id=1))  # not the action's key
        action.publish(m.Motor(t=3, translational=0.1, rotational=0.0))  # its own
        tutor.publish(m.TutorReward(t=4, value=-1.0, sender="scripted", id=2))  # the tutor's own
        tutor.publish(m.TutorSeen(t=4, sender="scripted", reward=2))  # its verdict
        tutor.publish(m.Motor(t=4, translational=0.5, rotational=0.0))  # not the tutor's
        # an observer puts nothing (another session: a session delivers its own puts to itself)
        other.publish(m.Motor(t=5, translational=0.5, rotational=0.0))
        # a person rewards under its own user, whatever it writes in the message ...
        person.publish(m.TutorReward(t=6, value=1.0, sender="scripted", id=7, user="tutor"))
        # ... and cannot put the scripted tutor's verdicts, nor rewards on its key
        person.publish(m.TutorSeen(t=6, sender="scripted", reward=7))
        forged = m.TutorReward(t=6, value=1.0, sender="scripted", id=8)
        person.user = "tutor"  # a session that claims the tutor's key chunk
        person.publish_raw(m.TutorReward, codec.encode(forged))
        _pump([observer], 1.5)
        # (sorted: two users' rewards travel on two keys, and zenoh keeps order within a key only)
        assert sorted((r.user, r.sender, r.t) for r in rewards) == [("person", "scripted", 6), ("tutor", "scripted", 4)]
        assert [(v.sender, v.t) for v in verdicts] == [("scripted", 4)]
        assert [mo.t for mo in motors] == [3]
    finally:
        for b in (observer, action, tutor, other, person):
            b.close()


def test_up_is_secured_by_default_and_a_persons_forgeries_change_nothing(tmp_path: Path):
    """A default ``up`` makes its credentials in the run directory; with the person's login
    (what a person at ``curiobot tutor`` has) every message that could change the run as
    another user's is dropped by the router: the scripted tutor's verdicts and rewards, a stop
    at the current step, motors, a far-future raw. A stranger gets no session at all."""
    args = ("--mode", "lockstep", "--steps", "300", "--seed", "2", "--scenario", "full", "--condition", "interactive")
    ps = ProcessSet(tmp_path, *args, "--tutor", "auto")
    secure = ps.run_dir / "credentials"
    try:
        ps.wait_step(40)
        with pytest.raises(ConfigError, match="refused this session"):
            open_zenoh_bus("p2dx", connect=[ps.endpoint], secure=None)
        person = open_zenoh_bus("p2dx", connect=[ps.endpoint], wait=15, secure=secure, user="person")
        try:
            for _ in range(3):
                now = ps.step()
                person.publish(m.Control(t=now, command="stop"))
                person.publish(m.Motor(t=now + 1, translational=0.5, rotational=1.0))
                person.publish(m.Raw(t=now + 10**6, sim_time=0.0, pose=(0.0,) * 3, goal=(0.0,) * 2))
                for t in range(now, now + 5):
                    person.publish(m.TutorSeen(t=t, sender="scripted", reward=0))
                person.user = "tutor"  # the scripted tutor's own key: the router drops the put
                for t in range(now, now + 5):
                    fake = m.TutorReward(t=t, value=-3.0, sender="scripted", id=t + 1, about=t)
                    person.publish_raw(m.TutorReward, codec.encode(fake))
                person.user = "person"
                time.sleep(0.3)
        finally:
            person.close()
        assert ps.wait(180) == 0, ps.output()
    finally:
        ps.kill()
    assert "access         secured" in ps.output()
    assert stat.S_IMODE(secure.stat().st_mode) == 0o700
    assert stat.S_IMODE((secure / "credentials.txt").stat().st_mode) == 0o600
    assert not (secure / "ca.key").exists()  # loopback only: no TLS, no certificates
    assert (ps.run_dir / "secure").read_text().strip() == str(secure)
    assert f"--secure {secure}" in (ps.run_dir / "supervisord.conf").read_text()
    inproc = json.loads(run_cli("run", *args[2:], "--json").stdout)
    world = json.loads((ps.run_dir / "world.json").read_text())
    assert world["t"] == 300 and [round(v, 6) for v in world["pose"]] == inproc["final_pose"]
    assert inproc["tutor_rewards"] > 0  # the tutor's rewards passed the ACL, and counted
    printed = dict(
        line.split(None, 1) for line in ps.output().splitlines() if line.startswith("  ") and len(line.split()) == 2
    )
    assert printed["tutor_rewards"] == str(inproc["tutor_rewards"])
    assert printed["collisions"] == str(inproc["collisions"])
    summary = json.loads(run_cli("report", str(ps.run_dir / "recording.rrd"), "--json").stdout)
    assert summary["steps"] == 300 and summary["collisions"] == inproc["collisions"]
    assert leftover_processes(str(ps.run_dir)) == []


def test_up_secure_makes_its_credentials_on_first_use_and_tools_find_them(tmp_path: Path):
    folder = tmp_path / "fresh"
    ps = fast_realtime_set(tmp_path, "--secure", str(folder))
    try:
        deadline = time.monotonic() + 60
        while True:
            status = run_cli("status", "--run-dir", str(ps.run_dir), "--json")
            if status.returncode == 0 and json.loads(status.stdout).get("missing") == []:
                break
            assert time.monotonic() < deadline, status.stderr + ps.output()
            time.sleep(0.5)
        assert read_credentials(folder) and "made the credentials" in ps.output()
        echo = run_cli("topic", "echo", "motor", "--count", "2", "--run-dir", str(ps.run_dir), timeout=60)
        assert echo.returncode == 0, echo.stderr
        assert len(echo.stdout.strip().splitlines()) == 2
        assert ps.wait(60) == 0, ps.output()
    finally:
        ps.kill()
    assert leftover_processes(str(ps.run_dir)) == []


def test_a_port_that_accepts_before_its_router_takes_sessions_is_not_a_refused_login(tmp_path: Path):
    """A starting router may accept TCP before it opens sessions: a service that waits must
    keep trying (a first version called that a refused login and the service gave up)."""
    import socket
    import threading

    from tests.conftest import start_router

    port = free_port()
    listener = socket.create_server(("127.0.0.1", port))
    stop = threading.Event()

    def accept_and_drop() -> None:  # a port that answers and then says nothing, for a second
        listener.settimeout(0.1)
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
                conn.close()
            except OSError:
                continue

    thread = threading.Thread(target=accept_and_drop, daemon=True)
    thread.start()

    def hand_over() -> None:
        time.sleep(1.0)
        stop.set()
        thread.join()
        listener.close()
        routers.append(start_router(f"tcp/127.0.0.1:{port}"))

    routers: list[subprocess.Popen] = []
    later = threading.Thread(target=hand_over)
    later.start()
    try:
        bus = open_zenoh_bus("p2dx", connect=[f"tcp/127.0.0.1:{port}"], wait=20)
        bus.close()
    finally:
        later.join()
        for r in routers:
            r.terminate()
            r.wait(timeout=10)
