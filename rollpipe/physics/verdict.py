"""The verdict of a free-to-roll run from what it did: a pure diagnosis on arrays.

The rules (DOMAIN.md precedence, thresholds from the classify stage's config) are
documented in :mod:`rollpipe.stages.classify`, which words the evidence. Angles in
degrees, times in seconds.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from rollpipe.physics import motion, spectral, wingdrop

#: the verdicts, in the order of precedence
VERDICTS = ("divergent", "wing_drop", "wing_rock", "roll_off", "stable")


class Thresholds(Protocol):
    """The classify stage's settings the diagnosis reads (``ClassifyConfig``)."""

    swing_delta_deg: float
    window_s: float
    dwell_s: float
    well_bandwidth_deg: float
    drop_min_deg: float
    settle_s: float
    barrier_max_dip: float
    wing_rock_min_amp_deg: float
    wing_rock_max_cv: float
    min_cycles: int
    growth_factor: float
    roll_off_min_deg: float
    stop_margin_deg: float
    k_n_se: float
    small_cl: float
    merge_s: float


#: the names of :class:`Thresholds` (what classify writes as ``verdict_thresholds``)
THRESHOLD_NAMES = tuple(Thresholds.__annotations__)


@dataclass(frozen=True)
class SavedThresholds:
    """:class:`Thresholds` from their saved values (classify's ``verdict_thresholds``)."""

    values: Mapping[str, Any]

    def __getattr__(self, name: str) -> Any:
        try:
            return self.values[name]
        except KeyError as exc:
            raise AttributeError(name) from exc


@dataclass
class Diagnosis:
    """What a run did, what that makes it, and the numbers behind it."""

    verdict: str  #: one of :data:`VERDICTS`
    event: NDArray[np.bool_]  #: per sample: within a departure (barrier crossing to commit)
    paper: NDArray[np.bool_]  #: per sample: the paper's wing-drop criterion holds
    departures: list[motion.Departure]  #: committed well-to-well moves
    well_levels_deg: NDArray[np.float64]  #: roll wells found, ascending
    well_barriers_deg: NDArray[np.float64]  #: the barrier between each pair of wells
    wing_drop_times_paper_s: list[float]  #: instants of the paper's criterion [s]
    swing_amplitude_second_half_deg: float  #: median swing amplitude, second half
    swing_count_second_half: int
    swing_frequency_hz: float  #: of the second half's swings
    amplitude_cv: float  #: coefficient of variation of the second half's amplitudes
    half_period_cv: float
    envelope_growth_1_s: float  #: swing envelope growth rate (up to the stop, if reached)
    envelope_growth_se_1_s: float
    mean_roll_second_half_deg: float
    std_roll_second_half_deg: float
    max_abs_roll_deg: float
    roll_stop_deg: float | None  #: the rig's roll stop from the metadata
    reached_stop: bool
    ended_growing: bool  #: the record ends while the swings still grow (cut, not settled)
    grown_amplitudes_deg: list[float]  #: swings that took the run to the stop (divergent)
    k_computed: bool  #: a stiffness K was at hand (derivatives stage)
    k_sign_of_run: float
    k_against_fraction: float | None
    k_against_at_departures: list[int]  #: points with K against the run, per departure
    damping_near_level: float | None = None  #: wing rock: median damping_total near level
    damping_at_extremes: float | None = None  #: ... and near the extremes
    spectral: dict[str, float] = field(default_factory=dict)  #: stable: resonance fit
    model_medians: tuple[float, float] | None = None  #: stable: median K, damping_total
    #: stable and stationary (turbulence-driven, not a decay): where that stretch starts [s]
    stationary_from_s: float | None = None

    def scalars(self) -> dict[str, Any]:
        """The classify stage's scalars (verdict table and artifact), evidence aside."""
        wr = self.verdict == "wing_rock"
        return {
            "verdict": self.verdict,
            "wing_drop_times_s": [round(d.t_s, 4) for d in self.departures]
            if self.verdict == "wing_drop"
            else [],
            "wing_drop_times_paper_s": [round(x, 4) for x in self.wing_drop_times_paper_s],
            "wing_drop_levels_deg": [
                [round(d.from_level, 3), round(d.to_level, 3)] for d in self.departures
            ],
            "wing_drop_peaks_deg": [round(d.peak, 3) for d in self.departures],
            "lco_amplitude_deg": self.swing_amplitude_second_half_deg if wr else None,
            "lco_frequency_hz": self.swing_frequency_hz if wr else None,
            "swing_amplitude_second_half_deg": self.swing_amplitude_second_half_deg,
            "swing_count_second_half": self.swing_count_second_half,
            "envelope_growth_1_s": self.envelope_growth_1_s,
            "envelope_growth_se_1_s": self.envelope_growth_se_1_s,
            "mean_roll_second_half_deg": self.mean_roll_second_half_deg,
            "max_abs_roll_deg": self.max_abs_roll_deg,
            "well_levels_deg": [round(float(v), 3) for v in self.well_levels_deg],
            "well_barriers_deg": [round(float(v), 3) for v in self.well_barriers_deg],
            "k_sign_of_run": self.k_sign_of_run,
            "k_against_fraction": self.k_against_fraction,
            "k_against_at_departures": self.k_against_at_departures,
            **(self.spectral if self.verdict == "stable" else {}),
        }


