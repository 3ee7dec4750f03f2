"""How configuration files become a ``RunConfig``: the loader of ``shared/config.py``'s sections.

``deploy/curiobot.toml``, then each overlay stacked on it, then the scenario's overrides and
the command line's ``--set``: each layer in the form of now (``upgrade``: a value given for a
table is its first setting, a setting of the old flat form moves into its table), merged over
the one below (``merge``: a table merges setting by setting unless another kind replaces it),
and built checked (``from_dict``: unknown settings, wrong types and values outside their range
are one-line ``ConfigError``s).
"""

from __future__ import annotations

import dataclasses
import tomllib
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from .config import (
    CONDITIONS,
    DEPLOY,
    SECTIONS,
    Condition,
    ConfigError,
    MotivationConfig,
    RunConfig,
    Scenario,
    _hints,
    _tables,
    choices,
    deploy_file,
    is_path,
)
from .worlds import load_arena, placement_error

T = TypeVar("T")


def from_dict(cls: Any, data: Mapping[str, Any], where: str) -> Any:
    """Build a config dataclass from a TOML table, rejecting unknown keys and bad types. A
    table setting (``[motivation.progress]``, ``[action.hold]``) is built from its own table;
    settings of the old flat form (``trend_window``, ``hold = 3``) are moved into theirs first."""
    hints = _hints(cls)
    data = upgrade(cls, data)
    names = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in names:
            raise ConfigError(f"{where}: unknown setting {key!r} (known: {', '.join(sorted(names))})")
    values = {k: _coerce(hints[k], v, f"{where}.{k}") for k, v in data.items()}
    return cls(**values)


MOVED: dict[str, dict[str, tuple[str, str]]] = {
    "motivation": {
        "trend_window": ("progress", "window"),
        "lp_z": ("progress", "z"),
        "optimism": ("progress", "optimism"),
        "lp_absolute": ("progress", "absolute"),
        "lp_windows": ("progress", "full_windows"),
        "lp_errors": ("errors", "kind"),
        "loo_sample": ("errors", "sample"),
    },
    "action": {
        "safety_margin": ("safety", "margin"),
        "safety_gain": ("safety", "gain"),
        "creep_speed": ("safety", "creep_speed"),
        "forward_creep": ("safety", "forward_creep"),
        "corner_sonars": ("safety", "corner_sonars"),
        "reverse_creep": ("safety", "reverse_creep"),
        "reverse_creep_where": ("safety", "reverse_creep"),
        "release_on_collision": ("hold", "release_on_collision"),
        "horizon_rate": ("horizon", "rate"),
    },
}
"""settings of the flat form before the tables (configuration and learner files of 0.x):
where each now lives, (table, setting). ``lp_windows`` = "full" is ``full_windows = true``;
``reverse_creep = false`` is ``reverse_creep = "never"``, true with ``reverse_creep_where``
its place."""
_OLD_VALUES: dict[str, Any] = {
    "lp_windows": {"partial": False, "full": True},
    "reverse_creep": {True: "always", False: "never"},
}


def upgrade(cls: Any, data: Mapping[str, Any]) -> dict[str, Any]:
    """A section's table in the form of now: a scalar given for a table setting is its first
    setting (``progress = "trend"`` is ``[motivation.progress] kind = "trend"``, ``hold = 3``
    is ``[action.hold] steps = 3``) and a setting of the old flat form moves into its table."""
    out: dict[str, Any] = {}
    tables = {f.name: _tables(h) for f in dataclasses.fields(cls) if _tables(h := _hints(cls)[f.name])}
    for key, value in data.items():
        if key in tables and not isinstance(value, (dict, *tables[key])):
            value = {dataclasses.fields(tables[key][0])[0].name: value}
        out[key] = dict(value) if isinstance(value, dict) else value  # a copy: the caller's stays as given
    moved = MOVED.get(getattr(cls, "SECTION", ""), {})
    for old in [k for k in out if k in moved]:
        value = out.pop(old)
        table, name = moved[old]
        try:
            value = _OLD_VALUES.get(old, {}).get(value, value)
        except TypeError:  # an unhashable value: the table's own type check names it
            pass
        target = out.setdefault(table, {})
        if isinstance(target, dict) and not (old == "reverse_creep_where" and target.get(name) == "never"):
            target[name] = value
    return out


def merge(base: dict[str, Any], top: Mapping[str, Any], cls: Any) -> dict[str, Any]:
    """``top``'s settings of a section over ``base``'s (both in the form ``upgrade`` gives): a
    table setting merges setting by setting, unless ``top`` names another ``kind``, which
    replaces the table (a kind takes only its own settings)."""
    out = dict(base)
    hints = _hints(cls)
    for key, value in upgrade(cls, top).items():
        below = out.get(key)
        tables = _tables(hints[key]) if key in hints else ()
        if tables and isinstance(below, dict) and isinstance(value, dict):
            same = _table_of(tables, value.get("kind", below.get("kind"))) is _table_of(tables, below.get("kind"))
            out[key] = {**below, **value} if same else value
        else:
            out[key] = value
    return out


