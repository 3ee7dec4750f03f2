"""The house: three floors (curiobot -> services -> shared), no cycles, imports at the top.

Walks every module's ``import`` statements with ``ast`` (no module is executed), so a
violation is found even in code no test runs.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

from curiobot import registry

ROOT = Path(__file__).resolve().parent.parent
FLOORS = {"curiobot.shared": ROOT / "shared", "curiobot.services": ROOT / "services", "curiobot": ROOT / "curiobot"}
"""import name -> folder: shared/ and services/ are top-level folders imported as
curiobot.shared and curiobot.services (through the symlinks in curiobot/)."""
HEAVY = {
    "matplotlib",
    "matplotlib.pyplot",
    "matplotlib.collections",
    "scipy.spatial",
    "rerun.chunk",
    "distributed",
    "torch",
    "stable_baselines3",
    "stable_baselines3.common.logger",
}
"""heavy optional dependencies that may be imported inside a function (each with a reason)."""


def floor(module: str) -> str:
    """shared, services or program (the curiobot package minus the two lower floors)."""
    for name in ("shared", "services"):
        if module == f"curiobot.{name}" or module.startswith(f"curiobot.{name}."):
            return name
    return "program" if module.split(".")[0] == "curiobot" else "outside"


def modules() -> dict[str, Path]:
    out = {}
    for pkg, folder in FLOORS.items():
        for path in folder.rglob("*.py"):
            parts = path.relative_to(folder).with_suffix("").parts
            if pkg == "curiobot" and parts[0] in ("shared", "services"):
                continue  # the symlinked floors, named above
            parts = tuple(pkg.split(".")) + (parts[:-1] if parts[-1] == "__init__" else parts)
            out[".".join(parts)] = path
    return out


def imports_of(path: Path, module: str = "") -> list[tuple[str, ast.AST, bool]]:
    """(imported module, node, inside a function) for every import in the file; a relative
    import is resolved against ``module``, the file's own import name."""
    tree = ast.parse(path.read_text())
    found = []
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.Import):
                found.extend((a.name, child, in_function) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = ".".join(package.split(".")[: len(package.split(".")) - child.level + 1]) if child.level else ""
                target = ".".join(p for p in (base, child.module or "") if p)
                if target:
                    found.append((target, child, in_function))
                    found.extend((f"{target}.{a.name}", child, in_function) for a in child.names)
            visit(child, inner)

    visit(tree, False)
    return found


def internal_graph() -> dict[str, set[str]]:
    mods = modules()
    graph: dict[str, set[str]] = defaultdict(set)
    for name, path in mods.items():
        for target, _, _ in imports_of(path, name):
            if target in mods and target != name:
                graph[name].add(target)
    return graph


def test_shared_imports_no_service_and_not_the_program():
    offenders = [
        (name, target)
        for name, targets in internal_graph().items()
        if floor(name) == "shared"
        for target in targets
        if floor(target) in ("services", "program")
    ]
    assert offenders == []


def test_no_service_imports_another_service_or_the_program():
    offenders = []
    for name, targets in internal_graph().items():
        if floor(name) != "services" or name == "curiobot.services":
            continue
        own = name.split(".")[2]
        for target in targets:
            if floor(target) == "program":
                offenders.append((name, target))
            elif floor(target) == "services" and target != "curiobot.services" and target.split(".")[2] != own:
                offenders.append((name, target))
    assert offenders == []


def test_nothing_imports_the_folders_by_their_old_top_level_names():
    """`shared` and `services` are importable from a checkout's root, and a second name for a
    module is a second module (two Message classes, two registries): curiobot.* only."""
    offenders = [
        f"{name} imports {target}"
        for name, path in modules().items()
        for target, _, _ in imports_of(path)
        if target.split(".")[0] in ("shared", "services")
    ]
    tests = [
        f"{path.name} imports {target}"
        for path in (ROOT / "tests").glob("*.py")
        for target, _, _ in imports_of(path)
        if target.split(".")[0] in ("shared", "services")
    ]
    assert offenders + tests == []


def test_shared_names_its_own_floor_by_relative_imports_only():
    """Inside shared/, ``from .config import ...``: an import of ``curiobot.<anything>`` there
    would read, to anyone checking the floors by name, as an import of the program."""
    offenders = [
        f"{name}:{node.lineno} imports {target}"
        for name, path in modules().items()
        if floor(name) == "shared"
        for target, node, _ in imports_of(path, name)
        if isinstance(node, (ast.Import, ast.ImportFrom))
        and getattr(node, "level", 0) == 0
        and target.split(".")[0] == "curiobot"
    ]
    assert offenders == []
    assert any(
        t == "curiobot.shared.config" for t, _, _ in imports_of(ROOT / "shared" / "bins.py", "curiobot.shared.bins")
    )


def test_the_package_root_imports_nothing_but_sys():
    """Every service imports curiobot/__init__.py on its way to curiobot.shared: it stays light."""
    assert [target for target, _, _ in imports_of(ROOT / "curiobot" / "__init__.py")] == ["sys"]


def test_the_import_graph_has_no_cycle():
    graph = internal_graph()
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(node: str, stack: list[str]) -> bool:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycle.extend(stack[stack.index(nxt) :] + [nxt])
                return True
            if nxt not in state and visit(nxt, stack + [nxt]):
                return True
        state[node] = 2
        return False

    for node in sorted(modules()):
        if node not in state and visit(node, [node]):
            break
    assert cycle == []


def test_no_function_level_import_but_heavy_optional_ones_with_a_reason():
    offenders = []
    for name, path in modules().items():
        lines = path.read_text().splitlines()
        for target, node, in_function in imports_of(path, name):
            if not in_function:
                continue
            if target not in HEAVY and target.rsplit(".", 1)[0] not in HEAVY:
                offenders.append(f"{name}:{node.lineno} imports {target}")
            elif "#" not in lines[node.lineno - 1]:
                offenders.append(f"{name}:{node.lineno} imports {target} without a one-line reason")
    assert offenders == []


def test_only_the_registry_lists_the_services():
    """No other module spells the list of services or branches on a service's name."""
    names = [s.name for s in registry.SPECS]
    offenders = []
    for name, path in modules().items():
        if name == "curiobot.registry":
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Tuple, ast.List, ast.Set, ast.Dict)):
                # a list of names, a table of rows that each name one (tracing's chain once), or a
                # map to them (its keys may be other things' names: the benches')
                parts = node.values if isinstance(node, ast.Dict) else [node]
                strings = {
                    e.value
                    for part in parts
                    for e in ast.walk(part)
                    if isinstance(e, ast.Constant) and isinstance(e.value, str) and e.value in names
                }
                if len(strings) >= 3:
                    offenders.append(f"{name}:{node.lineno} lists services")
            if isinstance(node, ast.Compare) and any(
                isinstance(c, ast.Constant) and c.value in names for c in node.comparators
            ):
                if isinstance(node.left, ast.Name) and node.left.id in ("name", "service"):
                    offenders.append(f"{name}:{node.lineno} branches on a service name")
    assert offenders == []