def _cv(x: np.ndarray) -> float:
    m = float(np.mean(x)) if x.size else 0.0
    return float(np.std(x) / m) if m > 0 else math.inf


def diagnose(
    time_s: NDArray[np.float64],
    phi_rad: NDArray[np.float64],
    meta: Mapping[str, Any],
    cfg: Thresholds,
    *,
    stiffness_k: NDArray[np.float64] | None = None,
    stiffness_k_se: NDArray[np.float64] | None = None,
    partials: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None = None,
    damping_total: NDArray[np.float64] | None = None,
) -> Diagnosis:
    """Diagnose one run (rules: :mod:`rollpipe.stages.classify`).

    Parameters
    ----------
    time_s, phi_rad : ndarray
        Time [s] and roll angle [rad] (the encoder's).
    meta : mapping
        Run metadata: ``roll_stop_deg`` (optional) and, for the spectral check of a
        stable run, ``ixx_kgm2, qbar_pa, area_m2, span_m, velocity_mps``.
    cfg : Thresholds
        The classify stage's settings.
    stiffness_k, stiffness_k_se : ndarray, optional
        Path stiffness ``K = -dcl_dphi_total`` and its standard error (derivatives).
    partials : tuple of ndarray, optional
        ``c_phi, dcl_alphaphi, dcl_phi`` for the paper's criterion.
    damping_total : ndarray, optional
        Total roll damping along the run (derivatives).
    """
    t = np.asarray(time_s, dtype=float)
    phi_rad = np.asarray(phi_rad, dtype=float)
    phi = np.rad2deg(phi_rad)
    duration = float(t[-1] - t[0])
    t_mid = float(t[0] + 0.5 * duration)
    second = t >= t_mid

    sw_all = motion.swings(t, phi, cfg.swing_delta_deg)
    sw = sw_all.select(sw_all.t >= t_mid)
    growth, growth_se = motion.envelope_growth(sw)
    growth_all, growth_all_se = motion.envelope_growth(sw_all)
    amp2 = sw.amplitude_median
    period = sw_all.period_s
    window = max(cfg.window_s, 2.0 * period) if math.isfinite(period) else cfg.window_s
    window = min(window, max(cfg.window_s, 0.25 * duration))
    dt = float(np.median(np.diff(t)))
    phi_avg = motion.moving_average(phi, max(1, int(round(window / dt))))
    wells = motion.find_wells(
        phi_avg, dt, cfg.well_bandwidth_deg, cfg.dwell_s, cfg.drop_min_deg, cfg.barrier_max_dip
    )
    # a departure must settle in the new well (a swing past the barrier that comes back
    # within settle_s is an excursion)
    settle_n = int(round(cfg.settle_s / dt))
    deps = motion.well_events(
        t, phi, wells.levels, wells.barriers, x_commit=phi_avg, settle_n=settle_n
    )
    mean2 = float(np.mean(phi[second]))
    max_abs = float(np.max(np.abs(phi)))

    # what the identified model says (derivatives stage), where it ran
    k = stiffness_k
    k_flags = np.zeros(t.size, dtype=bool)
    k_sign = math.nan
    if k is not None:
        k_flags, k_sign = wingdrop.stiffness_against_run(k, stiffness_k_se, cfg.k_n_se)
    paper = np.zeros(t.size, dtype=bool)
    if partials is not None:
        paper = wingdrop.paper_criterion(*partials, cfg.small_cl)
    paper_times = [a for a, _ in wingdrop.instants(t, paper, cfg.merge_s)]

    event = np.zeros(t.size, dtype=bool)
    k_at_event = []
    for d in deps:
        event[d.leave : d.arrive + 1] = True
        k_at_event.append(int(k_flags[d.leave : d.arrive + 1].sum()))

    stop = meta.get("roll_stop_deg")
    stop = float(stop) if stop is not None else None
    reached_stop = stop is not None and max_abs >= stop - cfg.stop_margin_deg
    grown = sw_all
    if reached_stop:
        # the growth that took it there: swings before the first contact with the stop
        t_stop = float(t[np.argmax(np.abs(phi) >= stop - cfg.stop_margin_deg)])
        grown = sw_all.select(sw_all.t < t_stop)
        growth_all, growth_all_se = motion.envelope_growth(grown)
    grew = math.isfinite(growth_all) and growth_all > 3.0 * growth_all_se and growth_all > 0
    half = 0.5 * duration
    grows_fast = (
        math.isfinite(growth)
        and growth > 3.0 * growth_se
        and math.exp(growth * half) > cfg.growth_factor
    )
    sustained = (
        sw.n >= cfg.min_cycles
        and amp2 >= cfg.wing_rock_min_amp_deg
        and _cv(sw.amplitude) <= cfg.wing_rock_max_cv
        and _cv(sw.half_period) <= cfg.wing_rock_max_cv
        and not (math.isfinite(growth) and math.exp(abs(growth) * half) > cfg.growth_factor)
    )

    ended_growing = _ended_growing(sw_all, t, cfg)
    if (reached_stop and (grew or not deps)) or (
        not reached_stop and (grows_fast or ended_growing)
    ):
        verdict = "divergent"
    elif deps:
        verdict = "wing_drop"
    elif sustained:
        verdict = "wing_rock"
    elif abs(mean2) >= cfg.roll_off_min_deg and abs(mean2) > amp2:
        verdict = "roll_off"
    else:
        verdict = "stable"

    d = Diagnosis(
        verdict=verdict,
        event=event,
        paper=paper,
        departures=list(deps),
        well_levels_deg=wells.levels,
        well_barriers_deg=wells.barriers,
        wing_drop_times_paper_s=paper_times,
        swing_amplitude_second_half_deg=amp2,
        swing_count_second_half=sw.n,
        swing_frequency_hz=sw.frequency_hz,
        amplitude_cv=_cv(sw.amplitude),
        half_period_cv=_cv(sw.half_period),
        envelope_growth_1_s=growth_all,
        envelope_growth_se_1_s=growth_all_se,
        mean_roll_second_half_deg=mean2,
        std_roll_second_half_deg=float(np.std(phi[second])),
        max_abs_roll_deg=max_abs,
        roll_stop_deg=stop,
        reached_stop=reached_stop,
        ended_growing=ended_growing and not reached_stop,
        grown_amplitudes_deg=[float(a) for a in grown.amplitude],
        k_computed=k is not None,
        k_sign_of_run=k_sign,
        k_against_fraction=float(np.mean(k_flags[np.isfinite(k)])) if k is not None else None,
        k_against_at_departures=k_at_event,
    )
    if verdict == "wing_rock" and damping_total is not None:
        d.damping_near_level, d.damping_at_extremes = _damping_pattern(damping_total, phi, amp2)
    if verdict == "stable":
        # the spectrum's resonance needs a stationary, turbulence-driven record (no decay)
        s1, s2 = float(np.std(phi[~second])), float(np.std(phi[second]))
        if s1 > 0 and 0.5 < s2 / s1 < 2.0:
            d.spectral = spectral_check(t, phi_rad, meta)
            d.stationary_from_s = stationary_start(t, phi)
        if damping_total is not None and k is not None:
            d.model_medians = (float(np.nanmedian(k)), float(np.nanmedian(damping_total)))
    return d


