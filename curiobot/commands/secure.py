"""``curiobot secure init | rotate | show``: the credentials and certificates of a secured set.

They live in a directory of their own (default ``./secure``; never commit it): see
``curiobot.shared.secure`` for what is in it and docs/security.md for the threat model.
"""

from __future__ import annotations

import argparse
import subprocess
from pathlib import Path

from curiobot.commands.procset import fleet_ids
from curiobot.registry import USERS, fleet_users
from curiobot.shared.config import ConfigError
from curiobot.shared.secure import (
    CA_CERT,
    CREDENTIALS,
    ROUTER_CERT,
    make_certificates,
    read_credentials,
    write_credentials,
)

DEFAULT_DIR = "secure"
LOCAL = ["127.0.0.1", "localhost"]


def secure_init(
    folder: Path,
    addresses: list[str],
    force: bool = False,
    certificates: bool = True,
    users: tuple[str, ...] = USERS,
) -> list[Path]:
    """Fresh passwords for every user (``users``: a fleet's, ``registry.fleet_users``), and
    (``certificates``) a CA and a router certificate for ``addresses`` (TLS, for a set across
    hosts)."""
    folder = Path(folder)
    if (folder / CREDENTIALS).exists() and not force:
        raise ConfigError(
            f"{folder} holds credentials already (`curiobot secure rotate` changes passwords, --force replaces all)"
        )
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        if force:
            for name in ("ca.pem", "ca.key"):
                (folder / name).unlink(missing_ok=True)
        made = [write_credentials(folder, users)]
        return made + (make_certificates(folder, addresses) if certificates else [])
    except OSError as exc:
        raise ConfigError(f"cannot write {exc.filename or folder}: {exc.strerror}") from None


def add_users(folder: Path, users: tuple[str, ...]) -> list[str]:
    """Give the users the credentials in ``folder`` lack a password of their own (a fleet's
    robot users, ``up --robots`` with ``--secure DIR``), keeping every password there; the
    users added."""
    have = read_credentials(folder)
    missing = [u for u in users if u not in have]
    if missing:
        try:
            write_credentials(folder, [*have, *missing], keep=have)
        except OSError as exc:
            raise ConfigError(f"cannot write {exc.filename or folder}: {exc.strerror}") from None
    return missing


def _export(folder: Path, users: dict[str, str], chosen: list[str], dest: Path) -> int:
    """Copy the lines of ``chosen`` (and the CA's certificate, never its key) into ``dest``:
    all a host needs whose sessions log in only as those users."""
    unknown = [u for u in chosen if u not in users]
    if unknown:
        raise ConfigError(f"no user {unknown[0]!r} in {folder / CREDENTIALS} (users: {', '.join(users)})")
    if (dest / CREDENTIALS).exists():
        raise ConfigError(f"{dest} holds credentials already (choose another --to)")
    try:
        dest.mkdir(parents=True, exist_ok=True, mode=0o700)
        write_credentials(dest, chosen, keep=users)
        if (folder / CA_CERT).exists():
            (dest / CA_CERT).write_bytes((folder / CA_CERT).read_bytes())
    except OSError as exc:
        raise ConfigError(f"cannot write {exc.filename or dest}: {exc.strerror}") from None
    print(
        f"wrote {dest / CREDENTIALS} ({', '.join(chosen)})"
        + (f" and {dest / CA_CERT}" if (dest / CA_CERT).exists() else "")
    )
    print(f"on that host: --secure {dest}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("secure", help="credentials and certificates of a secured set (init, rotate, show)")
    ssub = p.add_subparsers(dest="action", required=True, metavar="init|rotate|show|export")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--dir", default=DEFAULT_DIR, help=f"the secure directory (default ./{DEFAULT_DIR})")
    i = ssub.add_parser("init", parents=[common], help="passwords for every user, a CA, a router certificate")
    i.add_argument(
        "--address",
        action="append",
        default=None,
        metavar="ADDR",
        help="an address or name the router is reached at, for its TLS certificate (repeatable; "
        "default 127.0.0.1 and localhost)",
    )
    i.add_argument("--force", action="store_true", help="replace existing credentials, CA and certificate")
    i.add_argument(
        "--robots",
        default=None,
        metavar="N|IDS",
        help="the users of a fleet (`up --robots`): each robot's own user of each service, "
        "<robot>.<service>, which may put on that robot's keys alone (default: one robot's users)",
    )
    r = ssub.add_parser("rotate", parents=[common], help="new passwords (and a new router certificate)")
    r.add_argument("users", nargs="*", metavar="USER", help=f"whose password (default: all of {', '.join(USERS)})")
    r.add_argument(
        "--address",
        action="append",
        default=None,
        metavar="ADDR",
        help="also issue a new router certificate for these addresses (same CA)",
    )
    ssub.add_parser("show", parents=[common], help="the users and the router certificate (no secret)")
    e = ssub.add_parser(
        "export", parents=[common], help="a directory with only some users' lines (and the CA), for another host"
    )
    e.add_argument("users", nargs="+", metavar="USER", help="whose lines, e.g. person (a person tutor's host)")
    e.add_argument("--to", required=True, metavar="DEST", help="the new directory (0700; must not hold credentials)")
    p.set_defaults(func=cmd_secure)


def cmd_secure(args: argparse.Namespace) -> int:
    folder = Path(args.dir)
    if args.action == "init":
        robots = fleet_ids(args.robots) if args.robots is not None else []
        whose = fleet_users(robots) if robots else USERS
        made = secure_init(folder, args.address or LOCAL, force=args.force, users=whose)
        for path in made:
            print(f"wrote {path}")
        fleet = f" --robots {args.robots}" if robots else ""
        listed = ", ".join(whose) if len(whose) <= 12 else f"{', '.join(whose[:6])}, ... ({len(whose)} users)"
        print(f"users: {listed}; start a secured set with `curiobot up{fleet} --secure {folder}`")
        return 0
    users = read_credentials(folder)
    if args.action == "export":
        return _export(folder, users, args.users, Path(args.to))
    if args.action == "rotate":
        unknown = [u for u in args.users if u not in users]
        if unknown:
            raise ConfigError(f"no user {unknown[0]!r} in {folder / CREDENTIALS} (users: {', '.join(users)})")
        renew = set(args.users or users)
        write_credentials(folder, list(users), keep={u: p for u, p in users.items() if u not in renew})
        print(f"new passwords for {', '.join(sorted(renew))} in {folder / CREDENTIALS}")
        if args.address:
            for path in make_certificates(folder, args.address):
                print(f"wrote {path}")
        print("restart the router and the services (curiobot down; curiobot up --secure ...) to use them")
        return 0
    print(f"users: {', '.join(users)}")
    cert = folder / ROUTER_CERT
    if cert.exists():
        shown = subprocess.run(
            ["openssl", "x509", "-in", str(cert), "-noout", "-ext", "subjectAltName", "-enddate"],
            capture_output=True,
            text=True,
        )
        lines = [line.strip() for line in shown.stdout.splitlines() if line.strip()]
        print(f"router certificate ({cert}, signed by {folder / CA_CERT}): {'; '.join(lines[1:])}")
    return 0
