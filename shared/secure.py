"""Secured deployments: who may connect (user/password), who may publish what (zenoh's
access control), and TLS across hosts.

A secure directory (``curiobot secure init``, never committed) holds:

- ``credentials.txt``: ``user:password`` lines, one user per service plus ``tutor`` and
  ``observer``. The router reads all of it as its dictionary; a client reads only its own
  line, so a host needs only the lines of the users it runs.
- ``ca.pem`` / ``ca.key``: a certificate authority of the deployment (the key signs router
  certificates; keep it off the robots), and ``router.pem`` / ``router.key``: the router's
  TLS certificate for the addresses it is reached at. Clients check the router against
  ``ca.pem`` on every ``tls/`` endpoint.

The access-control list is built from what each user may publish (the registry knows)
and is inserted into the router's session: default deny; every authenticated user may
subscribe, query and receive under ``curiobot/**``; each may put only on its own keys
and declare only its own liveliness token; only a service that answers queries may
declare a queryable and reply, on its own keys. In a fleet (``up --robots``) each robot's
services have users of their own, ``<robot>.<service>`` (``robot_user``), whose keys are
those of their robot alone: robot A's action cannot put on robot B's motor key.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import socket
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .config import ConfigError
from .keys import BY_USER

CREDENTIALS = "credentials.txt"
CA_CERT, CA_KEY, ROUTER_CERT, ROUTER_KEY = "ca.pem", "ca.key", "router.pem", "router.key"
ROOT = "curiobot"
"""every key of every robot is under ``curiobot/<robot>/``."""
OBSERVER = "observer"
"""the user of the tools that only look: ``up``'s progress, ``status``, ``topic``."""
ROBOT_USER = "."
"""what joins a robot id and a service in a fleet's user (``r1.action``): that user may put
only on the keys of its own robot (a plain ``action`` on every robot's)."""


def robot_user(robot: str, role: str) -> str:
    """The user a service of ``robot`` logs in as in a fleet (``up --robots``)."""
    return f"{robot}{ROBOT_USER}{role}"


def role_of(user: str) -> tuple[str, str]:
    """A user's robot and role: ``r1.action`` -> ("r1", "action"); ``action`` -> ("*", "action"),
    the role on every robot (service names hold no dot; a robot id may)."""
    robot, sep, role = user.rpartition(ROBOT_USER)
    return (robot, role) if sep and robot else ("*", user)


def login_of(folder: Path, robot: str, role: str) -> str:
    """Who a session of ``role`` for ``robot`` logs in as with the credentials in ``folder``:
    the robot's own user when they have one (a fleet's), else the role's."""
    users = read_credentials(folder)
    own = robot_user(robot, role)
    return own if own in users else role


def read_credentials(folder: Path) -> dict[str, str]:
    path = Path(folder) / CREDENTIALS
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file (create the credentials with `curiobot secure init`)") from None
    except OSError as exc:
        raise ConfigError(f"{path}: {exc.strerror}") from None
    users: dict[str, str] = {}
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        user, sep, password = line.partition(":")
        if not sep or not user or not password:
            raise ConfigError(f"{path}:{n}: expected user:password")
        users[user] = password
    return users


def password_of(folder: Path, user: str) -> str:
    users = read_credentials(folder)
    if user not in users:
        raise ConfigError(f"{Path(folder) / CREDENTIALS}: no password for user {user!r}")
    return users[user]


