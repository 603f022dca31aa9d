"""Simulator spec: YAML loading, validation into frozen dataclasses, sweep expansion.

A spec is ``{defaults: {...}, runs: [{...}, ...]}`` (docs/SIMULATOR.md). Every error
is a :class:`~rollpipe.errors.ConfigError` with one line naming the spec file and
the key path, what was expected and what was found.
"""

from __future__ import annotations

import copy
import itertools
import math
from pathlib import Path
from typing import Any

import yaml

from rollpipe.errors import ConfigError, did_you_mean, yaml_syntax_error
from rollpipe.plain import plain
from rollpipe.sim.schema import (
    AERO_MODELS,
    CLASSES,
    FO_ONLY,
    FTR_ONLY,
    REQUIRED,
    RESERVED_META,
    SCHEMAS,
    F,
)


class _Ctx:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, what: str) -> ConfigError:
        return ConfigError(f"{self.source}: {path}: {what}")


def _is_num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _check_range(ctx: _Ctx, path: str, f: F, value: float) -> None:
    if f.positive and value <= 0:
        raise ctx.fail(path, f"expected a number > 0, found {value:g}")
    if f.minimum is not None and value < f.minimum:
        raise ctx.fail(path, f"expected a number >= {f.minimum:g}, found {value:g}")
    if f.maximum is not None and value > f.maximum:
        raise ctx.fail(path, f"expected a number <= {f.maximum:g}, found {value:g}")


