"""Units of a source column and their conversion to rollpipe's run-file units.

The canonical unit of a run-file column is in its name (docs/RUN_FORMAT.md): ``_deg``
degrees, ``_s`` seconds, ``_n`` newtons, ``_pa`` pascals, ... A config's ``columns:``
map may say a source column is in another unit (``Roll: {column: phi_deg, unit:
rad}``); :func:`unit_factor` gives the factor to the canonical unit, and moments or
forces given in N m or N become coefficients with the dynamic pressure, the reference
area and span of the run (:func:`to_coefficient`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: what a unit is called when there is none (a coefficient, a Mach number)
COEFFICIENT = "coefficient"
_DIMENSIONLESS = {"coefficient": 1.0, "-": 1.0, "1": 1.0, "": 1.0, "none": 1.0}

_ANGLE_DEG = {"deg": 1.0, "degree": 1.0, "degrees": 1.0, "rad": 180.0 / math.pi, "radian": 180.0 / math.pi, "radians": 180.0 / math.pi}  # fmt: skip
_ANGLE_RAD = {k: v * math.pi / 180.0 for k, v in _ANGLE_DEG.items()}
_RATE_DEG = {"deg/s": 1.0, "dps": 1.0, "rad/s": 180.0 / math.pi, "rps": 180.0 / math.pi}
_RATE_RAD = {k: v * math.pi / 180.0 for k, v in _RATE_DEG.items()}
_TIME = {"s": 1.0, "sec": 1.0, "ms": 1e-3, "us": 1e-6, "min": 60.0}
_FREQ = {"hz": 1.0, "khz": 1e3}
_FORCE = {"n": 1.0, "kn": 1e3, "lbf": 4.4482216152605}
_MOMENT = {"nm": 1.0, "ftlbf": 1.3558179483314004, "lbfft": 1.3558179483314004, "inlbf": 0.1129848290276167, "lbfin": 0.1129848290276167}  # fmt: skip
_PRESSURE = {"pa": 1.0, "kpa": 1e3, "bar": 1e5, "psf": 47.88025898033584, "psi": 6894.757293168361}  # fmt: skip
_SPEED = {"m/s": 1.0, "mps": 1.0, "ft/s": 0.3048, "fps": 0.3048, "km/h": 1 / 3.6, "kn": 1852 / 3600, "kt": 1852 / 3600}  # fmt: skip
_LENGTH = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "ft": 0.3048, "in": 0.0254}

#: rolling and yawing moment coefficients: reference length the span ``b``
MOMENT_COEFFICIENTS = ("cl", "cn")
#: force coefficients: ``F / (qbar S)``
FORCE_COEFFICIENTS = ("cy", "cnorm", "caxial")


@dataclass(frozen=True)
class UnitKind:
    """What a canonical column measures: its unit, and the units it may be given in."""

    quantity: str
    canonical: str
    factors: dict[str, float]
    #: a moment (``"moment"``) or force (``"force"``) that becomes a coefficient
    dimensional: str = ""


def normalise_unit(unit: str) -> str:
    """``"N m"``, ``"N·m"``, ``"N*m"`` -> ``"nm"``; ``"°/s"`` -> ``"deg/s"``."""
    text = str(unit).strip().lower().replace("°", "deg")
    for ch in (" ", "·", "*", ".", "_"):
        text = text.replace(ch, "")
    return text.replace("-", "") if text != "-" else text


def unit_kind(column: str) -> UnitKind | None:
    """The kind of the canonical column ``column`` from its name; ``None``: no unit known."""
    name = column.lower()
    if name in MOMENT_COEFFICIENTS:
        return UnitKind("moment coefficient", COEFFICIENT, _DIMENSIONLESS | _MOMENT, "moment")
    if name in FORCE_COEFFICIENTS:
        return UnitKind("force coefficient", COEFFICIENT, _DIMENSIONLESS | _FORCE, "force")
    if name == "cm":  # its reference length, the chord, is no metadata key: no N m
        return UnitKind("pitching-moment coefficient", COEFFICIENT, dict(_DIMENSIONLESS))
    if name == "mach":
        return UnitKind("Mach number", COEFFICIENT, dict(_DIMENSIONLESS))
    suffixes = [
        ("_rad_s", UnitKind("angular rate", "rad/s", _RATE_RAD)),
        ("_deg_s", UnitKind("angular rate", "deg/s", _RATE_DEG)),
        ("_dps", UnitKind("angular rate", "deg/s", _RATE_DEG)),
        ("_deg", UnitKind("angle", "deg", _ANGLE_DEG)),
        ("_rad", UnitKind("angle", "rad", _ANGLE_RAD)),
        ("_hz", UnitKind("frequency", "Hz", _FREQ)),
        ("_mps", UnitKind("speed", "m/s", _SPEED)),
        ("_pa", UnitKind("pressure", "Pa", _PRESSURE)),
        ("_nm", UnitKind("moment", "N m", _MOMENT)),
        ("_n", UnitKind("force", "N", _FORCE)),
        ("_m", UnitKind("length", "m", _LENGTH)),
        ("_s", UnitKind("time", "s", _TIME)),
    ]
    for suffix, kind in suffixes:
        if name.endswith(suffix):
            return kind
    return None


def unit_names(kind: UnitKind) -> str:
    """The units ``kind`` accepts, for messages (``deg, rad``)."""
    shown = {
        "nm": "N m",
        "ftlbf": "ft lbf",
        "inlbf": "in lbf",
        "n": "N",
        "kn": "kN" if kind.quantity != "speed" else "kn",
        "pa": "Pa",
        "kpa": "kPa",
        "hz": "Hz",
        "khz": "kHz",
    }
    skip = {"", "-", "1", "none", "degree", "degrees", "radian", "radians", "dps", "rps"}
    skip |= {"lbfft", "lbfin", "mps", "fps", "kt", "sec"}
    names = [shown.get(u, u) for u in kind.factors if u not in skip]
    return ", ".join(names) or COEFFICIENT


def unit_factor(column: str, unit: str) -> tuple[float | None, str | None]:
    """``(factor, None)``: multiply the source by ``factor`` for ``column``'s canonical
    unit (``None`` factor: a moment or force to divide by ``qbar S [b]``);
    ``(None, message)`` when the unit does not fit the column."""
    kind = unit_kind(column)
    if kind is None:
        return None, (
            f"expected a column whose unit rollpipe knows (a coefficient, or a name ending "
            f"in _deg, _rad, _deg_s, _rad_s, _s, _hz, _n, _nm, _pa, _mps, _m) to give a unit "
            f"for, found {column!r}"
        )
    key = normalise_unit(unit)
    if key not in kind.factors:
        return None, (
            f"expected a unit of {kind.quantity} for {column} ({unit_names(kind)}), found {unit!r}"
        )
    if kind.dimensional and key not in _DIMENSIONLESS:
        return None, None
    return kind.factors[key], None


def si_factor(column: str, unit: str) -> float:
    """The SI factor of a moment (to N m) or force (to N) given for a coefficient."""
    kind = unit_kind(column)
    assert kind is not None and kind.dimensional
    return (_MOMENT if kind.dimensional == "moment" else _FORCE)[normalise_unit(unit)]


def to_coefficient(
    values_si: np.ndarray,
    qbar_pa: np.ndarray | float,
    area_m2: float,
    span_m: float | None = None,
) -> np.ndarray:
    """Moment ``L`` [N m] to ``L / (qbar S b)``, or force ``F`` [N] to ``F / (qbar S)``.

    Parameters
    ----------
    values_si : array
        Moment [N m] (with ``span_m``) or force [N] (without).
    qbar_pa : array or float
        Dynamic pressure [Pa], per sample or one value.
    area_m2 : float
        Reference area ``S`` [m^2].
    span_m : float, optional
        Reference span ``b`` [m]; give it for a moment.

    Examples
    --------
    >>> float(to_coefficient(np.array([10.0]), 100.0, 0.5, 2.0)[0])
    0.1
    """
    ref = np.asarray(qbar_pa, dtype=float) * float(area_m2)
    if span_m is not None:
        ref = ref * float(span_m)
    return np.asarray(values_si, dtype=float) / ref
