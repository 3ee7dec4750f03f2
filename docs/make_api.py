"""Write docs/api.md, the library API, and docs/configuration.md, every setting, from the
docstrings (``python docs/make_api.py``).

A test checks that the committed pages are what this script writes, so they cannot drift
from the code; the pages' examples are run by another test. A setting's docstring is the
string literal after its field in ``shared/config.py`` (read from the source: Python keeps
no attribute docstrings at run time).
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import sys
import typing
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "api.md"
CONFIG_OUT = ROOT / "docs" / "configuration.md"
SECTIONS = ("world", "motivation", "rewards", "action", "tutor")
"""the TOML sections of deploy/curiobot.toml, each a field of ``RunConfig``."""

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
        "Examples that run: [the library and the Gymnasium environment](library.md)",
        "(executed by tests/test_docs.py).",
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


def field_docs(cls: type) -> dict[str, str]:
    """The docstring under each field of a dataclass, from its source."""
    tree = ast.parse(inspect.cleandoc("\n" + inspect.getsource(cls)))
    body = next(n for n in tree.body if isinstance(n, ast.ClassDef)).body
    docs = {}
    for node, after in zip(body, body[1:]):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            if (
                isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)
            ):
                docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def _type(hint: object) -> str:
    text = str(hint).replace("typing.", "")
    return getattr(hint, "__name__", text) if isinstance(hint, type) else text


def _default(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        return repr(f.default).replace("|", "\\|")
    if f.default_factory is not dataclasses.MISSING:
        return repr(f.default_factory()).replace("|", "\\|")
    return "(required)"


def configuration() -> str:
    """Every setting of every section: its name, type, default and what it is."""
    from curiobot.shared.config import RunConfig

    lines = [
        "# Configuration",
        "",
        "Every setting of `deploy/curiobot.toml`, by section, generated from the docstrings of the",
        "configuration dataclasses in `shared/config.py` by `python docs/make_api.py` (a test keeps",
        "it current). An overlay (`--config FILE`) sets only what it changes; `--set SECTION.NAME=VALUE`",
        "sets one value on the command line. The loader refuses an unknown setting or a value of the",
        "wrong type with one line naming it.",
        "",
    ]
    hints = typing.get_type_hints(RunConfig)
    for section in SECTIONS:
        cls = hints[section]
        docs, types = field_docs(cls), typing.get_type_hints(cls)
        lines += [f"## `[{section}]`", "", inspect.cleandoc(cls.__doc__ or ""), ""]
        lines += ["| setting | type | default | what it is |", "|---|---|---|---|"]
        for f in dataclasses.fields(cls):
            what = docs.get(f.name, "").replace("|", "\\|")
            lines.append(f"| `{f.name}` | `{_type(types[f.name])}` | `{_default(f)}` | {what} |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def main() -> int:
    for out, text in ((OUT, page()), (CONFIG_OUT, configuration())):
        out.write_text(text)
        print(f"wrote {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