def _write_private(path: Path, text: str) -> None:
    """Write a secret readable by its owner only (created so, never chmod-ed after)."""
    tmp = path.with_name(path.name + ".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def write_credentials(folder: Path, users: Sequence[str], keep: Mapping[str, str] | None = None) -> Path:
    """A fresh password for every user (those in ``keep`` keep theirs)."""
    keep = keep or {}
    lines = ["# curiobot credentials: user:password (the router reads all, a client only its own line)"]
    lines += [f"{u}:{keep.get(u) or secrets.token_urlsafe(24)}" for u in users]
    path = Path(folder) / CREDENTIALS
    _write_private(path, "\n".join(lines) + "\n")
    return path


def make_certificates(folder: Path, addresses: Sequence[str], days: int = 825) -> list[Path]:
    """A CA (kept if there is one) and a router certificate for ``addresses`` (IPs or names),
    with the ``openssl`` command (present wherever TLS is)."""
    if shutil.which("openssl") is None:
        raise ConfigError("certificates need the openssl command (e.g. apt-get install openssl)")
    folder = Path(folder)
    ca, ca_key, cert, key = (folder / n for n in (CA_CERT, CA_KEY, ROUTER_CERT, ROUTER_KEY))
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes"]

    def openssl(*args: str) -> None:
        done = subprocess.run(["openssl", *args], capture_output=True, text=True)
        if done.returncode != 0:
            raise ConfigError(f"openssl {args[0]} failed: {done.stderr.strip().splitlines()[-1:]}")

    old = os.umask(0o077)  # the keys are created readable by their owner only
    try:
        lasting = ["-days", str(days)]
        if not (ca.exists() and ca_key.exists()):
            ca_subject = ["-subj", "/CN=curiobot deployment CA"]
            openssl("req", "-x509", *ec, "-keyout", str(ca_key), "-out", str(ca), *lasting, *ca_subject)
        csr = folder / "router.csr"
        openssl("req", *ec, "-keyout", str(key), "-out", str(csr), "-subj", "/CN=curiobot-router")
        names = [f"IP:{a}" if _is_ip(a) else f"DNS:{a}" for a in addresses]
        ext = folder / "router.ext"
        ext.write_text(
            f"subjectAltName={','.join(names)}\nbasicConstraints=CA:FALSE\n"
            "keyUsage=digitalSignature,keyEncipherment\nextendedKeyUsage=serverAuth\n"
        )
        signer = ["-CA", str(ca), "-CAkey", str(ca_key), "-CAcreateserial"]
        openssl("x509", "-req", "-in", str(csr), *signer, "-out", str(cert), *lasting, "-extfile", str(ext))
        csr.unlink()
        ext.unlink()
    finally:
        os.umask(old)
    return [ca, cert, key]


def _is_ip(text: str) -> bool:
    for family in (socket.AF_INET, socket.AF_INET6):
        try:
            socket.inet_pton(family, text)
            return True
        except OSError:
            continue
    return False


def _on(robot: str, suffix: str) -> str:
    """The key expression of a topic suffix for one robot id (``*``: every robot's)."""
    return f"{ROOT}/{robot}/{suffix}"


def _own(robot: str, suffix: str, role: str) -> str:
    """The key expression a user of ``role`` may put a topic on, for ``robot``: its role's own
    key under ``keys.BY_USER`` (so the key names who sent it)."""
    return _on(robot, f"{suffix}/{role}" if suffix in BY_USER else suffix)


def _allow(rule_id: str, flow: str, messages: list[str], keys: list[str]) -> dict[str, Any]:
    return {"id": rule_id, "permission": "allow", "flows": [flow], "messages": messages, "key_exprs": keys}


RECEIVE = ["put", "delete", "query", "reply", "declare_subscriber", "declare_queryable"]
RECEIVE += ["liveliness_token", "liveliness_query", "declare_liveliness_subscriber"]
"""what the router may pass on to any logged-in session (egress)."""
LOOK = ["declare_subscriber", "query", "liveliness_query", "declare_liveliness_subscriber"]
"""what any logged-in session may ask of the router (ingress): listen, query, watch tokens."""


def access_control(
    publishes: Mapping[str, Sequence[str]], answers: Mapping[str, Sequence[str]], users: Sequence[str] = ()
) -> dict[str, Any]:
    """The router's ACL: ``publishes[role]`` the key suffixes a role may put on, ``answers[role]``
    those it may answer queries on. A user named by its role alone may do so on every robot;
    a robot's own user (``r1.action``, ``role_of``) among ``users`` only on its robot's keys.
    ``users`` that hold no known role get no rule (the router's own, say)."""
    roles = set(publishes) | set(answers)
    fleet = {u for u in users if role_of(u)[0] != "*" and role_of(u)[1] in roles}
    everyone = sorted(roles | fleet)
    everything = [f"{ROOT}/**"]
    rules = [_allow("receive", "egress", RECEIVE, everything), _allow("look", "ingress", LOOK, everything)]
    subjects: list[dict[str, Any]] = [{"id": "anyone", "usernames": everyone}]
    policies: list[dict[str, Any]] = [{"id": "anyone", "rules": ["receive", "look"], "subjects": ["anyone"]}]
    for user in everyone:
        robot, role = role_of(user)
        mine = [_allow(f"alive-{user}", "ingress", ["liveliness_token"], [_on(robot, f"alive/{role}")])]
        if own := [_own(robot, k, role) for k in publishes.get(role, ())]:
            mine.append(_allow(f"put-{user}", "ingress", ["put"], own))
        if answered := [_on(robot, k) for k in answers.get(role, ())]:
            mine.append(_allow(f"answer-{user}", "ingress", ["declare_queryable", "reply"], answered))
        rules += mine
        subjects.append({"id": f"user-{user}", "usernames": [user]})
        policies.append({"id": f"user-{user}", "rules": [r["id"] for r in mine], "subjects": [f"user-{user}"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


def uses_tls(endpoints: Sequence[str] | None) -> bool:
    return any(e.startswith("tls/") for e in endpoints or ())


def secure_client(conf: Any, folder: Path, user: str, endpoints: Sequence[str] | None) -> None:
    """Log in as ``user``; over ``tls/`` check the router against the deployment's CA."""
    auth = {"user": user, "password": password_of(folder, user)}
    conf.insert_json5("transport/auth/usrpwd", json.dumps(auth))
    if uses_tls(endpoints):
        ca = Path(folder) / CA_CERT
        if not ca.exists():
            raise ConfigError(f"{ca}: no such file (a tls/ endpoint needs the deployment's CA: `curiobot secure init`)")
        conf.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(ca.resolve())))


def secure_router(conf: Any, folder: Path, acl: Mapping[str, Any], endpoints: Sequence[str] | None) -> None:
    """Check every login against the credentials, enforce ``acl``, serve TLS on ``tls/``."""
    folder = Path(folder).resolve()
    users = read_credentials(folder)  # a missing or malformed file fails here, in one line
    auth = {"user": "router", "password": users.get("router", secrets.token_urlsafe(24))}
    auth["dictionary_file"] = str(folder / CREDENTIALS)
    conf.insert_json5("transport/auth/usrpwd", json.dumps(auth))
    conf.insert_json5("access_control", json.dumps(acl))
    if uses_tls(endpoints):
        cert, key = folder / ROUTER_CERT, folder / ROUTER_KEY
        for path in (cert, key):
            if not path.exists():
                raise ConfigError(f"{path}: no such file (`curiobot secure init --address ADDR` makes it)")
        tls = {"listen_certificate": str(cert), "listen_private_key": str(key)}
        conf.insert_json5("transport/link/tls", json.dumps(tls))


def login_refused(endpoints: Sequence[str]) -> bool:
    """Something listens on an endpoint that would not open a session: a router that
    refused the login (a dead router refuses the TCP connection itself)."""
    for e in endpoints:
        proto, _, rest = e.partition("/")
        host, _, port = rest.split("#")[0].rpartition(":")
        if proto not in ("tcp", "tls") or not port.isdigit():
            continue
        try:
            with socket.create_connection((host.strip("[]"), int(port)), timeout=1.0):
                return True
        except OSError:
            continue
    return False