def _table_of(tables: tuple[type, ...], kind: Any) -> type | None:
    """The table among a strategy's ``tables`` whose ``kind`` may be ``kind`` (the first if
    ``kind`` is None: its default; None if no table takes it)."""
    for t in tables:
        field_hint = _hints(t).get("kind")
        if kind is None or kind in choices(field_hint):
            return t
    return None


def configured(cfg: T, settings: Mapping[str, Any]) -> T:
    """``cfg`` (a section's dataclass) with ``settings`` over it, in the form its TOML table
    takes and checked as the loader checks: ``configured(MotivationConfig(), {"progress":
    "trend", "expert": "cell"})``, ``configured(ActionConfig(), {"hold": {"steps": 3}})``."""
    cls = type(cfg)
    out: T = from_dict(cls, merge(dataclasses.asdict(cfg), settings, cls), f"[{getattr(cls, 'SECTION', cls.__name__)}]")  # type: ignore[call-overload]
    return out


def _coerce(hint: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(hint)
    tables = _tables(hint)
    if tables:
        if isinstance(value, tables):
            return value
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a table, got {value!r}")
        table = f"[{getattr(tables[0], 'SECTION', where)}]"
        if len(tables) == 1:
            return from_dict(tables[0], value, table)
        kinds = {k: t for t in tables for k in choices(_hints(t)["kind"])}
        kind = value.get("kind", next(iter(kinds)))
        if not isinstance(kind, str) or kind not in kinds:
            names = [repr(k) for k in kinds]
            raise ConfigError(f"{table} kind = {kind!r}: must be {', '.join(names[:-1])} or {names[-1]}")
        chosen = kinds[kind]
        known = {f.name for f in dataclasses.fields(chosen)}
        for key in value:
            if key not in known:
                takes = ", ".join(sorted(known - {"kind"})) or "nothing else"
                raise ConfigError(f"{table} kind {kind!r} takes no setting {key!r} (it takes: {takes})")
        return from_dict(chosen, value, table)
    if choices(hint):
        if isinstance(value, str) and value in choices(hint):
            return value
        names = [repr(c) for c in choices(hint)]
        setting = where.replace("].", "] ", 1)  # as check_settings says it: [action.safety] kind
        raise ConfigError(f"{setting} = {value!r}: must be {', '.join(names[:-1])} or {names[-1]}")
    if hint is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if hint in (int, bool, str) and type(value) is hint:
        return value
    if origin is tuple and isinstance(value, list):
        args = typing.get_args(hint)
        if len(args) != len(value):
            raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)}")
        return tuple(_coerce(a, v, where) for a, v in zip(args, value))
    if origin is dict and isinstance(value, dict):
        return dict(value)
    raise ConfigError(f"{where}: expected {getattr(hint, '__name__', hint)}, got {value!r}")


def scenario_names() -> list[str]:
    """The scenarios deploy/scenarios holds, by name (``full``, ``gripping``, ``reach_goal``)."""
    return sorted(p.stem for p in (DEPLOY / "scenarios").glob("*.toml"))


def load_scenario(name: str) -> Scenario:
    """A scenario by name (``deploy/scenarios/<name>.toml``) or from a file of one's own
    (a path ending in .toml). A world named in such a file by path is found relative to it."""
    own = is_path(name)
    path = deploy_file(name, "scenarios")
    data = _read_toml(path)
    if own:
        data.setdefault("name", path.stem)
        world = data.get("world")
        if isinstance(world, str) and is_path(world):
            data["world"] = str((path.parent / world).resolve())
        data["source"] = str(path)
    scen: Scenario = from_dict(Scenario, data, path.name)
    return scen


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: {exc}") from None


ConfigPaths = Path | str | Sequence[Path | str] | None


def _stack(paths: ConfigPaths) -> list[Path]:
    """The default file, then each given file on top of it, in order."""
    if paths is None:
        extra: list[Path] = []
    elif isinstance(paths, (str, Path)):
        extra = [Path(paths)]
    else:
        extra = [Path(p) for p in paths]
    default = DEPLOY / "curiobot.toml"
    return [default] + [p for p in extra if p.resolve() != default.resolve()]


