"""Heavy optional modules, imported on first use (the importlib ``LazyLoader`` recipe).

``curiobot`` imports the module of the command it runs (``curiobot.cli``), and a service's
process every service's through the registry, so a module-level ``import rerun`` would
cost every command (``run``, ``status``, a restarted service) ~0.3 s it does not need. ``lazy_import`` puts a module object in its place that loads
itself on first attribute access.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from types import ModuleType

from .config import ConfigError

EXTRAS: dict[str, tuple[str, str]] = {
    "zenoh": ("eclipse-zenoh", "set"),
    "supervisor": ("supervisor", "set"),
    "prompt_toolkit": ("prompt_toolkit", "set"),
    "rerun": ("rerun-sdk", "viz"),
    "matplotlib": ("matplotlib", "viz"),
    "distributed": ("distributed", "dask"),
    "stable_baselines3": ("stable-baselines3", "rl"),
    "torch": ("torch", "rl"),
}
"""the optional dependencies by import name: (distribution, the extra that installs it).
The base install is the learner, the in-process loop and the Gymnasium environment; the
process set (``curiobot[set]``), the recordings and plots (``curiobot[viz]``) and Dask
(``curiobot[dask]``) are extras, and ``curiobot[all]`` is all of them; PPO for ``bench
exploration`` is ``curiobot[rl]`` (torch), apart."""


class MissingExtra(ConfigError):
    """An optional dependency that is not installed; the message names the extra to install."""

    def __init__(self, name: str) -> None:
        dist, extra = EXTRAS.get(name, (name, "all"))
        super().__init__(f"this needs {dist}, which is not installed: pip install 'curiobot[{extra}]'")


def installed(name: str) -> bool:
    """Whether the top-level module ``name`` can be imported (finding it imports nothing)."""
    return name in sys.modules or _spec(name) is not None


def _spec(name: str) -> importlib.machinery.ModuleSpec | None:
    try:
        return importlib.util.find_spec(name)
    except ImportError:  # a finder that says no outright (an environment keeping the module out)
        return None


def require(*names: str) -> None:
    """``MissingExtra`` for the first of ``names`` that is not installed."""
    for name in names:
        if not installed(name):
            raise MissingExtra(name)


class _Missing(ModuleType):
    """Stands in for an optional module that is not installed: any use is a ``MissingExtra``."""

    def __getattr__(self, attr: str) -> object:
        if attr.startswith("__"):
            raise AttributeError(attr)
        raise MissingExtra(self.__name__)


def lazy_import(name: str) -> ModuleType:
    """The module ``name`` (a top-level package, so finding it imports nothing), loaded on
    first use; when it is not installed, a stand-in whose first use says which extra
    installs it (``MissingExtra``)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = _spec(name)
    if spec is None or spec.loader is None:
        return _Missing(name)
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    return module
