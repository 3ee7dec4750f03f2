"""msgpack encoding of the typed messages, with validation on decode.

Wire format: a msgpack map ``{"_type": <class name>, <field>: <value>, ...}``; nested
messages are maps without ``_type``. ``decode(cls, data)`` either returns a valid
``cls`` or raises ``DecodeError`` with one line saying what was wrong: garbage bytes,
wrong type tag, missing or unknown field, wrong value type, wrong vector length, a
non-finite float where none is allowed, a string outside its choices, an integer
outside its range (steps, regions, bins and dimensions: ``messages.INT_BOUNDS``).
A generated fast path (``_build_fast``) takes what ``encode`` writes; anything else goes
to the checker, which decides and says what is wrong.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Callable
from functools import cache
from typing import Any, TypeVar

import msgpack

from . import messages as m

T = TypeVar("T")


class DecodeError(ValueError):
    """The bytes are not a valid message of the expected type."""


def encode(msg: object) -> bytes:
    """Pack a message; the type tag lets the receiver check it got what it expected."""
    body = _to_plain(msg)
    body["_type"] = type(msg).__name__
    packed: bytes = _packer().pack(body)
    return packed


@cache
def _packer() -> msgpack.Packer:
    return msgpack.Packer(use_bin_type=True, autoreset=True)


def _fields_of(cls: Any) -> tuple[tuple[str, int], ...]:
    """Per field: its name and how to flatten it (0 as is, 1 nested message, 2 tuple of messages)."""
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if dataclasses.is_dataclass(hint) or (
            args and dataclasses.is_dataclass(args[0]) and typing.get_origin(hint) is not tuple
        ):
            out.append((f.name, 1))
        elif typing.get_origin(hint) is tuple and args and dataclasses.is_dataclass(args[0]):
            out.append((f.name, 2))
        else:
            out.append((f.name, 0))
    return tuple(out)


def _to_plain(obj: object) -> dict[str, Any]:
    body: dict[str, Any] = {}
    for name, kind in _plain_fields(type(obj)):
        value = getattr(obj, name)
        if kind == 1 and value is not None:
            value = _to_plain(value)
        elif kind == 2:
            value = [_to_plain(v) for v in value]
        body[name] = value
    return body


def peek_t(data: bytes) -> int | None:
    """The step of an encoded message without decoding it (its first field, ``t``, as
    ``encode`` writes every message), or None when the bytes do not start as a message does
    (then no ``decode`` would take them). Costs ~0.3 µs: the bus sheds a flood by it on
    zenoh's thread, before a message is copied, journalled or queued."""
    if len(data) < 4:
        return None
    first = data[0]
    at = 1 if 0x80 <= first <= 0x8F else 3 if first == 0xDE else 0
    if not at or data[at : at + 2] != b"\xa1t":
        return None
    tag, at = data[at + 2], at + 3
    if tag <= 0x7F:
        return tag
    if tag >= 0xE0:
        return tag - 0x100
    size = _INT_SIZES.get(tag)
    if size is None or len(data) < at + size[0]:
        return None
    return int.from_bytes(data[at : at + size[0]], "big", signed=size[1])


_INT_SIZES = {0xCC: (1, False), 0xCD: (2, False), 0xCE: (4, False), 0xCF: (8, False)}
_INT_SIZES |= {0xD0: (1, True), 0xD1: (2, True), 0xD2: (4, True), 0xD3: (8, True)}
"""msgpack's integer tags: (bytes, signed)."""