def load_run_config(
    paths: ConfigPaths = None,
    *,
    scenario: str | None = None,
    condition: str | None = None,
    seed: int | None = None,
    world: str | None = None,
    settings: Mapping[str, Any] | None = None,
) -> RunConfig:
    """``deploy/curiobot.toml`` with each file of ``paths`` stacked on it (a later file's
    settings win, section by section), then the scenario and the CLI values.

    An overlay needs only the settings it changes, e.g. ``[motivation]
    split_on_change = true``; every ablation stays one ``--config`` away. ``world`` (a
    name in deploy/worlds or a file) replaces the scenario's world; ``settings`` maps
    ``"section.name"`` to a value (``--set``) and wins over files and scenario."""
    hints = typing.get_type_hints(RunConfig)
    run: dict[str, Any] = {}
    sections: dict[str, dict[str, Any]] = {name: {} for name in SECTIONS}
    for path in _stack(paths):
        data = _read_toml(path)
        run.update(data.pop("run", {}))
        for name in SECTIONS:
            sections[name] = _merge_section(sections[name], data.pop(name, {}), hints[name], path)
        if data:
            raise ConfigError(f"{path}: unknown section [{sorted(data)[0]}] (known: run, {', '.join(SECTIONS)})")
    given: dict[str, dict[str, Any]] = {}
    for key, value in (settings or {}).items():
        section, _, name = key.partition(".")
        if section not in ("run", *SECTIONS) or not name or "" in name.split("."):
            raise ConfigError(f"--set {key}: expected SECTION.NAME with a section of run, {', '.join(SECTIONS)}")
        table, _, inner = name.partition(".")
        if inner and (section == "run" or "." in inner):
            raise ConfigError(f"--set {key}: expected SECTION.NAME or SECTION.TABLE.NAME")
        if inner:
            values = given.setdefault(section, {})
            below = upgrade(hints[section], {table: values[table]})[table] if table in values else {}
            if not isinstance(below, dict):
                raise ConfigError(f"--set {key}: {section}.{table} is a setting, not a table")
            values[table] = below | {inner: value}
        else:
            given.setdefault(section, {})[name] = value
    run.update(given.pop("run", {}))
    unknown = set(run) - {"scenario", "condition", "seed", "robot"}
    if unknown:
        raise ConfigError(f"[run]: unknown setting {sorted(unknown)[0]!r} (known: condition, robot, scenario, seed)")
    scen = load_scenario(scenario or run.get("scenario", "full"))
    if world is not None:
        scen = dataclasses.replace(scen, world=str(deploy_file(world, "worlds")) if is_path(world) else world)
    if not is_path(scen.world):
        deploy_file(scen.world, "worlds")  # an unknown world name fails here, in one line
    problem = placement_error(load_arena(scen.world), scen.robot, scen.goal)
    if problem:
        raise ConfigError(f"scenario {scen.name}: {problem}")
    sections["motivation"] = _merge_section(sections["motivation"], scen.motivation, MotivationConfig, scen.name)
    for name, values in given.items():
        sections[name] = _merge_section(sections[name], values, hints[name], "--set")
    cond = condition or run.get("condition", "intrinsic")
    if cond not in CONDITIONS:
        raise ConfigError(f"unknown condition {cond!r} (choose from {', '.join(CONDITIONS)})")
    robot = str(run.get("robot", "p2dx"))
    if not robot or any(c in robot for c in "/*$?# "):
        raise ConfigError(f"[run] robot id {robot!r} must be a non-empty key chunk (no '/', '*', '$', '?', '#', space)")
    return RunConfig(
        seed=seed if seed is not None else int(run.get("seed", 0)),
        robot=robot,
        condition=typing.cast(Condition, cond),
        scenario=scen,
        **{name: from_dict(hints[name], sections[name], f"[{name}]") for name in SECTIONS},
    )


def _merge_section(base: dict[str, Any], top: Any, cls: Any, source: object) -> dict[str, Any]:
    if not isinstance(top, dict):
        raise ConfigError(f"{source}: [{cls.SECTION}] must be a table, not {top!r}")
    return merge(base, top, cls)


def parse_setting(text: str) -> tuple[str, list[Any]]:
    """``SECTION.NAME=V1,V2,...`` (``--set``): the key and its values, each read as a TOML
    value (``15``, ``0.5``, ``true``, ``"text"``; a bare word is a string)."""
    key, eq, rest = text.partition("=")
    key = key.strip()
    if not eq or "." not in key or not rest.strip():
        raise ConfigError(f"--set {text!r}: expected SECTION.NAME=VALUE[,VALUE...], e.g. motivation.theta=15,25")
    values: list[Any] = []
    for item in _split_values(rest):
        try:
            values.append(tomllib.loads(f"v = {item}")["v"])
        except tomllib.TOMLDecodeError:
            values.append(item)
    return key, values


def toml_value(value: Any) -> str:
    """A setting's value as ``--set`` and TOML read it back (the inverse of parse_setting)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return repr(value)


def _split_values(text: str) -> list[str]:
    """Split on commas outside brackets and quotes (``robot=[1,2,3]`` stays one value)."""
    out, depth, quote, cur = [], 0, "", ""
    for c in text:
        if quote:
            quote = "" if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
            continue
        cur += c
    out.append(cur.strip())
    if any(not v for v in out):
        raise ConfigError(f"--set: empty value in {text!r}")
    return out