def _value(ctx: _Ctx, path: str, f: F, value: Any) -> Any:
    kind = f.kind
    if kind == "num":
        if not _is_num(value):
            raise ctx.fail(path, f"expected a number, found {value!r}")
        _check_range(ctx, path, f, float(value))
        return float(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ctx.fail(path, f"expected an integer, found {value!r}")
        _check_range(ctx, path, f, float(value))
        return int(value)
    if kind == "str":
        if isinstance(value, bool) or not isinstance(value, str | int | float):
            raise ctx.fail(path, f"expected a string, found {value!r}")
        return str(value)
    if kind == "bool":
        if not isinstance(value, bool):
            raise ctx.fail(path, f"expected true or false, found {value!r}")
        return value
    if kind == "choice":
        if value not in f.choices:
            raise ctx.fail(path, f"expected one of {', '.join(f.choices)}, found {value!r}")
        return value
    if kind == "numlist":
        items = value if isinstance(value, list | tuple) else [value]
        if not items or not all(_is_num(v) for v in items):
            raise ctx.fail(path, f"expected a number or a list of numbers, found {value!r}")
        return tuple(float(v) for v in items)
    if kind == "pair":
        ok = (
            isinstance(value, list | tuple)
            and len(value) == 2
            and all(_is_num(v) for v in value)
            and 0 <= value[0] < value[1]
        )
        if not ok:
            raise ctx.fail(path, f"expected [lo, hi] with 0 <= lo < hi, found {value!r}")
        return (float(value[0]), float(value[1]))
    if kind == "mapping":
        if not isinstance(value, dict):
            raise ctx.fail(path, f"expected a mapping, found {value!r}")
        return copy.deepcopy(value)
    if kind == "section":
        return _section(ctx, path, f.schema or "", value)
    if kind == "sections":
        if not isinstance(value, list | tuple):
            raise ctx.fail(path, f"expected a list of mappings, found {value!r}")
        return tuple(
            _section(ctx, f"{path}[{i}]", f.schema or "", item) for i, item in enumerate(value)
        )
    raise AssertionError(kind)  # pragma: no cover


def _section(ctx: _Ctx, path: str, schema_name: str, raw: Any) -> Any:
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ctx.fail(path, f"expected a mapping, found {raw!r}")
    if schema_name == "aero":
        model = raw.get("model")
        if model is None:
            raise ctx.fail(f"{path}.model", "required, missing")
        if model not in AERO_MODELS:
            raise ctx.fail(
                f"{path}.model",
                f"expected one of {', '.join(AERO_MODELS)}, found {model!r}"
                + did_you_mean(str(model), AERO_MODELS),
            )
        schema_name = f"aero_{model}"
    schema = SCHEMAS[schema_name]
    for key in raw:
        if key not in schema:
            raise ctx.fail(f"{path}.{key}", "unknown key" + did_you_mean(str(key), schema))
    values: dict[str, Any] = {}
    for key, f in schema.items():
        sub = f"{path}.{key}"
        if key not in raw or raw[key] is None:
            if f.default is REQUIRED:
                raise ctx.fail(sub, "required, missing")
            if f.kind == "section" and f.default is None:
                # optional sections resolve to their defaults (all fields optional)
                values[key] = _section(ctx, sub, f.schema or "", {}) if _all_optional(f) else None
            else:
                values[key] = f.default
            continue
        values[key] = _value(ctx, sub, f, raw[key])
    return CLASSES[schema_name](**values)


def _all_optional(f: F) -> bool:
    schema = SCHEMAS[f.schema or ""] if f.schema in SCHEMAS else None
    if schema is None:
        return False
    return all(
        sub.default is not REQUIRED and (sub.kind != "section" or _all_optional(sub))
        for sub in schema.values()
    )


def _deep_merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in over.items():
        if (
            key == "aero"
            and isinstance(value, dict)
            and isinstance(out.get(key), dict)
            and value.get("model", out[key].get("model")) != out[key].get("model")
        ):
            out[key] = copy.deepcopy(value)  # a different aero model replaces the default
        elif isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _set_path(ctx: _Ctx, where: str, raw: dict[str, Any], dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    node = raw
    for part in parts[:-1]:
        nxt = node.get(part)
        if nxt is None:
            nxt = node[part] = {}
        if not isinstance(nxt, dict):
            raise ctx.fail(f"{where}.sweep.{dotted}", f"'{part}' is not a mapping")
        node = nxt
    node[parts[-1]] = value


def _expand(ctx: _Ctx, index: int, raw: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    where = f"runs[{index}]"
    sweep = raw.get("sweep")
    base = {k: v for k, v in raw.items() if k != "sweep"}
    if sweep is None:
        return [(where, base)]
    if not isinstance(sweep, dict) or not sweep:
        raise ctx.fail(f"{where}.sweep", f"expected a mapping of key path to list, found {sweep!r}")
    keys = list(sweep)
    lists = []
    for key in keys:
        values = sweep[key]
        if not isinstance(values, list) or not values:
            raise ctx.fail(f"{where}.sweep.{key}", f"expected a non-empty list, found {values!r}")
        lists.append(values)
    template = base.get("run_id")
    if not isinstance(template, str):
        raise ctx.fail(f"{where}.run_id", f"expected a string, found {template!r}")
    out = []
    for n, combo in enumerate(itertools.product(*lists)):
        run = copy.deepcopy(base)
        names: dict[str, Any] = {}
        for key, value in zip(keys, combo, strict=True):
            _set_path(ctx, where, run, key, value)
            names[key.split(".")[-1]] = value
        if "{" in template:
            try:
                run_id = template.format(**names)
            except (KeyError, ValueError, IndexError) as exc:
                raise ctx.fail(
                    f"{where}.run_id",
                    f"expected placeholders among {sorted(names)}, found {template!r} ({exc})",
                ) from None
        else:
            run_id = f"{template}_{n:03d}"
        run["run_id"] = run_id.replace(" ", "")
        out.append((f"{where}(sweep {n})", run))
    return out


def _check_run(ctx: _Ctx, where: str, run: Any) -> None:
    ftr = run.test_type == "free_to_roll"
    for key in run.meta or {}:
        if key in RESERVED_META[run.test_type]:
            raise ctx.fail(
                f"{where}.meta.{key}", "set by the simulator from the spec, remove it from meta"
            )
    unused = FO_ONLY if ftr else FTR_ONLY
    for name in unused:
        value = getattr(run, name)
        if value is not None and name not in ("initial", "normal_force", "effects"):
            raise ctx.fail(f"{where}.{name}", f"not used for {run.test_type}, found a section")
    if ftr:
        for name in ("rig", "aero"):
            if getattr(run, name) is None:
                raise ctx.fail(f"{where}.{name}", "required for free_to_roll, missing")
        if run.flow.qbar_pa is None:
            raise ctx.fail(f"{where}.flow.qbar_pa", "required for free_to_roll, missing")
        if run.geometry.area_m2 is None:
            raise ctx.fail(f"{where}.geometry.area_m2", "required for free_to_roll, missing")
        if run.verdict is None:
            raise ctx.fail(f"{where}.verdict", "required for free_to_roll (truth), missing")
        vib = run.effects.vibration
        if vib.rms_cl > 0 and vib.frequency_hz >= 0.45 * run.sample_rate_hz:
            raise ctx.fail(
                f"{where}.effects.vibration.frequency_hz",
                f"expected < 0.45 x sample_rate_hz = {0.45 * run.sample_rate_hz:g}, "
                f"found {vib.frequency_hz:g}",
            )
    else:
        for name in FO_ONLY:
            if getattr(run, name) is None:
                raise ctx.fail(f"{where}.{name}", "required for forced_oscillation, missing")
        forcing = run.forcing
        if forcing.type == "sine" and forcing.frequency_hz is None:
            raise ctx.fail(f"{where}.forcing.frequency_hz", "required for sine forcing, missing")
        if forcing.type == "sweep" and forcing.band_hz is None:
            raise ctx.fail(f"{where}.forcing.band_hz", "required for sweep forcing, missing")
        if forcing.type == "sweep" and forcing.frequency_hz is not None:
            raise ctx.fail(f"{where}.forcing.frequency_hz", "not used for sweep forcing, found one")
        if forcing.type == "sine" and forcing.band_hz is not None:
            raise ctx.fail(f"{where}.forcing.band_hz", "not used for sine forcing, found one")
        top = forcing.frequency_hz if forcing.type == "sine" else forcing.band_hz[1]
        if top >= 0.45 * run.sample_rate_hz:
            raise ctx.fail(
                f"{where}.forcing",
                f"expected frequencies < 0.45 x sample_rate_hz = {0.45 * run.sample_rate_hz:g}, "
                f"found {top:g} Hz",
            )


def parse_spec(data: Any, source: str) -> list[Any]:
    """Validate a loaded spec mapping; return the expanded list of run specs."""
    ctx = _Ctx(source)
    if not isinstance(data, dict):
        raise ctx.fail("spec", f"expected a mapping with 'runs', found {type(data).__name__}")
    for key in data:
        if key not in SCHEMAS["top"]:
            raise ctx.fail(str(key), "unknown key" + did_you_mean(str(key), SCHEMAS["top"]))
    defaults = data.get("defaults") or {}
    if not isinstance(defaults, dict):
        raise ctx.fail("defaults", f"expected a mapping, found {defaults!r}")
    if "sweep" in defaults:
        raise ctx.fail("defaults.sweep", "sweeps belong to runs, found one in defaults")
    runs = data.get("runs")
    if not isinstance(runs, list) or not runs:
        raise ctx.fail("runs", f"expected a non-empty list of runs, found {runs!r}")
    out = []
    seen: dict[str, str] = {}
    for i, raw in enumerate(runs):
        if not isinstance(raw, dict):
            raise ctx.fail(f"runs[{i}]", f"expected a mapping, found {raw!r}")
        test_type = raw.get("test_type", defaults.get("test_type"))
        other = FO_ONLY if test_type == "free_to_roll" else FTR_ONLY
        # sections of the other test type given only in defaults do not apply here
        base = {k: v for k, v in defaults.items() if k not in other or k in raw}
        merged = _deep_merge(base, raw)
        for where, expanded in _expand(ctx, i, merged):
            run = _section(ctx, where, "run", expanded)
            _check_run(ctx, where, run)
            if run.run_id in seen:
                raise ctx.fail(
                    f"{where}.run_id", f"expected a unique id, found {run.run_id!r} again"
                )
            if any(c in run.run_id for c in "/\\") or run.run_id.startswith("."):
                raise ctx.fail(f"{where}.run_id", f"expected a file stem, found {run.run_id!r}")
            seen[run.run_id] = where
            out.append(run)
    return out


def load_spec(path: str | Path) -> list[Any]:
    """Read and validate a spec file; return the expanded run specs."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{source}: spec: expected a readable file, found none") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{source}: {yaml_syntax_error(exc)}") from None
    return parse_spec(data, source)


def spec_to_dict(obj: Any) -> Any:
    """Plain-Python view of a (nested) spec dataclass, for truth files."""
    return plain(obj)