class _Invalid(Exception):
    """Raised by the field checkers; carries the path so the success path builds no strings."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason
        self.path: list[str] = []


def decode(cls: type[T], data: bytes, fast: bool = True) -> T:
    """Unpack and validate one ``cls`` message, or raise ``DecodeError``. ``fast=False``: the
    checker alone, the reference the fast path is held to (``curiobot bench codec`` times both)."""
    try:
        body = msgpack.unpackb(data, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types on garbage
        raise DecodeError(f"{cls.__name__}: not msgpack ({type(exc).__name__})") from None
    if not isinstance(body, dict):
        raise DecodeError(f"{cls.__name__}: expected a map, got {type(body).__name__}")
    tag = body.pop("_type", None)
    if tag != cls.__name__:
        raise DecodeError(f"expected a {cls.__name__} message, got type tag {tag!r}")
    quick: T | None = _fast(cls)(body) if fast else None
    if quick is not None:
        return quick
    try:  # the checker says what is wrong (or takes what the fast path leaves to it: an int for a float)
        out: T = _checker(cls)(body)
        return out
    except _Invalid as bad:
        where = cls.__name__ + "".join(reversed(bad.path))
        raise DecodeError(f"{where}: {bad.reason}") from None


Checker = Callable[[Any], Any]


def _at(segment: str, fn: Checker, value: Any) -> Any:
    try:
        return fn(value)
    except _Invalid as bad:
        bad.path.append(segment)
        raise


def _build_checker(cls: Any) -> Checker:
    """Build (once per class) a function that validates a plain map into ``cls``."""
    hints = typing.get_type_hints(cls)
    fields = [(f.name, _field_checker(hints[f.name], f)) for f in dataclasses.fields(cls)]
    # encode() writes every field, so every field is required on the way in.
    names = {name for name, _ in fields}

    def check(body: Any) -> Any:
        if not isinstance(body, dict):
            raise _Invalid(f"expected a map, got {type(body).__name__}")
        if body.keys() != names:
            missing, unknown = names - body.keys(), body.keys() - names
            if missing:
                raise _Invalid(f"missing field {sorted(missing)[0]!r}")
            raise _Invalid(f"unknown field {sorted(map(str, unknown))[0]!r}")
        values = {}
        for name, fc in fields:
            try:
                values[name] = fc(body[name])
            except _Invalid as bad:
                bad.path.append("." + name)
                raise
        obj = cls(**values)
        if hasattr(obj, "check"):
            try:
                obj.check()
            except ValueError as exc:
                raise _Invalid(str(exc)) from None
        return obj

    return check


def _field_checker(hint: Any, f: dataclasses.Field[Any] | None) -> Checker:
    meta = f.metadata if f is not None else {}
    origin = typing.get_origin(hint)
    if origin in (types.UnionType, typing.Union):
        inner = [a for a in typing.get_args(hint) if a is not type(None)]
        item = _field_checker(inner[0], f)
        return lambda v: None if v is None else item(v)
    if origin is tuple:
        inner = typing.get_args(hint)[0]
        fast = inner if inner in (float, bool) and not meta.get("nonfinite") else None
        return _tuple_checker(_field_checker(inner, None), meta, fast)
    if dataclasses.is_dataclass(hint):
        return _checker(hint)
    if hint is float:
        return _float_checker(bool(meta.get("nonfinite", False)))
    if hint is bool:
        return _exact(bool)
    if hint is int:
        bounds = m.INT_BOUNDS.get(f.name, INT64) if f is not None else INT64
        return _int_checker(int(meta.get("min", bounds[0])), int(meta.get("max", bounds[1])))
    if hint is str:
        return _str_checker(meta.get("choices"))
    raise TypeError(f"codec cannot validate {hint!r}")


def _tuple_checker(item: Checker, meta: typing.Mapping[str, Any], fast: type | None = None) -> Checker:
    """A list of items; ``fast`` (float or bool) checks plain vectors in one pass first."""
    length, max_length = meta.get("length"), meta.get("max_length")
    isfinite = math.isfinite

    def check(v: Any) -> tuple[Any, ...]:
        if type(v) is not list:
            raise _Invalid(f"expected a list, got {type(v).__name__}")
        if length is not None and len(v) != length:
            raise _Invalid(f"expected {length} values, got {len(v)}")
        if max_length is not None and len(v) > max_length:
            raise _Invalid(f"at most {max_length} values, got {len(v)}")
        if fast is float and all(type(x) is float and isfinite(x) for x in v):
            return tuple(v)
        if fast is bool and all(type(x) is bool for x in v):
            return tuple(v)
        return tuple(_at(f"[{i}]", item, x) for i, x in enumerate(v))

    return check


def _float_checker(nonfinite: bool) -> Checker:
    def check(v: Any) -> float:
        t = type(v)
        if t is not float and t is not int:
            raise _Invalid(f"expected a number, got {t.__name__}")
        out = float(v)
        if not nonfinite and not math.isfinite(out):
            raise _Invalid(f"{out} is not finite")
        return out

    return check


INT64 = (-(2**63), 2**63 - 1)


def _int_checker(low: int, high: int) -> Checker:
    def check(v: Any) -> int:
        if type(v) is not int:
            raise _Invalid(f"expected an integer, got {type(v).__name__}")
        if not low <= v <= high:
            raise _Invalid(f"{v} is outside [{low}, {high}]")
        return v

    return check


def _exact(kind: type) -> Checker:
    def check(v: Any) -> Any:
        if type(v) is not kind:
            raise _Invalid(f"expected {kind.__name__}, got {type(v).__name__}")
        return v

    return check


def _str_checker(choices: tuple[str, ...] | None) -> Checker:
    def check(v: Any) -> str:
        if type(v) is not str:
            raise _Invalid(f"expected a string, got {type(v).__name__}")
        if choices is not None and v not in choices:
            raise _Invalid(f"{v!r} is not one of {', '.join(map(repr, choices))}")
        return v

    return check


def _build_fast(cls: Any) -> Checker:
    """The checker's fast path for ``cls``, generated as one straight-line function (once
    per class): it returns the message when the body is valid as ``encode`` writes it,
    else None, and then ``_build_checker``'s checker decides, and says what is wrong. It
    takes a subset of what the checker takes (an int where a float goes, for one, is left
    to the checker) and makes the same message, built without the dataclass's ``__init__``
    (a frozen dataclass's sets each field through ``object.__setattr__``, which cost as much
    as the checks). A decode takes 0.45-0.61 of the checker's time, by message type
    (``curiobot bench codec``); a lock-step set, where every service decodes what it takes,
    spends 0.91 of its CPU (docs/benchmarks.md)."""
    env: dict[str, Any] = {"_new": object.__new__, "_set": object.__setattr__, "_isfinite": math.isfinite, "_cls": cls}
    hints = typing.get_type_hints(cls)
    fields = dataclasses.fields(cls)
    env["_names"] = frozenset(f.name for f in fields)
    lines = ["def fast(body):", "    if type(body) is not dict or body.keys() != _names:", "        return None"]
    for i, f in enumerate(fields):
        lines.append(f"    v{i} = body[{f.name!r}]")
        lines += _fast_lines(hints[f.name], f, f"v{i}", 1, env)
    values = ", ".join(f"{f.name!r}: v{i}" for i, f in enumerate(fields))
    lines += ["    obj = _new(_cls)", f"    _set(obj, '__dict__', {{{values}}})"]
    if hasattr(cls, "check"):
        lines += ["    try:", "        obj.check()", "    except ValueError:", "        return None"]
    lines.append("    return obj")
    exec("\n".join(lines), env)  # noqa: S102 (source made here from the message classes alone)
    fast: Checker = env["fast"]
    return fast


def _fast_lines(hint: Any, f: dataclasses.Field[Any] | None, var: str, depth: int, env: dict[str, Any]) -> list[str]:
    """Lines that check ``var`` against ``hint`` (as ``_field_checker`` does) and leave in it
    the value the message holds, or return None."""
    pad, fail = "    " * depth, "    " * (depth + 1) + "return None"
    meta = f.metadata if f is not None else {}
    origin = typing.get_origin(hint)
    if origin in (types.UnionType, typing.Union):
        inner = [a for a in typing.get_args(hint) if a is not type(None)][0]
        return [f"{pad}if {var} is not None:", *_fast_lines(inner, f, var, depth + 1, env)]
    if origin is tuple:
        inner = typing.get_args(hint)[0]
        lines = [f"{pad}if type({var}) is not list:", fail]
        if meta.get("length") is not None:
            lines += [f"{pad}if len({var}) != {int(meta['length'])}:", fail]
        if meta.get("max_length") is not None:
            lines += [f"{pad}if len({var}) > {int(meta['max_length'])}:", fail]
        item = f"x{depth}"
        if dataclasses.is_dataclass(inner):
            items = f"items{depth}"
            lines += [f"{pad}{items} = []", f"{pad}for {item} in {var}:"]
            lines += _fast_lines(inner, None, item, depth + 1, env)
            lines += [f"{pad}    {items}.append({item})", f"{pad}{var} = tuple({items})"]
        else:  # a vector of plain values: each checked as it stands (the items of a tuple have no metadata)
            lines += [f"{pad}for {item} in {var}:", *_fast_lines(inner, None, item, depth + 1, env)]
            lines.append(f"{pad}{var} = tuple({var})")
        return lines
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        name = f"_fast_{hint.__name__}"
        env[name] = _fast(hint)
        return [f"{pad}{var} = {name}({var})", f"{pad}if {var} is None:", fail]
    if hint is float:
        finite = "" if meta.get("nonfinite") else f" or not _isfinite({var})"
        return [f"{pad}if type({var}) is not float{finite}:", fail]
    if hint is bool:
        return [f"{pad}if type({var}) is not bool:", fail]
    if hint is int:
        bounds = m.INT_BOUNDS.get(f.name, INT64) if f is not None else INT64
        low, high = int(meta.get("min", bounds[0])), int(meta.get("max", bounds[1]))
        return [f"{pad}if type({var}) is not int or not {low} <= {var} <= {high}:", fail]
    if hint is str:
        if meta.get("choices") is None:
            return [f"{pad}if type({var}) is not str:", fail]
        choices = f"_choices_{len(env)}"
        env[choices] = frozenset(meta["choices"])
        return [f"{pad}if type({var}) is not str or {var} not in {choices}:", fail]
    raise TypeError(f"codec cannot validate {hint!r}")


# Built once per message class (types hash by identity; the wrappers keep mypy's Hashable check quiet).
_plain_fields: Callable[[Any], tuple[tuple[str, int], ...]] = cache(_fields_of)
_checker: Callable[[Any], Checker] = cache(_build_checker)
_fast: Callable[[Any], Checker] = cache(_build_fast)
