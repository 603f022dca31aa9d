"""Run metadata schema (docs/RUN_FORMAT.md, "Metadata keys"), its validation, and the
safe loading of metadata YAML."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import yaml

from rollpipe.errors import RunDataError, yaml_syntax_error

TEST_TYPES = ("free_to_roll", "forced_oscillation")
MOTIONS = ("roll", "pitch", "yaw", "sway")
FORCINGS = ("sine", "sweep")


@dataclass(frozen=True)
class Key:
    """One metadata key: type, requirement per test type, and value range."""

    name: str
    kind: str  # "str", "num", "band"
    required_for: tuple[str, ...] = ()
    minimum: float | None = None  # inclusive
    positive: bool = False  # strictly > 0
    choices: tuple[str, ...] = ()
    maximum: float | None = None  # inclusive: beyond it no tunnel run (docs/RUN_RULES.md)
    within: tuple[float, float] | None = None  # open interval


FTR = ("free_to_roll",)
FO = ("forced_oscillation",)
BOTH = TEST_TYPES

KEYS: dict[str, Key] = {
    k.name: k
    for k in [
        Key("run_id", "str", BOTH),
        Key("test_type", "str", BOTH, choices=TEST_TYPES),
        Key("model", "str"),
        Key("le_flap_deg", "num", within=(-90.0, 90.0)),
        Key("te_flap_deg", "num", within=(-90.0, 90.0)),
        Key("aileron_deg", "num", within=(-90.0, 90.0)),
        Key("mach", "num", BOTH, minimum=0.0, maximum=10.0),
        Key("qbar_pa", "num", FTR, positive=True, maximum=1e7),
        Key("velocity_mps", "num", BOTH, positive=True, maximum=1e4),
        Key("span_m", "num", BOTH, positive=True, maximum=100.0),
        Key("area_m2", "num", FTR, positive=True, maximum=1e3),
        Key("ixx_kgm2", "num", FTR, positive=True, maximum=1e5),
        Key("theta_deg", "num", FTR, within=(-90.0, 90.0)),
        Key("weight_n", "num", minimum=0.0, maximum=1e6),
        Key("counterweight_n", "num", minimum=0.0, maximum=1e6),
        Key("bearing_radius_m", "num", minimum=0.0, maximum=1.0),
        Key("bearing_mu", "num", minimum=0.0, maximum=1.0),
        Key("roll_stop_deg", "num", positive=True, maximum=180.0),
        Key("reynolds", "num", minimum=0.0, maximum=1e10),
        Key("series_id", "str"),
        Key("tare_run", "str"),
        Key("motion", "str", FO, choices=MOTIONS),
        Key("motion_variable", "str", FO),
        Key("response", "str", FO),
        Key("forcing", "str", FO, choices=FORCINGS),
        Key("frequency_hz", "num", positive=True, maximum=1e3),
        Key("amplitude_deg", "num", positive=True, maximum=90.0),
        Key("frequency_band_hz", "band"),
        Key("alpha_deg", "num", FO, minimum=-90.0, maximum=90.0),
        Key("sample_rate_hz", "num", positive=True, maximum=1e6),
    ]
}


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def validate_metadata(
    meta: Any, source: str, stem: str | None = None, sources: dict[str, str] | None = None
) -> dict[str, Any]:
    """Check a run's metadata mapping against docs/RUN_FORMAT.md; return a normalised copy.

    Numbers become ``float``; unknown keys are kept. Raises :class:`RunDataError`
    naming ``source`` (or the key's own origin in ``sources``: a sidecar, a run-log
    line, ``meta_defaults``) and the key, with what was expected and what was found.
    """
    sources = sources or {}
    if not isinstance(meta, dict):
        raise RunDataError(
            f"{source}: metadata: expected a mapping of keys, found {type(meta).__name__}"
        )
    out = dict(meta)
    test_type = meta.get("test_type")
    if test_type is None:
        raise RunDataError(f"{source}: key 'test_type': required, missing")
    if test_type not in TEST_TYPES:
        raise RunDataError(
            f"{sources.get('test_type', source)}: key 'test_type': expected one of {', '.join(TEST_TYPES)}, "
            f"found {test_type!r}"
        )
    for key in KEYS.values():
        if key.name not in meta or meta[key.name] is None:
            if test_type in key.required_for:
                raise RunDataError(f"{source}: key '{key.name}': required for {test_type}, missing")
            continue
        value = meta[key.name]
        where = f"{sources.get(key.name, source)}: key '{key.name}'"
        if key.kind == "str":
            if isinstance(value, bool) or not isinstance(value, str | int | float):
                raise RunDataError(f"{where}: expected a string, found {value!r}")
            value = str(value)
            if key.choices and value not in key.choices:
                raise RunDataError(
                    f"{where}: expected one of {', '.join(key.choices)}, found {value!r}"
                )
        elif key.kind == "num":
            if not _is_number(value):
                raise RunDataError(f"{where}: expected a number, found {value!r}")
            value = float(value)
            if key.positive and value <= 0:
                raise RunDataError(f"{where}: expected a number > 0, found {value:g}")
            if key.minimum is not None and value < key.minimum:
                raise RunDataError(
                    f"{where}: expected a number >= {key.minimum:g}, found {value:g}"
                )
            if key.maximum is not None and value > key.maximum:
                raise RunDataError(
                    f"{where}: expected a number <= {key.maximum:g} (docs/RUN_RULES.md), "
                    f"found {value:g}"
                )
            if key.within is not None and not key.within[0] < value < key.within[1]:
                lo, hi = key.within
                raise RunDataError(
                    f"{where}: expected a number in ({lo:g}, {hi:g}) (docs/RUN_RULES.md), "
                    f"found {value:g}"
                )
        elif key.kind == "band":
            ok = (
                isinstance(value, list | tuple)
                and len(value) == 2
                and all(_is_number(v) for v in value)
                and 0 <= value[0] < value[1]
            )
            if not ok:
                raise RunDataError(
                    f"{where}: expected [lo, hi] in Hz with 0 <= lo < hi, found {value!r}"
                )
            value = [float(value[0]), float(value[1])]
        out[key.name] = value
    if stem is not None and out["run_id"] != stem:
        raise RunDataError(
            f"{source}: key 'run_id': expected the file stem {stem!r}, found {out['run_id']!r}"
        )
    if test_type == "forced_oscillation" and out["forcing"] == "sine":
        for name in ("frequency_hz",):
            if name not in out:
                raise RunDataError(f"{source}: key '{name}': required for sine forcing, missing")
    return out


#: Most values (counted as expanded by YAML aliases) a metadata mapping may hold.
MAX_META_NODES = 10_000


def _too_big(obj: Any, budget: int) -> bool:
    """Whether ``obj`` holds more than ``budget`` values, aliases expanded (stops early)."""
    stack, seen = [obj], 0
    while stack:
        item = stack.pop()
        seen += 1
        if seen > budget:
            return True
        if isinstance(item, dict):
            stack.extend(item.keys())
            stack.extend(item.values())
        elif isinstance(item, list | tuple):
            stack.extend(item)
    return False


def load_yaml_text(text: str, source: str) -> Any:
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise RunDataError(f"{source}: {yaml_syntax_error(exc)}") from None
    except RecursionError:
        raise RunDataError(
            f"{source}: metadata: expected plain keys and values, found nesting too deep to read"
        ) from None
    if _too_big(data, MAX_META_NODES):
        raise RunDataError(
            f"{source}: metadata: expected at most {MAX_META_NODES} values, found more "
            "(YAML aliases expanding?)"
        )
    return data
