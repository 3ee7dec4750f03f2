"""Where the shipped configuration lives and how a name of it is found: ``deploy/`` and its
files by name, or a file of one's own by path; and the one-line error every loader raises.
Below both the configuration (``config``) and the worlds (``worlds``), which read files this
way."""

from __future__ import annotations

import importlib.resources
from pathlib import Path

DEPLOY = Path(str(importlib.resources.files("curiobot") / "deploy"))
"""the shipped configuration: ``deploy/`` of the checkout, package data of an installed
wheel (pip installs a wheel unzipped, so the resource is a directory)."""


class ConfigError(ValueError):
    """A configuration file or flag is invalid; the message is one line for the user."""


def is_path(name: str) -> bool:
    """A scenario or world given as a file of one's own rather than a name in deploy/."""
    return name.endswith(".toml") or "/" in name


def deploy_file(name: str, folder: str) -> Path:
    """``deploy/<folder>/<name>.toml``, or a file of one's own when ``name`` is a path; a
    one-line ConfigError when there is no such file or name."""
    what = folder.rstrip("s")
    if is_path(name):
        path = Path(name).expanduser().resolve()
        if not path.is_file():
            raise ConfigError(f"{what} file {name}: no such file")
        return path
    path = DEPLOY / folder / f"{name}.toml"
    if not path.exists():
        known = ", ".join(sorted(p.stem for p in (DEPLOY / folder).glob("*.toml")))
        raise ConfigError(f"unknown {what} {name!r} (choose from {known}, or a .toml file)")
    return path
