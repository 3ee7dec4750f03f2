"""msgpack encoding of the typed messages, with validation on decode.

Wire format: a msgpack map ``{"_type": <class name>, <field>: <value>, ...}``; nested
messages are maps without ``_type``. ``decode(cls, data)`` either returns a valid
``cls`` or raises ``DecodeError`` with one line saying what was wrong: garbage bytes,
wrong type tag, missing or unknown field, wrong value type, wrong vector length, a
non-finite float where none is allowed, a string outside its choices.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from functools import cache
from typing import Any, Callable, TypeVar

import msgpack

T = TypeVar("T")


class DecodeError(ValueError):
    """The bytes are not a valid message of the expected type."""


Checker = Callable[[Any, str], Any]


def encode(msg: object) -> bytes:
    """Pack a message; the type tag lets the receiver check it got what it expected."""
    body = _to_plain(msg)
    body["_type"] = type(msg).__name__
    return msgpack.packb(body, use_bin_type=True)


def _to_plain(obj: object) -> Any:
    if dataclasses.is_dataclass(obj):
        return {f.name: _to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (tuple, list)):
        return [_to_plain(v) for v in obj]
    return obj


def decode(cls: type[T], data: bytes) -> T:
    """Unpack and validate one ``cls`` message, or raise ``DecodeError``."""
    try:
        body = msgpack.unpackb(data, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types on garbage
        raise DecodeError(f"{cls.__name__}: not msgpack ({type(exc).__name__})") from None
    if not isinstance(body, dict):
        raise DecodeError(f"{cls.__name__}: expected a map, got {type(body).__name__}")
    tag = body.pop("_type", None)
    if tag != cls.__name__:
        raise DecodeError(f"expected a {cls.__name__} message, got type tag {tag!r}")
    return _checker(cls)(body, cls.__name__)


@cache
def _checker(cls: type) -> Checker:
    """Build (once per class) a function that validates a plain map into ``cls``."""
    hints = typing.get_type_hints(cls)
    fields = [(f, _field_checker(hints[f.name], f)) for f in dataclasses.fields(cls)]
    # encode() writes every field, so every field is required on the way in.
    names = required = {f.name for f in dataclasses.fields(cls)}

    def check(body: Any, where: str) -> Any:
        if not isinstance(body, dict):
            raise DecodeError(f"{where}: expected a map, got {type(body).__name__}")
        missing = required - body.keys()
        if missing:
            raise DecodeError(f"{where}: missing field {sorted(missing)[0]!r}")
        unknown = body.keys() - names
        if unknown:
            raise DecodeError(f"{where}: unknown field {sorted(map(str, unknown))[0]!r}")
        values = {f.name: fc(body[f.name], f"{where}.{f.name}") for f, fc in fields}
        obj = cls(**values)
        if hasattr(obj, "check"):
            try:
                obj.check()
            except ValueError as exc:
                raise DecodeError(f"{where}: {exc}") from None
        return obj

    return check


def _field_checker(hint: Any, f: dataclasses.Field | None) -> Checker:
    meta = f.metadata if f is not None else {}
    origin = typing.get_origin(hint)
    if origin in (types.UnionType, typing.Union):
        inner = [a for a in typing.get_args(hint) if a is not type(None)]
        item = _field_checker(inner[0], f)
        return lambda v, w: None if v is None else item(v, w)
    if origin is tuple:
        return _tuple_checker(_field_checker(typing.get_args(hint)[0], None), meta)
    if dataclasses.is_dataclass(hint):
        return _checker(hint)
    if hint is float:
        return _float_checker(bool(meta.get("nonfinite", False)))
    if hint is bool:
        return _exact(bool)
    if hint is int:
        return _int_checker
    if hint is str:
        return _str_checker(meta.get("choices"))
    raise TypeError(f"codec cannot validate {hint!r}")


def _tuple_checker(item: Checker, meta: typing.Mapping[str, Any]) -> Checker:
    length, max_length = meta.get("length"), meta.get("max_length")

    def check(v: Any, where: str) -> tuple:
        if not isinstance(v, list):
            raise DecodeError(f"{where}: expected a list, got {type(v).__name__}")
        if length is not None and len(v) != length:
            raise DecodeError(f"{where}: expected {length} values, got {len(v)}")
        if max_length is not None and len(v) > max_length:
            raise DecodeError(f"{where}: at most {max_length} values, got {len(v)}")
        return tuple(item(x, f"{where}[{i}]") for i, x in enumerate(v))

    return check


def _float_checker(nonfinite: bool) -> Checker:
    def check(v: Any, where: str) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise DecodeError(f"{where}: expected a number, got {type(v).__name__}")
        v = float(v)
        if not nonfinite and not math.isfinite(v):
            raise DecodeError(f"{where}: {v} is not finite")
        return v

    return check


def _int_checker(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise DecodeError(f"{where}: expected an integer, got {type(v).__name__}")
    return v


def _exact(kind: type) -> Checker:
    def check(v: Any, where: str) -> Any:
        if type(v) is not kind:
            raise DecodeError(f"{where}: expected {kind.__name__}, got {type(v).__name__}")
        return v

    return check


def _str_checker(choices: tuple[str, ...] | None) -> Checker:
    def check(v: Any, where: str) -> str:
        if not isinstance(v, str):
            raise DecodeError(f"{where}: expected a string, got {type(v).__name__}")
        if choices is not None and v not in choices:
            raise DecodeError(f"{where}: {v!r} is not one of {', '.join(map(repr, choices))}")
        return v

    return check