def test_the_registry_keeps_the_seed_spawn_order():
    # results.csv of every documented experiment depends on which child each service draws
    assert registry.SEEDED == ("world", "fusion", "motivation", "rewards", "action", "tutor")


def _names_a_setting(node: ast.AST) -> bool:
    """Whether an expression reads a configuration: an attribute chain through ``cfg``,
    ``config`` or ``settings`` (``self.cfg.safety.kind``, ``cfg.expert``)."""
    while isinstance(node, ast.Attribute):
        if node.attr in ("cfg", "config", "settings"):
            return True
        node = node.value
    return isinstance(node, ast.Name) and node.id in ("cfg", "config", "settings")


def _is_words(node: ast.AST) -> bool:
    """A string constant, or a tuple, list or set of them."""
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return bool(node.elts) and all(_is_words(e) for e in node.elts)
    return isinstance(node, ast.Constant) and isinstance(node.value, str)


def setting_branches(tree: ast.AST) -> list[int]:
    """The lines that compare a setting with a word (``cfg.x == "..."``, ``... in ("a", "b")``)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            if any(_names_a_setting(a) for a in sides) and any(_is_words(b) for b in sides):
                out.append(node.lineno)
    return out


def test_no_service_branches_on_a_settings_word():
    """Issue 30: a family of variants is built once into its strategy (``MEASURES``,
    ``CREEP_WHERE``, the learner's chosen methods), so no core compares a setting with a word."""
    found = {}
    for path in (ROOT / "services").rglob("*.py"):
        lines = setting_branches(ast.parse(path.read_text()))
        if lines:
            found[str(path.relative_to(ROOT))] = lines
    assert not found, f"a setting compared with a word (build its strategy once instead): {found}"
    # the check sees what it must
    caught = ast.parse('if self.cfg.safety.kind == "clip": pass\nif cfg.expert in ("a", "b"): pass\nx = s == "a"')
    assert setting_branches(caught) == [1, 2]


def test_every_name_imported_from_curiobot_exists():
    """mypy takes a missing module for a third-party one (``ignore_missing_imports``), so a
    module moved without its importers would pass it: every ``from curiobot... import name``
    of the program, the services, shared, the tests and the docs' scripts must resolve."""
    import importlib.util

    missing = []
    files = [p for d in ("curiobot", "services", "shared", "tests", "docs") for p in (ROOT / d).rglob("*.py")]
    for path in files:
        if "data" in path.relative_to(ROOT).parts:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if not (
                isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("curiobot")
            ):
                continue
            try:
                module = importlib.import_module(node.module)
            except ImportError as exc:
                missing.append(f"{path.relative_to(ROOT)}: {node.module} ({exc})")
                continue
            for alias in node.names:
                if not hasattr(module, alias.name) and importlib.util.find_spec(f"{node.module}.{alias.name}") is None:
                    missing.append(f"{path.relative_to(ROOT)}: {node.module}.{alias.name}")
    assert not missing, missing
