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
import tomllib
import typing
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "api.md"
CONFIG_OUT = ROOT / "docs" / "configuration.md"
SECTIONS = ("world", "motivation", "rewards", "action", "tutor")
"""the TOML sections of deploy/curiobot.toml, each a field of ``RunConfig``."""

API: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("curiobot.services.motivation.learner", ("Learner", "Observation", "LearnerFileError")),
    ("curiobot.shared.messages", ("RegionInfo", "Split", "Raw", "Fiducial", "Blob")),
    ("curiobot.shared.config", ("MotivationConfig", "RunConfig", "Scenario", "ConfigError")),
    ("curiobot.shared.loading", ("load_run_config", "configured")),
    ("curiobot.services.world.core", ("WorldCore",)),
    ("curiobot.runner", ("run", "RunResult", "Tally")),
    ("curiobot.env", ("PioneerEnv", "make", "register", "draw", "command_of", "gripper_of")),
    ("curiobot.curious", ("CuriosityWrapper", "IACAgent")),
)
"""(module, its objects): the library a researcher calls without the CLI. A class shows its
own docstring, its fields (a dataclass) and every public method and property it defines
itself: what it inherits (Gymnasium's ``Env``, for one) is left out."""


def _doc(obj: object) -> str:
    """The object's own docstring (``inspect.getdoc`` would fall back on a base class's)."""
    doc = obj.__doc__ if not isinstance(obj, property) else obj.fget.__doc__ if obj.fget else None
    return inspect.cleandoc(doc) if doc else ""


def _signature(obj: object) -> str:
    try:
        return str(inspect.signature(obj))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return "(...)"


def _members(cls: type) -> list[tuple[str, object]]:
    """The public methods and properties ``cls`` defines itself, in the order it defines them."""
    fields = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    out = []
    for name, member in vars(cls).items():
        if name.startswith("_") or name in fields:
            continue
        # a classmethod bound to its class shows its signature without ``cls``
        fn = getattr(cls, name) if isinstance(member, classmethod) else member
        fn = fn.__func__ if isinstance(fn, staticmethod) else fn
        if isinstance(fn, property) or inspect.isfunction(fn) or inspect.ismethod(fn):
            out.append((name, fn))
    return out


def _fields(cls: type) -> list[str]:
    docs, types = field_docs(cls), typing.get_type_hints(cls)
    lines = ["| field | type | default | what it is |", "|---|---|---|---|"]
    for f in dataclasses.fields(cls):
        what = docs.get(f.name, "").replace("|", "\\|")
        lines.append(f"| `{f.name}` | `{_type(types[f.name])}` | `{_default(f)}` | {what} |")
    return lines


def _objects() -> list[tuple[str, str, object]]:
    return [(m, name, getattr(importlib.import_module(m), name)) for m, names in API for name in names]


def undocumented() -> list[str]:
    """Every object, method, property and field of the API without a docstring of its own."""
    missing = []
    for module_name, name, obj in _objects():
        if not _doc(obj):
            missing.append(f"{module_name}.{name}")
        if inspect.isclass(obj):
            missing += [f"{module_name}.{name}.{m}" for m, fn in _members(obj) if not _doc(fn)]
            if dataclasses.is_dataclass(obj):
                docs = field_docs(obj)
                missing += [f"{module_name}.{name}:{f.name}" for f in dataclasses.fields(obj) if f.name not in docs]
    return missing


def page() -> str:
    lines = [
        "# curiobot's library API",
        "",
        "Generated from the docstrings by `python docs/make_api.py` (a test keeps it current, and",
        "fails when a public class, function, method, property or field below has no docstring).",
        "Examples that run: [the library and the Gymnasium environment](library.md)",
        "(executed by tests/test_docs.py); every setting: [Configuration](configuration.md).",
        "",
    ]
    seen_modules: set[str] = set()
    for module_name, name, obj in _objects():
        module = importlib.import_module(module_name)
        if module_name not in seen_modules:
            seen_modules.add(module_name)
            lines += [f"## `{module_name}`", ""]
            if module.__doc__:
                lines += [_doc(module), ""]
        if inspect.isclass(obj):
            kind = (
                "exception" if issubclass(obj, Exception) else "dataclass" if dataclasses.is_dataclass(obj) else "class"
            )
        else:
            kind = "function"
        lines += [f"### `{name}`", "", f"{kind} `{name}{_signature(obj)}`", "", _doc(obj), ""]
        if inspect.isclass(obj):
            init = vars(obj).get("__init__")
            if init is not None and _doc(init):
                lines += [_doc(init), ""]
            if dataclasses.is_dataclass(obj):
                lines += [*_fields(obj), ""]
            for member, fn in _members(obj):
                sig = "" if isinstance(fn, property) else _signature(fn)
                label = " (property)" if isinstance(fn, property) else ""
                lines += [f"#### `{name}.{member}{sig}`{label}", "", _doc(fn), ""]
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


