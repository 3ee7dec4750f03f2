"""Heavy optional modules, imported on first use (the importlib ``LazyLoader`` recipe).

``curiobot`` imports every command's module at start, so a module-level
``import rerun`` would cost every command (``run``, ``status``, a restarted service)
~0.3 s it does not need. ``lazy_import`` puts a module object in its place that loads
itself on first attribute access.
"""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType


def lazy_import(name: str) -> ModuleType:
    """The module ``name`` (a top-level package, so finding it imports nothing), loaded on first use."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        raise ImportError(f"no module named {name!r}")
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    return module
