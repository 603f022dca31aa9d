"""What a free-to-roll motion does: swings, limit cycle, dwell levels, departures.

Pure functions on a roll-angle history (degrees here: thresholds are read in degrees):

- :func:`turning_points`: extrema with hysteresis ``delta`` (a reversal counts only
  once the signal has come back by ``delta``), so encoder noise and turbulence ripple
  do not make extra swings.
- :func:`swings`: per half-cycle between successive extrema: time, amplitude (half of
  peak-to-valley), mean level and half-period.
- :func:`envelope_growth`: least-squares slope of ``log(amplitude)`` against time
  [1/s] with its standard error: positive grows, negative decays.
- :func:`second_half_summary`: swing amplitude, frequency and mean roll of the
  second half of a record (the settled motion a replay is compared on).
- :func:`find_wells`: the roll wells the run dwelt in, as modes of the density of
  the roll angle averaged over about two swing periods, and the barriers between them
  (the density's minima). :func:`well_events`: committed moves from one well to
  another, timed at the last barrier crossing, the definition the simulator's truth
  uses with the true wells and barriers of its static curve.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


def turning_points(x: NDArray[np.float64], delta: float) -> NDArray[np.int64]:
    """Indices of the alternating extrema of ``x`` with hysteresis ``delta`` (> 0)."""
    x = np.asarray(x, dtype=float)
    if x.size < 3:
        return np.zeros(0, dtype=np.int64)
    out: list[int] = []
    i_ext, direction = 0, 0  # direction: +1 looking for a maximum, -1 for a minimum
    lo_i = hi_i = 0
    for i in range(1, x.size):
        if direction == 0:  # until the first reversal of size delta
            if x[i] > x[hi_i]:
                hi_i = i
            if x[i] < x[lo_i]:
                lo_i = i
            if x[hi_i] - x[i] >= delta:
                out.append(hi_i)
                i_ext, direction = i, -1
            elif x[i] - x[lo_i] >= delta:
                out.append(lo_i)
                i_ext, direction = i, +1
        elif direction == +1:
            if x[i] > x[i_ext]:
                i_ext = i
            elif x[i_ext] - x[i] >= delta:
                out.append(i_ext)
                direction, i_ext = -1, i
        else:
            if x[i] < x[i_ext]:
                i_ext = i
            elif x[i] - x[i_ext] >= delta:
                out.append(i_ext)
                direction, i_ext = +1, i
    idx = np.asarray(out, dtype=np.int64)
    return idx[idx > 0]  # the record's first sample is where it starts, not a reversal


@dataclass(frozen=True)
class Swings:
    """Half-cycles between successive extrema (arrays of equal length)."""

    t: NDArray[np.float64]  #: mid-time of the half-cycle [s]
    amplitude: NDArray[np.float64]  #: half of peak-to-valley [input units]
    level: NDArray[np.float64]  #: mean of the two extrema [input units]
    half_period: NDArray[np.float64]  #: time between the extrema [s]

    @property
    def n(self) -> int:
        return int(self.t.size)

    @property
    def amplitude_median(self) -> float:
        """Median amplitude (0 without swings) [input units]."""
        return float(np.median(self.amplitude)) if self.n else 0.0

    @property
    def period_s(self) -> float:
        """Twice the median half-period (NaN without swings) [s]."""
        return float(2.0 * np.median(self.half_period)) if self.n else math.nan

    @property
    def frequency_hz(self) -> float:
        """``1 / period_s`` (NaN without swings) [Hz]."""
        return float(1.0 / (2.0 * np.median(self.half_period))) if self.n else math.nan

    def select(self, mask: NDArray[np.bool_]) -> Swings:
        """The half-cycles where ``mask`` (over this object's swings) holds."""
        return Swings(self.t[mask], self.amplitude[mask], self.level[mask], self.half_period[mask])


def swings(t: NDArray[np.float64], x: NDArray[np.float64], delta: float) -> Swings:
    """Half-cycles of ``x`` between the extrema of :func:`turning_points`."""
    idx = turning_points(x, delta)
    if idx.size < 2:
        empty = np.zeros(0)
        return Swings(empty, empty, empty, empty)
    xe, te = np.asarray(x)[idx], np.asarray(t)[idx]
    return Swings(
        t=0.5 * (te[1:] + te[:-1]),
        amplitude=0.5 * np.abs(np.diff(xe)),
        level=0.5 * (xe[1:] + xe[:-1]),
        half_period=np.diff(te),
    )


def envelope_growth(sw: Swings) -> tuple[float, float]:
    """Slope of ``log(amplitude)`` on time [1/s] and its standard error (NaN if < 3 swings)."""
    ok = sw.amplitude > 0
    if ok.sum() < 3:
        return float("nan"), float("nan")
    tt, ya = sw.t[ok], np.log(sw.amplitude[ok])
    design = np.column_stack([np.ones(tt.size), tt - tt.mean()])
    coef, *_ = np.linalg.lstsq(design, ya, rcond=None)
    resid = ya - design @ coef
    dof = max(tt.size - 2, 1)
    se = float(np.sqrt(resid @ resid / dof / np.sum((tt - tt.mean()) ** 2)))
    return float(coef[1]), se


def second_half_summary(
    t: NDArray[np.float64], phi_deg: NDArray[np.float64], delta_deg: float = 0.5
) -> dict[str, float]:
    """Swing amplitude, frequency and mean roll over the second half of a record.

    Parameters
    ----------
    t : ndarray
        Time [s], increasing.
    phi_deg : ndarray
        Roll angle [deg].
    delta_deg : float
        Hysteresis of the extrema (:func:`turning_points`) [deg].

    Returns
    -------
    dict
        ``amplitude_deg`` (median swing amplitude, 0 without swings), ``frequency_hz``
        (NaN without swings), ``mean_roll_deg``, all over ``t >= (t0 + t_end) / 2``.
    """
    half = t >= t[0] + 0.5 * (t[-1] - t[0])
    sw = swings(t[half], phi_deg[half], delta_deg)
    return {
        "amplitude_deg": sw.amplitude_median,
        "frequency_hz": sw.frequency_hz,
        "mean_roll_deg": float(np.mean(phi_deg[half])),
    }


def moving_average(x: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """Centred moving average over ``n`` samples (shrinking windows at the ends)."""
    x = np.asarray(x, dtype=float)
    n = max(1, min(int(n), x.size))
    c = np.concatenate([[0.0], np.cumsum(x)])
    half = n // 2
    lo = np.clip(np.arange(x.size) - half, 0, x.size)
    hi = np.clip(np.arange(x.size) - half + n, 0, x.size)
    return (c[hi] - c[lo]) / (hi - lo)


@dataclass(frozen=True)
class Wells:
    """Roll wells found in the averaged roll angle: levels and the barriers between."""

    levels: NDArray[np.float64]  #: well levels, ascending [input units]
    barriers: NDArray[np.float64]  #: one between each pair of neighbouring wells
    time_s: NDArray[np.float64]  #: time spent within ``bandwidth`` of each level [s]


def find_wells(
    x_avg: NDArray[np.float64],
    dt: float,
    bandwidth: float,
    min_time_s: float,
    min_sep: float,
    max_dip: float | None = None,
) -> Wells:
    """Modes of the density of the averaged roll angle that the run dwelt in.

    A Gaussian kernel density (``bandwidth``) of ``x_avg``; its local maxima with at
    least ``min_time_s`` of samples within ``bandwidth`` are wells; wells closer than
    ``min_sep`` merge into the one the run spent more time in. The barrier between
    two neighbouring wells is the density's minimum between them. An averaged limit
    cycle is one mode at its mean, so a wing rock has a single well. With
    ``max_dip`` (in (0, 1)), a well between two others whose barrier to a neighbour
    has a density above ``max_dip`` times the lower of their two peak densities
    merges into that neighbour when the run spent less time in it: a barrier is where
    the motion passes quickly, and a shallow dip in the density of a slow, turbulent
    passage from one well to another is no well of its own. The outermost wells stay
    (a run may start or end in a well it spends little time in).
    """
    x = np.asarray(x_avg, dtype=float)
    x = x[np.isfinite(x)]
    empty = np.zeros(0)
    if x.size < 2 or bandwidth <= 0:
        return Wells(empty, empty, empty)
    lo, hi = float(x.min()) - 3 * bandwidth, float(x.max()) + 3 * bandwidth
    grid = np.arange(lo, hi + 0.1 * bandwidth, 0.1 * bandwidth)
    # binned kernel density: histogram on the grid convolved with the kernel
    hist, _ = np.histogram(x, bins=np.append(grid - 0.05 * bandwidth, grid[-1] + 0.05 * bandwidth))
    kx = np.arange(-40, 41) * 0.1
    dens = np.convolve(hist.astype(float), np.exp(-0.5 * kx**2), mode="same")
    peak = np.flatnonzero((dens[1:-1] > dens[:-2]) & (dens[1:-1] >= dens[2:])) + 1
    levels = [float(grid[i]) for i in peak]
    peak_dens = [float(dens[i]) for i in peak]
    time_near = [float(np.sum(np.abs(x - v) <= bandwidth)) * dt for v in levels]
    keep = [i for i, tn in enumerate(time_near) if tn >= min_time_s]
    levels = [levels[i] for i in keep]
    time_near = [time_near[i] for i in keep]
    peak_dens = [peak_dens[i] for i in keep]

    def barrier(a: float, b: float) -> tuple[float, float]:
        between = (grid >= a) & (grid <= b)
        k = int(np.argmin(dens[between]))
        return float(grid[between][k]), float(dens[between][k])

    def merge(too_close: Callable[[int, int], bool]) -> None:
        merged = True
        while merged and len(levels) > 1:
            merged = False
            for i in range(len(levels) - 1):
                drop = i if time_near[i] < time_near[i + 1] else i + 1
                if too_close(i, drop):
                    del levels[drop], time_near[drop], peak_dens[drop]
                    merged = True
                    break

    merge(lambda i, _: levels[i + 1] - levels[i] < min_sep)
    if max_dip is not None:  # then the shallow interior modes of a slow passage
        merge(
            lambda i, drop: (
                0 < drop < len(levels) - 1
                and barrier(levels[i], levels[i + 1])[1]
                > max_dip * min(peak_dens[i], peak_dens[i + 1])
            )
        )
    barriers = [barrier(a, b)[0] for a, b in zip(levels[:-1], levels[1:], strict=True)]
    return Wells(np.asarray(levels), np.asarray(barriers), np.asarray(time_near))


@dataclass(frozen=True)
class Departure:
    """A committed move from one roll well to another."""

    t_s: float  #: last barrier crossing before the move was committed [s]
    from_level: float
    to_level: float
    leave: int  #: sample index of that barrier crossing
    arrive: int  #: sample index where the move was committed
    peak: float  #: largest excursion towards the new side before the next move


def well_events(
    t: NDArray[np.float64],
    x: NDArray[np.float64],
    wells: NDArray[np.float64],
    barriers: NDArray[np.float64],
    x_commit: NDArray[np.float64] | None = None,
    settle_n: int = 0,
) -> list[Departure]:
    """Well-to-well moves of ``x`` (the simulator's truth uses the same definition).

    A move into well ``j`` is committed when ``x_commit`` (default ``x``; the
    classify stage passes the averaged roll angle) comes within half the
    barrier-to-well distance of well ``j``; its time is the (interpolated) last
    barrier crossing of ``x`` before that.

    Parameters
    ----------
    t, x : ndarray
        Time [s] and the signal (roll angle [deg] or [rad]).
    wells, barriers : ndarray
        Well levels, ascending, and the barrier between each pair (units of ``x``).
    x_commit : ndarray, optional
        The signal whose basin commits a move (default ``x``).
    settle_n : int
        Samples the move must settle for: a commitment counts only if ``x_commit``
        then stays in the new well's basin for ``settle_n`` samples (or to the end of
        the record). A swing past the barrier that returns sooner is an excursion, not
        a move. 0 (the default, the simulator's truth) counts every commitment.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    xc = x if x_commit is None else np.asarray(x_commit, dtype=float)
    wells = np.asarray(wells, dtype=float)
    bars = np.asarray(barriers, dtype=float)
    if wells.size < 2:
        return []
    basin = np.searchsorted(bars, x)
    basin_c = np.searchsorted(bars, xc)
    # last index of the run of equal basin_c through each sample
    change = np.flatnonzero(np.diff(basin_c) != 0)
    run_end = np.append(change, x.size - 1)[np.searchsorted(change, np.arange(x.size))]
    events: list[Departure] = []
    cur = int(basin_c[0])
    last_cross, last_i = float(t[0]), 0
    for i in range(1, x.size):
        b = int(basin[i])
        if b != basin[i - 1]:
            j = min(b, int(basin[i - 1]))  # barrier between basins j and j+1
            y0, y1 = x[i - 1] - bars[j], x[i] - bars[j]
            frac = y0 / (y0 - y1) if y0 != y1 else 0.0
            last_cross, last_i = float(t[i - 1] + frac * (t[i] - t[i - 1])), i - 1
        bc = int(basin_c[i])
        if bc != cur:
            edge = bars[bc - 1] if bc > cur else bars[bc]
            settled = run_end[i] >= min(i + settle_n, x.size - 1)
            if settled and abs(xc[i] - wells[bc]) <= 0.5 * abs(wells[bc] - edge):
                events.append(
                    Departure(last_cross, float(wells[cur]), float(wells[bc]), last_i, i, math.nan)
                )
                cur = bc
    # the largest excursion after each move, until the next one (roll-off size)
    ends = [d.leave for d in events[1:]] + ([x.size] if events else [])
    for k, (d, end) in enumerate(zip(events, ends, strict=True)):
        seg = x[d.leave : end]
        if seg.size:
            peak = float(seg.max() if d.to_level > d.from_level else seg.min())
            events[k] = Departure(d.t_s, d.from_level, d.to_level, d.leave, d.arrive, peak)
    return events
