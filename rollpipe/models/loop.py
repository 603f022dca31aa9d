"""The discrepancy loop's machinery: the baseline replay, the candidates, the held-out gain.

DOMAIN.md, "Simulation, discrepancy and extension"; docs/LOOP.md. The stage
:mod:`rollpipe.stages.discrepancy` drives these pieces and words the verdict:

- :class:`ReplayLoop`: one run's data, the baseline (the fuzzy model of
  ``cl_balance`` in the ideal rig of the metadata), its replay over consecutive
  windows (:mod:`rollpipe.models.replay`), the balance-vs-inertia identity
  (:mod:`rollpipe.physics.identity`) and the extensions of the baseline by one cause;
- :data:`CAUSES` and :func:`candidate_rig`: the rig causes and the rig each one gives;
  :func:`significant`: whether the identity makes a cause a candidate;
- :func:`heldout_score`, :func:`heldout_rig_gain`, :func:`heldout_turbulence_gain`:
  ``gain_pct = 100 (1 - SSE_ext / SSE_base)`` over the windows of held-out time
  blocks (:func:`rollpipe.models.blocks.block_labels`), its standard error from the
  spread over blocks, and the jackknife standard error of the cause's parameter;
- the damping check moved to :mod:`rollpipe.models.loop_check` (session 18).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any, Protocol

import numpy as np
import pandas as pd

from rollpipe.models.blocks import block_labels, block_spread
from rollpipe.models.fuzzy_fitting import fit_fixed, iv_refit
from rollpipe.models.model_derivatives import directional_derivative
from rollpipe.models.replay import TabulatedAero, Window, replay_windows, window_starts
from rollpipe.physics import motion
from rollpipe.physics.derivatives import path_directions
from rollpipe.physics.identity import IdentityFit, identity_at_skew
from rollpipe.physics.rig import RigParams, normal_force_coefficients, rig_from_metadata
from rollpipe.physics.stats import fourier_shift

#: cause -> (identity terms it needs significant, parameter name, identity term of it)
CAUSES = {
    "bearing_friction": (("coulomb", "viscous"), "friction_coulomb_m", "coulomb"),
    "inertia_error": (("inertia",), "ixx_ratio", "inertia"),
    "time_skew": (("skew",), "skew_s", "skew"),
}


class LoopSettings(Protocol):
    """The settings :class:`ReplayLoop` reads.

    The discrepancy stage's config has them (their meaning and units are documented
    there): ``window_periods``, ``min_window_s`` [s], ``n_blocks``, ``cutoff_factor``,
    ``iv_delay_s`` [s], ``t_min`` (a fold's gate).
    """

    window_periods: float
    min_window_s: float
    n_blocks: int
    cutoff_factor: float
    iv_delay_s: float
    t_min: float


def candidate_rig(
    meta: Mapping[str, Any], cause: str | None, value: Mapping[str, float], cn: tuple[float, float]
) -> RigParams:
    """The ideal rig of the metadata, extended by one rig cause.

    Parameters
    ----------
    meta : mapping
        Run metadata (docs/RUN_FORMAT.md keys, :func:`rollpipe.physics.rig.rig_from_metadata`).
    cause : str or None
        ``inertia_error`` (inertia times ``value["inertia"]``), ``bearing_friction``
        (Coulomb ``mu r = value["coulomb"]`` [m] with the radius set to 1 m, viscous
        ``value["viscous"]`` [N m s/rad], both clipped at 0, and the normal force
        ``cn``); anything else gives the ideal rig.
    value : mapping
        Identity estimates per term (:attr:`rollpipe.physics.identity.IdentityFit.value`).
    cn : (float, float)
        ``(CN0 [-], CN_alpha [1/rad])`` of the radial load of the friction rig.
    """
    base = rig_from_metadata(dict(meta))
    if cause == "inertia_error":
        return replace(base, ixx_kgm2=base.ixx_kgm2 * value["inertia"])
    if cause == "bearing_friction":
        return replace(
            base,
            bearing_radius_m=1.0,
            bearing_mu=max(value["coulomb"], 0.0),
            viscous_nms=max(value["viscous"], 0.0),
            cn0=cn[0],
            cn_alpha=cn[1],
        )
    return base


class ReplayLoop:
    """One run's data and its baseline model, shared by every candidate.

    Parameters
    ----------
    frame : DataFrame
        The run after ``fuzzy_fit`` (columns ``time_s``, ``phi_rad``, ``p_rad_s``,
        ``theta_rad``, ``cl_balance``, ``qbar_pa``, the model inputs; optionally
        ``radial_load_n``, ``normal_force_n``, ``alpha_rad``).
    meta : mapping
        Run metadata; ``qbar_pa`` is replaced by the median of the column (the column
        wins over the metadata, docs/RUN_FORMAT.md).
    cfg : LoopSettings
        Window length, blocks, identity corner and IV delay.
    model : FuzzyModel
        The baseline: the fitted model of ``cl_balance``.
    kept : ndarray of bool
        The points the baseline was fitted on (refits use the same).
    nodes : mapping
        The baseline's node positions per input (refits keep them).
    f_dominant_hz : float
        The spectrum's dominant frequency [Hz] (0: unknown); the swings' frequency
        wins when the motion has at least four of them.
    """

    def __init__(
        self,
        frame: pd.DataFrame,
        meta: Mapping[str, Any],
        cfg: LoopSettings,
        model: Any,
        kept: np.ndarray,
        nodes: Mapping[str, Any],
        f_dominant_hz: float,
    ) -> None:
        # the column wins over the metadata (docs/RUN_FORMAT.md): the rig gets the run's median
        qbar = float(np.median(frame["qbar_pa"].to_numpy(dtype=float)))
        meta = {**meta, "qbar_pa": qbar}
        self.frame, self.meta, self.cfg, self.model = frame, meta, cfg, model
        self.names = list(model.feature_names_)
        self.kept = kept
        self.nodes = dict(nodes)
        self.t = frame["time_s"].to_numpy(dtype=float)
        self.phi = frame["phi_rad"].to_numpy(dtype=float)
        self.p = frame["p_rad_s"].to_numpy(dtype=float)
        self.x = frame[self.names].to_numpy(dtype=float)
        self.y = frame["cl_balance"].to_numpy(dtype=float)
        self.dt = float(np.median(np.diff(self.t)))
        # the motion's own frequency (swings), not the spectrum's peak: a run that drops
        # between wells has its peak at the drift, its swings at the oscillation
        sw = motion.swings(self.t, np.rad2deg(self.phi), 0.5)
        f_dom = float(f_dominant_hz or 0.0)
        if sw.n >= 4:
            f_dom = max(f_dom, sw.frequency_hz)
        self.f_dom = f_dom if f_dom > 0 else 1.0
        window = max(cfg.min_window_s, cfg.window_periods / self.f_dom)
        window = min(window, 0.5 * (self.t[-1] - self.t[0]) / cfg.n_blocks)
        #: replay window length [samples] and the windows' first samples
        self.length = max(4, int(round(window / self.dt)))
        self.starts = window_starts(self.t.size, self.dt, self.length * self.dt)
        labels = block_labels(self.t.size, cfg.n_blocks)
        self.block_of_window = [int(labels[s]) for s in self.starts]
        self.labels = labels
        #: ``qbar S b`` per sample [N m]
        self.scale = (
            frame["qbar_pa"].to_numpy(dtype=float) * float(meta["area_m2"]) * float(meta["span_m"])
        )
        self.load = (
            frame["radial_load_n"].to_numpy(dtype=float)
            if "radial_load_n" in frame.columns
            else None
        )
        #: (CN0, CN_alpha) of the balance normal force, for the friction rig (0, 0 without it)
        self.cn = (
            normal_force_coefficients(
                frame["normal_force_n"].to_numpy(dtype=float),
                frame["qbar_pa"].to_numpy(dtype=float),
                float(meta["area_m2"]),
                frame["alpha_rad"].to_numpy(dtype=float),
            )
            if "normal_force_n" in frame.columns
            else (0.0, 0.0)
        )
        self.base_aero = self.tabulate(model)
        self.base_rig = rig_from_metadata(dict(meta))
        #: the baseline's replay of every window (the gains of the rig candidates reuse it)
        self.base_windows = self.windows(self.base_aero, self.base_rig, range(len(self.starts)))

    def tabulate(self, model: Any) -> TabulatedAero:
        """``Cl(phi, p)`` of a model of the run's inputs on the rig (:class:`TabulatedAero`)."""
        return TabulatedAero.from_model(
            lambda f: model.predict(f[self.names]), self.names, self.frame, self.meta
        )

    def identity(self, use: np.ndarray | None = None) -> IdentityFit:
        """The balance-vs-inertia identity on the samples ``use`` (default all), its skew
        taken to its end (:func:`rollpipe.physics.identity.identity_at_skew`).

        Raises
        ------
        ValueError
            Too few moving samples (e.g. a bearing stuck most of the run); kept per
            ``use`` like the fit (the candidates' folds ask for the same few).
        """
        key = None if use is None else _mask_key(use)
        cache = self.__dict__.setdefault("_identities", {})
        if key not in cache:
            ixx, corner = float(self.meta["ixx_kgm2"]), self.cfg.cutoff_factor * self.f_dom
            args = (self.t, self.phi, self.y, self.scale, ixx, self.load, corner)
            try:
                cache[key] = identity_at_skew(*args, use=use)
            except ValueError as exc:
                cache[key] = exc
        hit = cache[key]
        if isinstance(hit, ValueError):
            raise hit
        return hit

    def fold_identity(self, b: int) -> IdentityFit | None:
        """:meth:`identity` on every block but ``b`` (-1: on all), None where too few
        moving samples are left."""
        try:
            return self.identity(use=self.labels != b if b >= 0 else None)
        except ValueError:
            return None

    def windows(self, aero: TabulatedAero, rig: RigParams, which: Sequence[int]) -> list[Window]:
        """Replay of the windows ``which`` (indices into :attr:`starts`) in ``rig``."""
        starts = [self.starts[i] for i in which]
        return replay_windows(aero, rig, self.t, self.phi, self.p, starts, self.length)

    def skew_aero(self, tau: float, use: np.ndarray | None = None) -> TabulatedAero:
        """The model refitted (same nodes) on the balance moved back by ``tau`` [s], on
        the kept points within ``use`` (default all: a held-out block's fold passes its
        training blocks, so the refit never sees the block it is scored on)."""
        return self.tabulate(self.skew_model(tau, use))

    def skew_model(self, tau: float, use: np.ndarray | None = None) -> Any:
        """The fuzzy model of :meth:`skew_aero` (before it is tabulated)."""
        shifted = fourier_shift(self.y, tau / self.dt)
        train = self.kept if use is None else self.kept & np.asarray(use, dtype=bool)
        return fit_fixed(self.x[train], shifted[train], self.names, self.nodes)

    def fold_aero(self, use: np.ndarray | None = None) -> TabulatedAero:
        """The baseline's table refitted (same nodes) on the kept points within ``use``
        (default: the baseline itself): a held-out fold's baseline never sees its block."""
        if use is None:
            return self.base_aero
        cache, key = self.__dict__.setdefault("_fold_aero", {}), _mask_key(use)
        if key not in cache:
            train = self.kept & np.asarray(use, dtype=bool)
            refit = fit_fixed(self.x[train], self.y[train], self.names, self.nodes)
            cache[key] = self.tabulate(refit)
        return cache[key]

    def fold_models(self, b: int) -> tuple[Any, Any]:
        """Least-squares and IV models (same nodes) fitted without block ``b`` (-1: none)."""
        train = self.kept & (self.labels != b) if b >= 0 else self.kept
        ls = fit_fixed(self.x[train], self.y[train], self.names, self.nodes)
        iv = iv_refit(ls, self.frame, self.names, self.y, train, self.cfg.iv_delay_s)
        return ls, iv

    @cached_property
    def iv_model(self) -> Any:
        """The IV refit on every kept point (spectral check, the estimators' disagreement)."""
        return self.fold_models(-1)[1]

    def damping_median(self, model: Any) -> float:
        """Median ``damping_total`` [-] of a model over the kept points."""
        return self.slopes_median(model)[1]

    def slopes_median(self, model: Any) -> tuple[float, float]:
        """Medians over the kept points of a model's path stiffness ``K =
        -dcl_dphi_total`` [1/rad] and ``damping_total`` [-] (the derivatives stage's
        totals)."""
        x = self.x[self.kept]
        phi = self.phi[self.kept]
        theta = self.frame["theta_rad"].to_numpy(dtype=float)[self.kept]
        stiff_dir, damp_dir = path_directions(self.names, phi, theta)
        widths = model.local_cell_widths(x)
        k = -float(np.median(directional_derivative(model, x, stiff_dir, widths)))
        return k, float(np.median(directional_derivative(model, x, damp_dir, widths)))

    def extension(
        self, cause: str, value: Mapping[str, float], use: np.ndarray | None = None
    ) -> tuple[TabulatedAero, RigParams]:
        """The baseline extended by a rig cause with the identity estimates ``value``."""
        return self.joint_extension((cause,), value, use)

    def joint_extension(
        self,
        causes: Sequence[str],
        value: Mapping[str, float],
        use: np.ndarray | None = None,
    ) -> tuple[TabulatedAero, RigParams]:
        """The baseline extended by every rig cause in ``causes`` at once (the identity
        estimates ``value`` are joint already): the skew's refit (on the points ``use``),
        the inertia ratio and the friction torque composed; no cause gives the baseline
        (refitted on ``use``: :meth:`fold_aero`)."""
        aero = self.skew_aero(value["skew"], use) if "time_skew" in causes else self.fold_aero(use)
        rig = self.base_rig
        if "bearing_friction" in causes:
            rig = candidate_rig(self.meta, "bearing_friction", value, self.cn)
        if "inertia_error" in causes:
            rig = replace(rig, ixx_kgm2=rig.ixx_kgm2 * value["inertia"])
        return aero, rig


def _mask_key(use: np.ndarray) -> bytes:  # a sample mask as a cache key
    return np.packbits(np.asarray(use, dtype=bool)).tobytes()


def significant(fit: IdentityFit, cause: str, t_min: float) -> bool:
    """A candidate's identity term is significant, with a physical sign where it has one."""
    if cause == "bearing_friction":  # friction takes energy out: both terms >= 0
        return any(fit.value[k] >= t_min * fit.se[k] for k in ("coulomb", "viscous"))
    return max(fit.t_stat[k] for k in CAUSES[cause][0]) >= t_min


def replay_sse(windows: Sequence[Window], phi: np.ndarray) -> float:
    """Roll-angle squared error summed over replayed windows [rad^2]."""
    return sum(w.sse(phi) for w in windows)


@dataclass(frozen=True)
class HeldoutReplay:
    """A candidate's held-out window replays: what its gain was computed on.

    ``base`` and ``ext`` are the baseline's and the extension's replays of every
    window of every held-out block (each block's extension fitted without it), in
    window order; plot data, no number of the score is computed from them twice.
    """

    cause: str
    base: list[Window]
    ext: list[Window]


def heldout_score(
    loop: ReplayLoop,
    cause: str,
    fold: Callable[[int, list[int]], tuple[float, list[Window], list[Window]]],
) -> tuple[dict[str, Any], HeldoutReplay]:
    """Held-out gain of one candidate (module doc).

    ``fold(b, which)`` fits without block ``b`` and returns the candidate's parameter and
    the baseline's and the extension's replays of the block's windows ``which``.

    Returns
    -------
    dict
        ``cause``; ``gain_pct`` and its standard error ``gain_se_pct`` over blocks [%];
        ``block_gains_pct`` (rounded to 0.01) and ``block_values`` per block;
        ``value_se``: the parameter's jackknife standard error over blocks.
    HeldoutReplay
        The replays the gain was computed on (the report draws them).
    """
    base_sse, ext_sse, per_block, values = [], [], [], []
    replay = HeldoutReplay(cause, [], [])
    for b in range(loop.cfg.n_blocks):
        which = [i for i, bw in enumerate(loop.block_of_window) if bw == b]
        if not which:
            continue
        value, base_w, ext_w = fold(b, which)
        sb, se = replay_sse(base_w, loop.phi), replay_sse(ext_w, loop.phi)
        replay.base.extend(base_w)
        replay.ext.extend(ext_w)
        values.append(value)
        base_sse.append(sb)
        ext_sse.append(se)
        per_block.append(1.0 - se / sb if sb > 0 else 0.0)
    gain = 1.0 - sum(ext_sse) / sum(base_sse) if sum(base_sse) > 0 else 0.0
    se, jack = block_spread(per_block, values)
    score = {
        "cause": cause,
        "gain_pct": 100.0 * gain,
        "gain_se_pct": 100.0 * se,
        "block_gains_pct": [round(100.0 * x, 2) for x in per_block],
        "block_values": [float(x) for x in values],
        "value_se": jack,
    }
    return score, replay


def heldout_rig_gain(loop: ReplayLoop, cause: str) -> tuple[dict[str, Any], HeldoutReplay]:
    """A rig candidate: parameter from the identity on the other blocks, the baseline's
    table refitted on them (issue 13); where that identity does not make it a candidate
    (``t_min``), the fold's extension is the baseline (its block gains nothing)."""

    opened = []

    def fold(b: int, which: list[int]) -> tuple[float, list[Window], list[Window]]:
        train = loop.labels != b
        base = loop.windows(loop.fold_aero(train), loop.base_rig, which)
        fit = loop.fold_identity(b)
        if fit is None:  # too few moving samples outside the block
            opened.append(False)
            return math.nan, base, base
        opened.append(significant(fit, cause, loop.cfg.t_min))
        if not opened[-1]:
            # gated by the identity on the other blocks only: no candidate in this fold
            return fit.value[CAUSES[cause][2]], base, base
        aero, rig = loop.extension(cause, fit.value, train)
        return fit.value[CAUSES[cause][2]], base, loop.windows(aero, rig, which)

    score, replay = heldout_score(loop, cause, fold)
    score["folds_open"] = int(sum(opened))
    return score, replay


def heldout_added_gain(
    loop: ReplayLoop, cause: str, others: Sequence[str]
) -> tuple[dict[str, Any], HeldoutReplay]:
    """What ``cause`` adds to the extension by ``others`` (a drop-one gain): the joint
    extension by both against the one by ``others`` alone, every parameter from the
    identity on the other blocks. With no others it is :func:`heldout_rig_gain`."""
    if not others:
        return heldout_rig_gain(loop, cause)
    both = (*others, cause)

    def fold(b: int, which: list[int]) -> tuple[float, list[Window], list[Window]]:
        train = loop.labels != b
        fit = loop.identity(use=train)
        base = loop.windows(*loop.joint_extension(others, fit.value, train), which)
        ext = loop.windows(*loop.joint_extension(both, fit.value, train), which)
        return fit.value[CAUSES[cause][2]], base, ext

    return heldout_score(loop, cause, fold)


def heldout_turbulence_gain(loop: ReplayLoop) -> tuple[dict[str, Any], HeldoutReplay]:
    """IV consequents against least squares, both fitted without the held-out block."""

    def fold(b: int, which: list[int]) -> tuple[float, list[Window], list[Window]]:
        ls, iv = loop.fold_models(b)
        base = loop.windows(loop.tabulate(ls), loop.base_rig, which)
        ext = loop.windows(loop.tabulate(iv), loop.base_rig, which)
        return loop.damping_median(iv), base, ext

    return heldout_score(loop, "iv_refit", fold)