def _ended_growing(sw: motion.Swings, t: NDArray[np.float64], cfg: Thresholds) -> bool:
    """The record ends (recording stopped, safety cut) while the swings still grow.

    True when, over the run, the envelope grew more than ``growth_factor`` at more than
    3 standard errors; the swings of the last quarter of the record (at least the last
    4) still grow at more than 3 standard errors; and the last swing is the run's
    largest (within 10 %) and at least ``wing_rock_min_amp_deg``. A limit cycle has
    settled by the end of its record, a divergence cut short has not: without a roll
    stop reached, this is what tells them apart.
    """
    if sw.n < 4:
        return False
    g_all, g_all_se = motion.envelope_growth(sw)
    span_s = float(sw.t[-1] - sw.t[0])
    if not (
        math.isfinite(g_all)
        and g_all > 3.0 * g_all_se
        and math.exp(g_all * span_s) > cfg.growth_factor
    ):
        return False
    t_last = float(t[-1] - 0.25 * (t[-1] - t[0]))
    last = sw.select(sw.t >= min(t_last, float(sw.t[-4])))
    g_end, g_end_se = motion.envelope_growth(last)
    amp = sw.amplitude
    return bool(
        math.isfinite(g_end)
        and g_end > 3.0 * g_end_se
        and g_end > 0
        and amp[-1] >= 0.9 * float(amp.max())
        and amp[-1] >= cfg.wing_rock_min_amp_deg
    )


