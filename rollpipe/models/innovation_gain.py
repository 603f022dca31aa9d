"""Held-out innovations likelihood: the loop's score where turbulence drives the motion.

A replay from the measured state cannot score a turbulence-driven run: the forcing it
cannot reproduce is most of the motion, and a model damped too little replays the
amplitude best (docs/LOOP.md). The state-space model's one-step predictions can: the
extended Kalman filter of :mod:`rollpipe.models.fuzzy_filter` (the tabulated model, a
uniform stiffness/damping/trim correction, a Gauss-Markov forcing of order 1, encoder and
balance noises, the balance's line) in the rig of a candidate. Its innovations
log-likelihood on a block of samples is the log predictive density of the block under the
model, the proper score of the motion the model claims to explain; the bearing, the
inertia and the skew enter through the rig's equation of motion (the balance reads the
aerodynamic moment, the encoder the motion it drives), so the score sees what the
balance-vs-inertia identity sees, through the whole model.

Held out: for block ``b`` the model's free parameters (the correction and the noises) are
fitted on the other blocks only: the record cut where ``b`` is at an end, and where it is
inside, the likelihoods of the two segments around it summed, the filter started afresh
on each (:meth:`InnovationScore._training`); the table is refitted on the other blocks'
points by the caller. The fitted filter then runs over the whole record and the
block's one-step terms are summed: ``nll_b = sum 0.5 (log det S_k + v_k' S_k^-1 v_k)``.
Each fit starts from the all-data fit of the baseline (a warm start; the benchmark
measures what it saves against the cold start of :meth:`FuzzyFilterML._start`).

The gain of an extension over block ``b`` is given as a percentage like the replay's:
``100 (1 - exp(-(nll_base - nll_ext) / n_b))``, the cut in the geometric mean over
samples of ``det(S)^(1/2)`` at equal standardised fit, i.e. the innovations' generalised
standard deviation per channel (2 channels).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rollpipe.models._coulomb_kernel import _kernel
from rollpipe.models.balance_line import vibration_line
from rollpipe.models.coulomb_filter import discretise
from rollpipe.models.fuzzy_filter import (
    D_SCALE,
    FuzzyFilterML,
    _initial_covariance,
    _interp,
    _noise,
    gradient_tables,
    kernel_grid,
    untrapped_fit,
)
from rollpipe.models.innovation_scoring import standardised
from rollpipe.models.linear_ml import RigConstants
from rollpipe.models.replay import TabulatedAero
from rollpipe.physics.stats import fourier_shift

#: the correction's parameters (dK, dD, c0) in ``z``
NA = 3
#: relative difference step of a bearing's log (x |log| ~ 7-9: 1.4-1.8 % of the torque).
#: The likelihood of a stick-slip bearing is piecewise in its torque (each sample's stick
#: or slip flips at some value), so a 1e-5 step reads the flips' noise. Session 16 (stable
#: 1e-4 m, seed 0): the viscous search from the Coulomb-only fit ended 1.5 nll above that
#: fit with the 1e-5 step, 0.7 with this one: better, not a cure (the nested fits are)
BEARING_STEP = 2e-3


@dataclass(frozen=True)
class FilterModel:
    """One candidate's filter model: the table, the rig and the balance it reads.

    ``rig.alpha = qbar S b / I`` [1/s^2] with the candidate's inertia; ``fc`` the
    bearing's Coulomb deceleration [rad/s^2], ``cv`` its viscous rate [1/s]; ``balance``
    the balance coefficient (moved back by a skew candidate's delay, :func:`shifted`)."""

    aero: TabulatedAero
    rig: RigConstants
    fc: float
    cv: float
    balance: NDArray
    #: bearing terms fitted with the filter's parameters, their logs appended to ``z``
    #: in this order: ``fc`` (log rad/s^2), ``cv`` (log 1/s, flat below -20: no torque)
    free: tuple[str, ...] = ()

    def bearing(self, z: NDArray) -> tuple[NDArray, float, float]:
        """``(z without the bearing's logs, fc, cv)`` at parameters ``z``."""
        fc, cv, k = self.fc, self.cv, z.size - len(self.free)
        for name, value in zip(self.free, z[k:], strict=True):
            if name == "fc":
                fc = math.exp(value)
            else:
                cv = math.exp(max(value, -20.0))
        return z[:k], fc, cv

    def steps(self, z: NDArray) -> NDArray:
        """The sensitivities' relative difference steps at ``z``: 1e-5, and
        :data:`BEARING_STEP` on the bearing's logs."""
        out = np.full(z.size, 1e-5)
        out[z.size - len(self.free) :] = BEARING_STEP
        return out

    def start_logs(self) -> list[float]:
        """The free bearing terms' starting logs (floored at 1e-4)."""
        return [math.log(max(self.fc if n == "fc" else self.cv, 1e-4)) for n in self.free]


def trapped(vib: bool) -> tuple[int, ...]:
    """The log variances in ``z`` whose run to zero traps the search: the encoder's and
    the balance's noise, and with a vibration line its displacement input (after the
    line's log frequency, damping and rms)."""
    noise = _noise(NA, 1)
    return noise + ((noise[1] + 4,) if vib else ())


def shifted(time_s: NDArray, balance: NDArray, tau: float) -> NDArray:
    """The balance moved back by ``tau`` [s], ``b(t + tau)``, by an all-pass Fourier
    move (:func:`rollpipe.physics.stats.fourier_shift`).

    Why not interpolation: linear interpolation averages neighbouring samples and so
    colours and shrinks the balance's noise (by ``(1-f)^2 + f^2``, ``f`` the fraction of
    a sample), which the filter reads as a better fit (on a driven run with no skew a 2
    ms candidate gained 27 %) and a whiteness test as structure (a 29.7 ms skew's model
    failed the adequacy test at p 1e-13 on its balance channel). By Kolmogorov's formula
    the one-step prediction variance of a series moved by a filter ``H`` is the
    original's times ``exp((1/2 pi) int log |H|^2 dw)``: ``max(f, 1 - f)^2`` for the
    interpolation (Jensen's formula), exactly 1 for the all-pass move, so the moved
    balance's likelihood needs no Jacobian."""
    dt = float(np.median(np.diff(np.asarray(time_s, dtype=float))))
    return fourier_shift(np.asarray(balance, dtype=float), tau / dt)


class InnovationScore:
    """The filter's held-out negative log-likelihood of a record (module doc).

    Parameters
    ----------
    time_s, phi_rad, p_rad_s : ndarray
        The record: time [s], roll angle [rad], rate [rad/s] (the rate starts the filter
        and the table's scales; the filter reads the encoder and the balance only).
    labels : ndarray of int
        Each sample's time block (:func:`rollpipe.models.blocks.block_labels`).
    """

    def __init__(
        self,
        time_s: NDArray,
        phi_rad: NDArray,
        p_rad_s: NDArray,
        labels: NDArray,
        step_s: float = 1e-3,
        skip_s: float = 0.2,
    ) -> None:
        self.t = np.asarray(time_s, dtype=float)
        self.phi = np.ascontiguousarray(phi_rad, dtype=float)
        self.p = np.asarray(p_rad_s, dtype=float)
        self.labels = np.asarray(labels)
        self.dt = float(np.median(np.diff(self.t)))
        self.nsub = max(1, int(math.ceil(self.dt / step_s - 1e-9)))
        self.h = self.dt / self.nsub
        self.nskip = int(round(skip_s / self.dt))
        self.kern = _kernel()
        #: per block, the samples its likelihood sums (those after the first ``nskip``)
        self.counts = np.bincount(self.labels[self.nskip :], minlength=int(self.labels.max()) + 1)
        #: filter passes made, per purpose (``fit``, ``score``): the benchmark reads them
        self.passes = {"fit": 0, "score": 0}
        #: where a trapped noise restarts (the caller's, e.g. the baseline's cold start,
        #: :meth:`setup`; None: each fit's own start)
        self.noise_ref: NDArray | None = None

    # -- the filter -------------------------------------------------------------------
    def _objective(
        self, m: FilterModel, sl: slice, scales: NDArray, vib, gate: NDArray | None = None
    ):  # fmt: skip
        """``run(z) -> (nll, v, S)`` on the samples ``sl``, the balance read as missing at
        ``gate`` (a mask of the record: the encoder's update alone there)."""
        phi = self.phi[sl].copy()
        y = np.ascontiguousarray(m.balance[sl], dtype=float).copy()
        if gate is not None:
            y[gate[sl]] = np.nan
        dp = np.diff(self.p[sl])
        p0, var_dp = float(self.p[sl][0]), float(np.var(dp))
        aero = m.aero
        tab = np.ascontiguousarray(aero.table, dtype=float)
        t_phi, t_p = gradient_tables(aero)
        grid = kernel_grid(aero)
        phi0 = float(self.phi[sl][0])

        def run(z: NDArray) -> tuple[float, NDArray, NDArray]:
            v = np.zeros((y.size, 2))
            sv = np.ones((y.size, 3))
            if not np.all(np.abs(z[NA:]) < 60) or not np.all(np.abs(z[:NA]) < 1e3):
                return 1e300, v, sv
            z, fc, cv = m.bearing(z)
            A, Qc, H, r = FuzzyFilterML._system(z, scales, 1, vib, m.rig, cv, NA)
            Phi, Q = discretise(A, Qc, self.h)
            x0 = np.zeros(A.shape[0])
            x0[0], x0[1] = phi0, p0
            P0 = _initial_covariance(A, Qc, r[0], var_dp)
            value = self.kern(
                phi, y, Phi, Q, H, r[0], r[1], x0, P0, self.nsub, self.h, 1, fc,
                self.nskip, v, sv, tab, t_phi, t_p, grid, m.rig.alpha, z[2] * scales[2],
            )  # fmt: skip
            return (value if math.isfinite(value) else 1e300), v, sv

        return run

    def setup(self, m: FilterModel) -> tuple[NDArray, NDArray, bool]:
        """The parameters' scales, the balance line's presence and the cold start
        (:meth:`FuzzyFilterML._start`, order 1) of the model ``m`` on the whole record."""
        pts = np.column_stack([self.phi, self.p])
        t_rec = _interp(m.aero, np.asarray(m.aero.table, dtype=float), pts)
        k_path = -_interp(m.aero, gradient_tables(m.aero)[0], pts)
        k_scale = max(abs(float(np.median(k_path))), 1e-3)
        resid = m.balance - t_rec
        c_scale = max(float(np.std(resid)), 1e-9)
        line = vibration_line(self.dt, resid, 15.0)
        z0 = FuzzyFilterML._start(resid, self.phi, self.dt, line, NA)
        z0 = np.concatenate([z0, m.start_logs()])
        return np.array([k_scale, D_SCALE, c_scale]), z0, line is not None

    def fit(
        self, m: FilterModel, z0: NDArray, scales: NDArray, vib: bool, block: int = -1
    ) -> NDArray:
        """The parameters fitted without block ``block`` (-1: on every sample), from ``z0``."""
        return self.fit_nll(m, z0, scales, vib, block)[0]

    def fit_nll(
        self, m: FilterModel, z0: NDArray, scales: NDArray, vib: bool, block: int = -1
    ) -> tuple[NDArray, float, bool, NDArray]:
        """:meth:`fit`, the fitted negative log-likelihood on the training samples, whether
        the search converged and the information of the parameters."""
        run = self._counted(self._training(m, block, scales, vib), "fit")
        # a measurement noise run away to zero is restarted at its cold start (the
        # trap of :func:`untrapped_fit`; measured here: clean runs whose balance noise
        # ran to e^-46, their innovations failing the whiteness test at p 2e-10 with
        # the lag-1 and -2 autocorrelations of a forcing that took the noise's part)
        # and so is the vibration line's displacement input (stable seed 14: run to
        # e^-33, p 6e-5; restarted, 38 nll better and p 0.9)
        ref = self.noise_ref if self.noise_ref is not None else np.asarray(z0)
        z, nll, info, converged = untrapped_fit(
            run, z0, ref, trapped(vib), diff_step=m.steps(np.asarray(z0))
        )
        return z, float(nll), bool(converged), info

    def block_nll(
        self, m: FilterModel, z: NDArray, scales: NDArray, vib: bool
    ) -> tuple[NDArray, NDArray]:
        """Per block: the summed one-step negative log-likelihood (constants dropped) of
        the filter at ``z`` run over the whole record, and the samples it sums."""
        run = self._counted(self._objective(m, slice(None), scales, vib), "score")
        _, v, sv = run(z)
        det = sv[:, 0] * sv[:, 2] - sv[:, 1] ** 2
        quad = sv[:, 2] * v[:, 0] ** 2 - 2 * sv[:, 1] * v[:, 0] * v[:, 1] + sv[:, 0] * v[:, 1] ** 2
        term = 0.5 * (np.log(np.maximum(det, 1e-300)) + quad / np.maximum(det, 1e-300))
        term[: self.nskip] = 0.0
        nll = np.array([term[self.labels == b].sum() for b in range(self.counts.size)])
        return nll, self.counts

    def spikes(
        self, m: FilterModel, z: NDArray, scales: NDArray, vib: bool,
        level: float = 5.0, echo: float = 4.0, rounds: int = 3,
    ) -> NDArray:  # fmt: skip
        """The balance's isolated spikes (a mask), found by the model ``m`` at ``z`` over
        the whole record.

        A spike is a single sample whose standardised balance innovation exceeds
        ``level`` (the first of a run of such samples) and after whose gating (the
        balance read as missing there) the next two samples' innovations are below
        ``echo``: a filter that takes a spike in updates its states by it, and the
        ringing of its vibration mode and the kicked rate give innovations of 4-7 sd on
        the following samples of both channels (measured: the 3 spikes of a clean stable
        run gave 7 balance samples beyond 5 sd and lag-1 and -2 autocorrelations of -0.05
        and +0.06). A model's misfit is not a spike: its next innovations stay large.
        Under the model a Gaussian innovation beyond 5 sd has probability 6e-7 a sample,
        so on 1e4 samples a clean sample is taken with probability 0.006.
        """
        n = self.t.size
        gate = np.zeros(n, dtype=bool)
        seen = np.zeros(n, dtype=bool)
        e = self._balance_z(m, z, scales, vib, gate)
        for _ in range(rounds):
            big = e > level
            prior = np.zeros(n, dtype=bool)
            for lag in (1, 2, 3):
                prior[lag:] |= big[:-lag]
            heads = np.flatnonzero(big & ~prior & ~gate & ~seen)
            if heads.size == 0:
                break
            seen[heads] = True
            trial = gate.copy()
            trial[heads] = True
            e_t = self._balance_z(m, z, scales, vib, trial)
            nxt = np.maximum(e_t[np.minimum(heads + 1, n - 1)], e_t[np.minimum(heads + 2, n - 1)])
            gate[heads[nxt < echo]] = True
            e = e_t if np.array_equal(gate, trial) else self._balance_z(m, z, scales, vib, gate)
        return gate

    def spike_free(
        self, m: FilterModel, z: NDArray, scales: NDArray, vib: bool, gate: NDArray
    ) -> NDArray:
        """``m``'s balance with each sample of ``gate`` replaced by the filter's one-step
        prediction there (``m`` at ``z``, the other gated samples read as missing).

        Replaced in the balance itself, not read as missing by the scores' filters: a
        skew candidate moves the balance by its delay, and a missing sample fixed on
        the grid would leave the moved spike in (measured: the driven 5 ms skew went
        0/5, unexplained, its held-out gains -76 to -514 nats, when the spikes were
        gated as missing samples)."""
        y = np.array(m.balance, dtype=float)
        for k in np.flatnonzero(gate):
            others = gate.copy()
            others[k] = False
            run = self._objective(m, slice(None), scales, vib, others)
            _, v, _ = self._counted(run, "score")(z)
            y[k] = m.balance[k] - v[k, 1]
        return y

    def _balance_z(
        self, m: FilterModel, z: NDArray, scales: NDArray, vib: bool, gate: NDArray
    ) -> NDArray:
        """|standardised balance innovation| of ``m`` at ``z`` with ``gate`` missing
        (0 on the first ``nskip`` samples and on the gated ones)."""
        run = self._objective(m, slice(None), scales, vib, gate)
        _, v, sv = self._counted(run, "score")(z)
        e = np.abs(standardised(v, sv)[:, 1])
        e[: self.nskip] = 0.0
        e[gate] = 0.0
        return e

    def _fold(self, block: int) -> list[slice]:
        """The training segments of a fold: the record without ``block``'s samples, one
        segment where the block is at an end, two around it where it is inside."""
        if block < 0:
            return [slice(None)]
        idx = np.flatnonzero(self.labels == block)
        lo, hi = int(idx[0]), int(idx[-1]) + 1
        return [s for s, n in ((slice(0, lo), lo), (slice(hi, None), self.labels.size - hi)) if n]

    def _training(self, m: FilterModel, block: int, scales: NDArray, vib: bool):
        """``run(z) -> (nll, v, S)`` on the training samples of a fold (:meth:`_fold`):
        the segments' likelihoods summed, the filter started afresh on each from its
        measured state.

        Why not one pass predicting through the held-out block (an earlier version, its
        samples missing): a stable run's block is 9-12 s, 40-60 of the motion's
        correlation times, so the segments are independent to e^-40, and the open-loop
        prediction of the mean through it diverged on a table refitted without the block
        (session 18, driven 1e-4 bearing seed 25: nll 1e300 at the fold's start on
        interior blocks 1 and 2, 6e8 on block 3), which ended the search at its start: the
        interior folds had kept the all-data fit's noises and correction."""
        runs = [self._objective(m, s, scales, vib) for s in self._fold(block)]
        if len(runs) == 1:
            return runs[0]

        def run(z: NDArray) -> tuple[float, NDArray, NDArray]:
            parts = [r(z) for r in runs]
            nll = sum(p[0] for p in parts)
            v = np.concatenate([p[1] for p in parts])
            sv = np.concatenate([p[2] for p in parts])
            return (nll if nll < 1e300 else 1e300), v, sv

        return run

    def _counted(self, run, purpose: str):
        def counted(z: NDArray):
            self.passes[purpose] += 1
            return run(z)

        return counted


def block_gains(nll_base: NDArray, nll_ext: NDArray, n: NDArray) -> tuple[float, NDArray]:
    """``(gain, per-block gains)`` as fractions: ``1 - exp(-(nll_base - nll_ext) / n)``
    over all blocks and per block (module doc)."""
    total = 1.0 - math.exp(-float(np.sum(nll_base - nll_ext)) / max(int(np.sum(n)), 1))
    per = 1.0 - np.exp(-(nll_base - nll_ext) / np.maximum(n, 1))
    return total, per
