"""The option schema every config dataclass is built from: fields, coercion, plain views.

A leaf module (it imports nothing of rollpipe but the errors), so stages can declare
their config fields without importing the config loader that sits above them.
A misspelt key is an error, never silently ignored (python-control's rule): unknown
keys get a did-you-mean, wrong types and out-of-range values name the path, e.g.
``stages.ingest.polyorder: expected an integer in [2, 9], got 12``.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import field
from typing import Any

from rollpipe.errors import ConfigError, did_you_mean
from rollpipe.plain import plain


def option(
    default: Any,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    choices: tuple = (),
    doc: str = "",
):
    """A config field with a default, a range or a set of choices, and a description."""
    meta = {
        "lo": lo,
        "hi": hi,
        "lo_open": lo_open,
        "hi_open": hi_open,
        "choices": choices,
        "doc": doc,
    }
    if isinstance(default, list | dict):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


def _range_text(meta: dict) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is None and hi is None:
        return ""
    left = "(" if meta.get("lo_open") else "["
    right = ")" if meta.get("hi_open") else "]"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f" in {left}{lo_s}, {hi_s}{right}"


def _in_range(value: float, meta: dict) -> bool:
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (value < lo or (meta.get("lo_open") and value == lo)):
        return False
    return not (hi is not None and (value > hi or (meta.get("hi_open") and value == hi)))


def _coerce(value: Any, tp: Any, meta: dict, path: str) -> Any:
    """Check ``value`` against the annotation ``tp`` and the field's range."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        errors = []
        for a in inner:
            try:
                return _coerce(value, a, meta, path)
            except ConfigError as exc:
                errors.append(exc)
        raise errors[0]
    if origin is typing.Literal:
        if value not in args:
            choices = ", ".join(map(str, args))
            raise ConfigError(
                f"{path}: expected one of {choices}, got {value!r}"
                + did_you_mean(str(value), map(str, args))
            )
        return value
    if origin in (tuple, list):
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{path}: expected a list, got {value!r}")
        item_t = args[0] if args else Any
        return tuple(_coerce(v, item_t, {}, f"{path}[{i}]") for i, v in enumerate(value))
    if dataclasses.is_dataclass(tp):
        return build(tp, value, path)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{path}: expected an integer{_range_text(meta)}, got {value!r}")
        if not _in_range(value, meta):
            raise ConfigError(f"{path}: expected an integer{_range_text(meta)}, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{path}: expected a number{_range_text(meta)}, got {value!r}")
        if not _in_range(float(value), meta):
            raise ConfigError(f"{path}: expected a number{_range_text(meta)}, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path}: expected a string, got {value!r}")
        choices = meta.get("choices") or ()
        if choices and value not in choices:
            raise ConfigError(
                f"{path}: expected one of {', '.join(choices)}, got {value!r}"
                + did_you_mean(value, choices)
            )
        return value
    return value


def build(cls: type, data: Any, path: str) -> Any:
    """Build the frozen dataclass ``cls`` from a mapping; errors name ``path`` (a key in
    the class's ``RENAMED`` mapping, ``{old: what to use instead}``, says what replaced
    it)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    renamed = getattr(cls, "RENAMED", {})
    for key in data:
        if key in renamed and key not in fields:
            raise ConfigError(f"{path}.{key}: no longer a key; use {renamed[key]}")
        if key not in fields:
            raise ConfigError(
                f"{path}.{key}: unknown key"
                + did_you_mean(str(key), fields)
                + f"; known keys: {', '.join(fields)}"
            )
    kwargs = {}
    for name, f in fields.items():
        if name in data:
            kwargs[name] = _coerce(data[name], hints[name], dict(f.metadata), f"{path}.{name}")
    return cls(**kwargs)


def as_dict(cfg: Any) -> dict[str, Any]:
    """Plain-dict view of a config dataclass (tuples as lists), for artifacts."""
    return plain(cfg)
