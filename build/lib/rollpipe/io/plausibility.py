"""Physical plausibility of a run's columns and sampling (docs/RUN_RULES.md).

RUN_FORMAT.md fixes the columns and their units; these rules refuse values no
wind-tunnel run can have: an infinity, a magnitude past any instrument's range, a
rolling-moment coefficient beyond 1, a roll angle beyond what a roll rig can reach, a
pitch attitude at or past +-90 deg, a sampling rate below ten samples per motion
cycle. Each violation is a :class:`RunDataError` of one line naming the file, the
column, what was expected and what was found (the first offending row).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rollpipe.errors import RunDataError

#: Largest magnitude any numeric column may have (beyond it: a unit or parsing accident).
ABSURD = 1e9
#: Roll travel past the metadata roll stop that still counts as the stop [deg] (stop
#: compliance and encoder zero).
STOP_OVERTRAVEL_DEG = 10.0
#: Largest |roll| without a stop [deg]: one turn either way.
MAX_ROLL_DEG = 360.0
#: Fewest samples per cycle of the motion's dominant frequency.
SAMPLES_PER_CYCLE = 10.0
#: Share of the detrended variance the spectral peak must hold to be the motion's
#: frequency (below it the record is noise-like and has no dominant frequency).
PEAK_SHARE = 0.2

#: column -> (lowest, highest, open interval, what it is)
COLUMN_LIMITS: dict[str, tuple[float, float, bool, str]] = {
    "time_s": (-1e6, 1e6, False, "a time within 10^6 s"),
    "theta_deg": (-90.0, 90.0, True, "a pitch attitude"),
    "alpha_deg": (-90.0, 90.0, False, "an angle of attack"),
    "beta_deg": (-90.0, 90.0, False, "a sideslip angle"),
    "cl": (-1.0, 1.0, False, "a rolling-moment coefficient"),
    "cy": (-10.0, 10.0, False, "a force or moment coefficient"),
    "cm": (-10.0, 10.0, False, "a force or moment coefficient"),
    "cn": (-10.0, 10.0, False, "a force or moment coefficient"),
    "cnorm": (-10.0, 10.0, False, "a force or moment coefficient"),
    "caxial": (-10.0, 10.0, False, "a force or moment coefficient"),
    "mach": (0.0, 10.0, False, "a Mach number"),
    "qbar_pa": (0.0, 1e7, False, "a dynamic pressure"),
    "normal_force_n": (-1e6, 1e6, False, "a balance force"),
}


def _row(i: int, path: Path) -> str:
    return f"row {i + 1} (line {i + 2})" if path.suffix.lower() == ".csv" else f"row {i + 1}"


def _interval(lo: float, hi: float, open_: bool) -> str:
    return f"({lo:g}, {hi:g})" if open_ else f"[{lo:g}, {hi:g}]"


def check_values(columns: Mapping[str, np.ndarray], meta: Mapping[str, Any], path: Path) -> None:
    """Refuse infinities and implausible magnitudes in the numeric columns.

    Parameters
    ----------
    columns : mapping of str to ndarray
        The run's columns as read (RUN_FORMAT units: angles [deg], forces [N],
        pressures [Pa]); non-numeric columns are skipped, NaN is missing, not wrong.
    meta : mapping
        The validated metadata (``roll_stop_deg``, ``test_type``).
    path : Path
        The data file, for the message.
    """
    limits = dict(COLUMN_LIMITS)
    stop = meta.get("roll_stop_deg")
    if meta.get("test_type") == "free_to_roll" and stop is not None:
        roll = float(stop) + STOP_OVERTRAVEL_DEG
        limits["phi_deg"] = (-roll, roll, False, f"a roll angle within the roll stop {stop:g} deg")
    else:
        limits["phi_deg"] = (-MAX_ROLL_DEG, MAX_ROLL_DEG, False, "a roll angle a roll rig reaches")
    for name, values in columns.items():
        v = np.asarray(values)
        if not np.issubdtype(v.dtype, np.number):
            continue
        v = v.astype(float)
        inf = np.isinf(v)
        if inf.any():
            i = int(np.flatnonzero(inf)[0])
            raise RunDataError(
                f"{path}: column '{name}': expected finite numbers, found {v[i]:g} at {_row(i, path)}"
            )
        lo, hi, open_, what = limits.get(name, (-ABSURD, ABSURD, False, "a measured value"))
        with np.errstate(invalid="ignore"):
            bad = (v <= lo) | (v >= hi) if open_ else (v < lo) | (v > hi)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise RunDataError(
                f"{path}: column '{name}': expected {what} in {_interval(lo, hi, open_)}, "
                f"found {v[i]:.6g} at {_row(i, path)}"
            )


def dominant_frequency_hz(time_s: np.ndarray, x: np.ndarray) -> float | None:
    """Frequency of the periodogram peak of the detrended ``x`` [Hz], or ``None``.

    ``None`` where the peak (with its two neighbours) holds less than
    :data:`PEAK_SHARE` of the detrended variance, or less than ten times the share
    white noise would put there (``30 / n_bins``): a noise-like record has no motion
    frequency to sample.
    """
    ok = np.isfinite(x)
    t, y = np.asarray(time_s, float)[ok], np.asarray(x, float)[ok]
    if y.size < 16:
        return None
    y = y - np.polyval(np.polyfit(t - t[0], y, 1), t - t[0])
    power = np.abs(np.fft.rfft(y)) ** 2
    power[0] = 0.0
    total = float(power.sum())
    if total <= 0:
        return None
    k = int(np.argmax(power))
    # white noise puts 3 / n_bins of its variance in any three bins: ask ten times that
    share = max(PEAK_SHARE, 30.0 / (power.size - 1))
    if float(power[max(k - 1, 0) : k + 2].sum()) < share * total:
        return None
    dt = float(np.median(np.diff(t)))
    return float(k / (y.size * dt))


def check_sampling(
    time_s: np.ndarray, columns: Mapping[str, np.ndarray], meta: Mapping[str, Any], path: Path
) -> None:
    """Refuse a sampling rate below :data:`SAMPLES_PER_CYCLE` times the motion's frequency.

    The motion's frequency is the metadata's (forced oscillation: ``frequency_hz`` of a
    sine, the top of ``frequency_band_hz`` of a sweep), else the periodogram peak of
    the motion column (``phi_deg`` on the free-to-roll rig, ``motion_variable``).
    """
    rate_hz = 1.0 / float(np.median(np.diff(time_s)))
    motion_col = (
        "phi_deg" if meta.get("test_type") == "free_to_roll" else meta.get("motion_variable")
    )
    found: list[tuple[float, str]] = []
    if meta.get("frequency_hz") is not None:
        found.append((float(meta["frequency_hz"]), "metadata frequency_hz"))
    if meta.get("frequency_band_hz") is not None:
        found.append((float(meta["frequency_band_hz"][1]), "top of metadata frequency_band_hz"))
    if motion_col in columns:
        f = dominant_frequency_hz(time_s, np.asarray(columns[motion_col], dtype=float))
        if f is not None:
            found.append((f, f"dominant frequency of '{motion_col}'"))
    for f_hz, what in found:
        if rate_hz < SAMPLES_PER_CYCLE * f_hz:
            raise RunDataError(
                f"{path}: column 'time_s': expected a sampling rate >= {SAMPLES_PER_CYCLE:g} x "
                f"the motion frequency ({what} {f_hz:.4g} Hz: >= {SAMPLES_PER_CYCLE * f_hz:.4g} Hz), "
                f"found {rate_hz:.4g} Hz"
            )
