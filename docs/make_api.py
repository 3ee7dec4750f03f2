"""Write docs/api.md, the library API, from the docstrings (``python docs/make_api.py``).

A test checks that the committed page is what this script writes, so the page cannot
drift from the code; the README's examples are run by another test.
"""

from __future__ import annotations

import importlib
import inspect
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "api.md"

API: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("curiobot.services.motivation.learner", "Learner", ("observe", "region_of", "regions", "save", "load")),
    ("curiobot.services.world.core", "WorldCore", ("reset", "step", "sense", "snapshot", "restore")),
    ("curiobot.runner", "run", ()),
    ("curiobot.env", "PioneerEnv", ("reset", "step", "render")),
    ("curiobot.curious", "CuriosityWrapper", ("reset", "step")),
    ("curiobot.curious", "IACAgent", ("act",)),
)
"""(module, object, its members): the library a researcher calls without the CLI."""


def _doc(obj: object) -> str:
    return inspect.cleandoc(inspect.getdoc(obj) or "(no docstring)")


def _signature(obj: object) -> str:
    try:
        return str(inspect.signature(obj))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return "(...)"


def page() -> str:
    lines = [
        "# curiobot's library API",
        "",
        "Generated from the docstrings by `python docs/make_api.py` (a test keeps it current).",
        'Examples that run: README "The motivation system as a library" and "The robot as a',
        'Gymnasium environment" (executed by tests/test_docs.py).',
        "",
    ]
    for module_name, name, members in API:
        module = importlib.import_module(module_name)
        obj = getattr(module, name)
        kind = "class" if inspect.isclass(obj) else "function"
        lines += [f"## `{module_name}.{name}`", "", f"{kind} `{name}{_signature(obj)}`", ""]
        lines += [_doc(obj), ""]
        if module.__doc__:
            lines += [f"From the module `{module_name}`:", "", _doc(module), ""]
        if inspect.isclass(obj) and obj.__init__.__doc__ and obj.__init__ is not object.__init__:
            lines += [_doc(obj.__init__), ""]
        for member in members:
            fn = getattr(obj, member)
            lines += [f"### `{name}.{member}{_signature(fn)}`", "", _doc(fn), ""]
    return "\n".join(lines).rstrip() + "\n"


def main() -> int:
    OUT.write_text(page())
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
