"""A ``columns:`` map suggested for a file without run-file column names (``rollpipe inspect``).

Each source column is matched to a run-file column by its name (tokens such as ``roll``,
``alpha``, ``croll``, after a unit suffix like ``_d``, ``_deg``, ``_rad``, ``_psf`` is
split off) and checked against its values: a time increases; an angle whose values stay
in [-pi, pi] and whose name does not say degrees is taken for radians; a rolling moment
beyond the coefficient range is taken for N m. A suggestion is a starting point to
check, never applied by itself.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
import pandas as pd

#: run-file column -> name stems that mean it (after the unit suffix is split off)
HINTS: dict[str, tuple[str, ...]] = {
    "time_s": ("time", "t", "tsec", "tempo", "zeit", "timestamp"),
    "phi_deg": ("phi", "roll", "rollangle", "bank", "phi_enc", "encoder"),
    "theta_deg": ("theta", "thet", "pitch", "pitchangle", "sting"),
    "alpha_deg": ("alpha", "alph", "aoa", "alfa"),
    "beta_deg": ("beta", "sideslip", "aos", "ss"),
    "cl": ("cl", "croll", "c_l", "cll", "rollmoment", "rolling", "mx", "l"),
    "cm": ("cm", "cpitch", "c_m", "pitchmoment", "my"),
    "cn": ("cn", "cyaw", "c_n", "yawmoment", "mz"),
    "cy": ("cy", "cside", "c_y", "sideforce"),
    "cnorm": ("cnorm", "cz", "cnormal", "normal"),
    "caxial": ("caxial", "cx", "ca", "axial"),
    "normal_force_n": ("normal_force", "fn", "fz", "normalforce"),
    "mach": ("mach", "ma", "m_inf"),
    "qbar_pa": ("qbar", "q_inf", "qinf", "dynp", "q_dyn"),
}
#: unit suffixes of source names, and the unit they say
SUFFIX_UNITS = {
    "deg": "deg",
    "d": "deg",
    "degrees": "deg",
    "rad": "rad",
    "r": "rad",
    "s": "s",
    "sec": "s",
    "ms": "ms",
    "psf": "psf",
    "pa": "Pa",
    "kpa": "kPa",
    "n": "N",
    "nm": "N m",
}
_RATE_WORDS = ("rate", "dot", "dps", "rps", "vel", "speed")
_ANGLES = ("phi_deg", "theta_deg", "alpha_deg", "beta_deg")


@dataclass(frozen=True)
class Suggestion:
    """One suggested entry: source column -> run-file column [in unit], and why."""

    source: str
    column: str
    unit: str | None
    why: str

    def yaml(self) -> str:
        """The entry as a line of the config's ``columns:`` mapping."""
        key = self.source if re.fullmatch(r"[A-Za-z_][\w.-]*", self.source) else repr(self.source)
        if self.unit is None:
            return f"  {key}: {self.column}"
        return f"  {key}: {{column: {self.column}, unit: {self.unit}}}"


def _split(name: str) -> tuple[str, str | None]:
    """``"Roll_rad"`` -> ``("roll", "rad")``; ``"alph_d"`` -> ``("alph", "deg")``."""
    text = name.strip().lower()
    text = re.sub(r"[\s\[\]()]+", "_", text).strip("_")
    parts = text.rsplit("_", 1)
    if len(parts) == 2 and parts[1] in SUFFIX_UNITS and parts[0]:
        return parts[0], SUFFIX_UNITS[parts[1]]
    return text, None


def _name_score(stem: str, target: str) -> float:
    """3: the name is a hint; 2: it starts with one (3 letters or more); 0: no match."""
    hints = HINTS[target]
    if stem in hints or stem == target:
        return 3.0
    if any(len(h) >= 3 and stem.startswith(h) for h in hints):
        return 2.0
    return 0.0


def _values(col: pd.Series) -> np.ndarray | None:
    values = pd.to_numeric(col.replace("", None), errors="coerce").to_numpy(dtype=float)
    finite = values[np.isfinite(values)]
    return finite if finite.size >= 2 else None


def _unit_for(target: str, said: str | None, v: np.ndarray) -> tuple[str | None, str]:
    """The unit to give ``target`` (``None``: already the run file's) and the reason."""
    lo, hi = float(np.min(v)), float(np.max(v))
    span = f"values in [{lo:.4g}, {hi:.4g}]"
    if target in _ANGLES:
        if said == "rad":
            return "rad", f"the name says radians; {span}"
        if said == "deg":
            return None, f"the name says degrees; {span}"
        if max(abs(lo), abs(hi)) <= math.pi + 1e-6 and hi - lo > 0:
            return "rad", f"{span}, within [-pi, pi]: radians?"
        return None, f"{span}: degrees"
    if target == "time_s":
        if said == "ms":
            return "ms", f"increasing; the name says ms; {span}"
        step = float(np.median(np.diff(v)))
        if step >= 1.0 and hi - lo > 1e3:
            return "ms", f"increasing, median step {step:.4g}: milliseconds?"
        return None, f"increasing, median step {step:.4g} s"
    if target in ("cl", "cn"):
        if said == "N m" or max(abs(lo), abs(hi)) > 1.0:
            return "N m", f"{span}, beyond a coefficient: a moment in N m?"
        return None, f"{span}: a coefficient"
    if target == "qbar_pa" and said not in (None, "Pa"):
        return said, f"the name says {said}; {span}"
    return None, span


def suggest_columns(frame: pd.DataFrame) -> list[Suggestion]:
    """A suggested ``columns:`` map for ``frame``'s columns that are not run-file names."""
    present = {str(c) for c in frame.columns}
    candidates = []
    for name in frame.columns:
        name = str(name)
        if name in HINTS:
            continue
        stem, said = _split(name)
        if any(w in stem for w in _RATE_WORDS):
            continue
        v = _values(frame[name])
        if v is None:
            continue
        for target in HINTS:
            if target in present:
                continue
            score = _name_score(stem, target)
            if score == 0:
                continue
            if target == "time_s" and not np.all(np.diff(v) > 0):
                continue
            if target in _ANGLES and np.max(np.abs(v)) > 360:
                continue
            candidates.append((score, name, target, said, v))
    chosen: list[Suggestion] = []
    used_src: set[str] = set()
    used_dst: set[str] = set()
    for _score, name, target, said, v in sorted(candidates, key=lambda c: -c[0]):
        if name in used_src or target in used_dst:
            continue
        unit, why = _unit_for(target, said, v)
        if name == target and unit is None:
            continue
        chosen.append(Suggestion(name, target, unit, f"name {name!r}; {why}"))
        used_src.add(name)
        used_dst.add(target)
    order = {n: i for i, n in enumerate(map(str, frame.columns))}
    return sorted(chosen, key=lambda s: order[s.source])