def stationary_start(
    t: NDArray[np.float64], x: NDArray[np.float64], window_s: float = 2.0
) -> float:
    """Where a stationary record's release transient has died out [s].

    The first of consecutive ``window_s`` windows whose rms about the second half's
    mean is at most 1.5 times the second half's rms (a release from 10 deg decays into
    the turbulence-driven motion; a record stationary from its start keeps it all); never
    later than the second half's start.
    """
    half = t >= t[0] + 0.5 * (t[-1] - t[0])
    centre = float(np.mean(x[half]))
    ref = float(np.sqrt(np.mean((x[half] - centre) ** 2)))
    start = float(t[0])
    while start + window_s < float(t[half][0]):
        seg = (t >= start) & (t < start + window_s)
        if float(np.sqrt(np.mean((x[seg] - centre) ** 2))) <= 1.5 * ref:
            return start
        start += window_s
    return float(t[half][0])


def spectral_check(t: NDArray, phi_rad: NDArray, meta: Mapping[str, Any]) -> dict[str, float]:
    """Model-free resonance of a turbulence-driven run (:mod:`rollpipe.physics.spectral`),
    as ``spectral_*`` scalars ({} without the rig data or a resonance)."""
    keys = ("ixx_kgm2", "qbar_pa", "area_m2", "span_m", "velocity_mps")
    if any(meta.get(k) is None for k in keys):
        return {}
    res = spectral.resonance_fit(t, phi_rad)
    if res is None:
        return {}
    totals = spectral.rig_totals(res, dict(meta))
    return {
        "spectral_frequency_hz": res.frequency_hz,
        "spectral_zeta": res.zeta,
        "spectral_damping_total": totals["damping_total"],
        "spectral_damping_total_se": totals["damping_total_se"],
        "spectral_stiffness_k": totals["stiffness_k"],
        "spectral_log_amplitude": res.log_amplitude,
    }


def _damping_pattern(
    damping_total: NDArray, phi_deg: NDArray, amp_deg: float
) -> tuple[float | None, float | None]:
    """Median total damping near level and near the extremes (None where too few points)."""
    damp = np.asarray(damping_total, dtype=float)
    ok = np.isfinite(damp)
    dev = np.abs(phi_deg - np.median(phi_deg))
    near, far = ok & (dev < 0.3 * amp_deg), ok & (dev > 0.7 * amp_deg)
    if near.sum() < 10 or far.sum() < 10:
        return None, None
    return float(np.median(damp[near])), float(np.median(damp[far]))