def _allowed(f: dataclasses.Field, hint: object) -> str:
    """What the loader accepts for a setting (``shared.config.allowed``; a bool either value)."""
    from curiobot.shared.config import allowed

    if hint is bool:
        return "true or false"
    return (allowed(f, hint) or ("any finite number" if hint is float else "any")).replace("|", "\\|")


def configuration() -> str:
    """Every setting of every section: its name, type, default and what it is."""
    from curiobot.shared.config import RunConfig
    from curiobot.shared.loading import MOVED

    lines = [
        "# Configuration",
        "",
        "Every setting of `deploy/curiobot.toml`, by section, with its default as that file gives it",
        "(a scenario file may override `[motivation]`), generated from the docstrings of the",
        "configuration dataclasses in `shared/config.py` by `python docs/make_api.py` (a test keeps",
        "it current). An overlay (`--config FILE`) sets only what it changes; `--set SECTION.NAME=VALUE`",
        "sets one value on the command line. The loader refuses an unknown setting, a value of the",
        "wrong type or one outside what the setting allows with one line naming the setting, the",
        "value and what it allows (`[world] dt = 1e+308: must lie in (0, 1]`); it refuses a scenario",
        "whose start the world cannot hold (the robot or the object off the floor, in a wall or an",
        "obstacle, or the two overlapping) the same way.",
        "",
    ]
    hints = typing.get_type_hints(RunConfig)
    deployed = tomllib.loads((ROOT / "deploy" / "curiobot.toml").read_text())
    for section in SECTIONS:
        cls = hints[section]
        given = deployed.get(section, {})
        lines += [f"## `[{section}]`", "", inspect.cleandoc(cls.__doc__ or ""), ""]
        lines += _settings_table(cls, given)
        for name, hint in typing.get_type_hints(cls).items():
            tables = _tables(hint)
            if not tables:
                continue
            lines += [f"### `[{section}.{name}]`", ""]
            if len(tables) > 1:
                kinds = ", ".join(f"`{t().kind}`" for t in tables)
                lines += [
                    f'One table per kind ({kinds}; the first is the default). `{name} = "KIND"` in',
                    f'`[{section}]` is short for `kind = "KIND"` here, with that kind\'s defaults. A',
                    "file that names another kind than the one below it replaces the table.",
                    "",
                ]
            for table in tables:
                if len(tables) > 1:
                    lines += [f'#### `kind = "{table().kind}"`', ""]
                lines += [inspect.cleandoc(table.__doc__ or ""), ""]
                deployed_table = given.get(name) if isinstance(given.get(name), dict) else {}
                ours = deployed_table.get("kind", getattr(table(), "kind", None)) == getattr(table(), "kind", None)
                lines += _settings_table(table, deployed_table if ours else {})
    lines += [
        "## Settings of the old flat form",
        "",
        "Configuration and learner files from before the tables still load: each setting below is",
        "moved into its table as it is read (`--set` takes the old names too).",
        "",
        "| old setting | now |",
        "|---|---|",
    ]
    for section, moved in MOVED.items():
        for old, (table, name) in moved.items():
            lines.append(f"| `[{section}] {old}` | `[{section}.{table}] {name}` |")
    lines += [
        "",
        '`lp_windows = "full"` is `full_windows = true`; `reverse_creep = false` is',
        '`reverse_creep = "never"` and `reverse_creep_where` the place of a creep kept; a value',
        'given for a table (`progress = "trend"`, `safety = "restrict"`, `hold = 3`,',
        "`horizon = 0.5`) is its first setting (`kind`, `steps`, `gamma`).",
    ]
    return "\n".join(lines).rstrip() + "\n"


def _tables(hint: object) -> tuple[type, ...]:
    from curiobot.shared.config import _tables

    return _tables(hint)


def _settings_table(cls: type, given: dict) -> list[str]:
    """One row per setting of a config class: name, type, default (as deploy gives it), allowed, doc."""
    docs, types = field_docs(cls), typing.get_type_hints(cls)
    lines = ["| setting | type | default | allowed | what it is |", "|---|---|---|---|---|"]
    for f in dataclasses.fields(cls):
        hint = types[f.name]
        what = docs.get(f.name, "").replace("|", "\\|")
        if _tables(hint):
            kind = f"table: `[{cls.SECTION}.{f.name}]` below"  # type: ignore[attr-defined]
            lines.append(f"| `{f.name}` | {kind} | | | {what} |")
            continue
        default = repr(given[f.name]).replace("|", "\\|") if f.name in given else _default(f)
        lines.append(f"| `{f.name}` | `{_type(hint)}` | `{default}` | {_allowed(f, hint)} | {what} |")
    lines.append("")
    return lines


def main() -> int:
    for out, text in ((OUT, page()), (CONFIG_OUT, configuration())):
        out.write_text(text)
        print(f"wrote {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
