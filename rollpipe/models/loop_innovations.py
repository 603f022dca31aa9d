"""The loop's held-out innovations score of the rig candidates (issue 13).

:mod:`rollpipe.models.innovation_gain` on a :class:`~rollpipe.models.loop.ReplayLoop`:
for each held-out block ``b`` the table is refitted (same nodes) on the other blocks'
kept points, each cause's parameter comes from the balance-vs-inertia identity on the
other blocks (as for the replay score), and the filter of the baseline and of the
extension are both fitted on the other blocks and scored on ``b``. The scores have the
keys of :func:`rollpipe.models.loop.heldout_score` (``gain_pct`` from the likelihood,
module doc of innovation_gain) plus ``score`` (``innovations``) and ``gain_nats`` (the
held-out log-likelihood gained over every block, in nats).

Warm starts: each model (the baseline, or the baseline extended by a set of causes) is
fitted once on the whole record (:meth:`InnovationLoop.start`), and that fit starts each
of its folds (``warm=False``: every fold's fit from the model's own cold start, the
benchmark's comparison).

Before any of it the balance's isolated spikes are found by the baseline's innovations
and replaced by its one-step prediction (:meth:`InnovationScore.spikes`), and every fit
restarts a measurement noise trapped at zero (:func:`innovation_gain.trapped`): the
two reasons clean runs had failed the adequacy test (docs/LOOP.md, session 17).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from rollpipe.models.blocks import block_spread
from rollpipe.models.innovation_gain import FilterModel, InnovationScore, block_gains, shifted
from rollpipe.models.innovation_scoring import information, standardised, whiteness_p
from rollpipe.models.linear_ml import RigConstants
from rollpipe.models.loop import CAUSES, ReplayLoop, significant
from rollpipe.physics.stats import despike, ljung_box


class InnovationLoop:
    """The innovations score of one run's candidates (module doc)."""

    def __init__(self, loop: ReplayLoop, warm: bool = True) -> None:
        self.loop = loop
        self.warm = warm
        self.balance = despike(loop.y)
        self.score = InnovationScore(loop.t, loop.phi, loop.p, loop.labels)
        self.rig = RigConstants.from_meta(dict(loop.meta))
        load = loop.load
        self.load_n = float(np.nanmedian(np.abs(load))) if load is not None else 0.0
        self.ixx = float(loop.meta["ixx_kgm2"])
        self._folds: dict[int, tuple[Any, np.ndarray, np.ndarray, np.ndarray, float]] = {}
        #: :meth:`fold_fit` per (sorted causes, block): drop-one asks again for the
        #: single candidates' folds and for each joint model once per member
        self._fold_fits: dict[tuple[tuple[str, ...], int], tuple[np.ndarray, float, float]] = {}
        base = self.model((), {}, -1)
        self.scales, z_cold, self.vib = self.score.setup(base)
        self.score.noise_ref = z_cold  # every fit's trapped noise restarts there
        #: each model's all-data fit (z, nll, converged, information): :meth:`start`
        self.start_fits = {(): self.score.fit_nll(base, z_cold, self.scales, self.vib)}
        # the balance's spikes, found by the baseline, replaced by its prediction for
        # every model and fold that follows (a skew's moved balance too), and the
        # baseline refitted so
        z_spiky = self.start_fits[()][0]
        gate = self.score.spikes(base, z_spiky, self.scales, self.vib)
        #: the times [s] of the balance samples replaced as spikes
        self.spike_times = [float(t) for t in loop.t[gate]]
        if gate.any():
            self.balance = self.score.spike_free(base, z_spiky, self.scales, self.vib, gate)
            base = self.model((), {}, -1)
            self.start_fits[()] = self.score.fit_nll(base, z_spiky, self.scales, self.vib)
        self.z_all = self.start_fits[()][0]

    def start(self, causes: tuple[str, ...]) -> np.ndarray:
        """The all-data fit of the baseline extended by ``causes`` (the identity's
        all-data values): the better of two searches, from the model's own cold start
        and from the baseline's fit. Every fold of the model starts from it (``warm``).

        Why its own: a model far from the baseline has its optimum far from the
        baseline's. On a wing-rock run with the inertia 25 % off, the right extension
        searched from the baseline's fit (its forcing widened to white to absorb the
        misfit) stopped 4,600 nll short of the search from its own start, its innovations
        failing the whiteness test at p 0 where the other's gave p 1.0."""
        causes = tuple(sorted(causes))
        if causes not in self.start_fits:
            fit = self.identity(-1)
            m = self.model(causes, fit.value if fit is not None else {}, -1)
            _, z_own, _ = self.score.setup(m)
            tries = [self.score.fit_nll(m, z0, self.scales, self.vib) for z0 in (z_own, self.z_all)]
            self.start_fits[causes] = min(tries, key=lambda f: f[1])
        return self.start_fits[causes][0]

    def _z0(self, m: FilterModel, causes: tuple[str, ...], b: int = -1) -> np.ndarray:
        """Where a fold's fit of ``m`` (the baseline extended by ``causes``) on every
        block but ``b`` starts: the model's all-data fit (:meth:`start`) or the baseline's
        fit of the fold, whichever the fold's likelihood prefers; with ``warm=False`` the
        model's own cold start (the benchmark's comparison).

        Why the baseline's fold: the fold's table is refitted without the block, and the
        all-data fit's corrections can be far off on it. Measured: the driven 1e-4
        bearing, seed 17, fold 1: the extension's all-data fit started the fold at nll
        +188,808 and its search stopped at -66,658; from the baseline's fold fit
        (-101,366 there) it reached -101,371. Three such folds had cost the candidate
        20,682 held-out nats, and the run its name."""
        if not self.warm:
            return self.score.setup(m)[1]
        own = self.start(causes)
        if b < 0 or not causes:
            return own
        base_z = self.fold(b)[1]
        if base_z.size != own.size:
            return own
        run = self.score._counted(self.score._training(m, b, self.scales, self.vib), "fit")
        return min((own, base_z), key=lambda z: run(z)[0])

    def table(self, b: int):  # noqa: ANN201
        """The model's table refitted without block ``b`` (-1: the baseline's own)."""
        return self.loop.fold_aero(self.loop.labels != b if b >= 0 else None)

    def model(self, causes: Sequence[str], value: dict[str, float], b: int) -> FilterModel:
        """The filter model of the baseline extended by ``causes`` at the identity's
        ``value``, its table (and a skew's refit) without block ``b``."""
        lp = self.loop
        train = lp.labels != b if b >= 0 else None
        aero, balance = self.table(b), self.balance
        if "time_skew" in causes:
            aero = lp.skew_aero(value["skew"], train)
            balance = shifted(lp.t, self.balance, value["skew"])
        rig, fc, cv = self.rig, 0.0, 0.0
        if "inertia_error" in causes:
            rig = replace(rig, alpha=rig.alpha / max(value["inertia"], 1e-3))
        if "bearing_friction" in causes:
            # the friction rig's torque at the run's median radial load, per the inertia
            fc = max(value["coulomb"], 0.0) * self.load_n / (self.ixx * _ratio(causes, value))
            cv = max(value["viscous"], 0.0) / (self.ixx * _ratio(causes, value))
        return FilterModel(aero, rig, fc, cv, balance)

    def coulomb_m(self, m: FilterModel, z: np.ndarray, causes: Sequence[str], value) -> float:
        """The bearing's mu r [m] of model ``m`` fitted at ``z`` (at the median load)."""
        _, fc, _ = m.bearing(z)
        return fc * self.ixx * _ratio(causes, value) / (self.load_n if self.load_n > 0 else 1.0)

    def identity(self, b: int) -> Any:
        """The balance-vs-inertia identity on every block but ``b`` (None: too few moving
        samples there)."""
        return self.loop.fold_identity(b)  # the loop keeps them

    def fold(self, b: int) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, float]:
        """Block ``b``'s identity on the other blocks, the baseline's fitted parameters,
        its per-block nll and sample counts, and its fitted nll on the training samples."""
        if b not in self._folds:
            fit = self.identity(b)
            m = self.model((), fit.value, b)
            z, train, _, _ = self.score.fit_nll(m, self._z0(m, ()), self.scales, self.vib, b)
            nll, n = self.score.block_nll(m, z, self.scales, self.vib)
            self._folds[b] = (fit, z, nll, n, train)
        return self._folds[b]

    def fold_fit(
        self, causes: tuple[str, ...], fit: Any, b: int
    ) -> tuple[np.ndarray, float, float]:
        """The baseline extended by ``causes`` fitted on every block but ``b``: its
        per-block nll, its fitted nll on the training samples and, with the bearing among
        ``causes``, the bearing's mu r [m] the fit gave (NaN without it).

        The bearing's Coulomb term is fitted by the filter with its other parameters
        (``log f_c`` free, from the training identity's value, at least its SE): the
        identity's value stands in for the inertia and the skew, whose evidence the
        identity reads sharply, but not for the bearing, whose identity SE on a limit
        cycle is 30-37 % against the filter's 9-11 % (session 17): a fold extended at the
        identity's noisy value gains less than the bearing the training blocks carry.
        Coulomb only, as :meth:`bearing_ml` starts: on a driven run the identity splits a
        Coulomb bearing into a Coulomb and a spurious viscous part, and with that viscous
        part held the folds' mu r read 4.3-5.8e-5 m for a 1e-4 m bearing (seed 25), 9e-5
        without it; the viscous term is sized on the whole record by :meth:`bearing_ml`."""
        if not causes:
            _, _, nll, _, train = self.fold(b)
            return nll, train, math.nan
        key = (tuple(sorted(causes)), b)
        if key not in self._fold_fits:
            self._fold_fits[key] = self._fit_fold(key[0], fit, b)
        return self._fold_fits[key]

    def _fit_fold(
        self, causes: tuple[str, ...], fit: Any, b: int
    ) -> tuple[np.ndarray, float, float]:
        """:meth:`fold_fit`, computed."""
        if "bearing_friction" in causes:
            se = fit.se["coulomb"] if math.isfinite(fit.se["coulomb"]) else 0.0
            start = {**fit.value, "coulomb": max(fit.value["coulomb"], se), "viscous": 0.0}
            fixed = self.model(causes, start, b)
            m = replace(fixed, free=("fc",))
            z0 = np.concatenate([self._z0(fixed, causes, b), m.start_logs()])
        else:
            m = self.model(causes, fit.value, b)
            z0 = self._z0(m, causes, b)
        z, train, _, _ = self.score.fit_nll(m, z0, self.scales, self.vib, b)
        nll, _ = self.score.block_nll(m, z, self.scales, self.vib)
        mu_r = self.coulomb_m(m, z, causes, fit.value) if m.free else math.nan
        return nll, train, mu_r

    def gain(self, cause: str, others: Sequence[str] = ()) -> dict[str, Any]:
        """What ``cause`` adds to ``others`` (none: to the baseline) on held-out blocks.

        A fold's gate (what makes ``cause`` a candidate there, from its training blocks
        alone): the identity's t (``t_min``) for the inertia and the skew; for the
        bearing, fitted by the filter (:meth:`fold_fit`), the signed root of its
        likelihood ratio on the training samples, ``sqrt(2 dnll) >= t_min``, the same
        z-scale. A closed fold's extension is the model without ``cause``: it gains 0."""
        others = tuple(others)
        both = (*others, cause)
        base_nll, ext_nll, counts, values, opened = [], [], [], [], 0
        bearing = cause == "bearing_friction"
        t_min = self.loop.cfg.t_min
        for b in range(self.loop.cfg.n_blocks):
            if not np.any(self.loop.labels == b):
                continue
            fit = self.identity(b)
            value = fit.value[CAUSES[cause][2]] if fit is not None else math.nan
            if fit is None or (not bearing and not significant(fit, cause, t_min)):
                # gated by the identity on the other blocks: no candidate in this fold
                base_nll.append(0.0)
                ext_nll.append(0.0)
                counts.append(self.score.counts[b])
                values.append(value)
                continue
            nll_b, train_b, _ = self.fold_fit(others, fit, b)
            nll_e, train_e, mu_r = self.fold_fit(both, fit, b)
            if bearing:
                value = mu_r
                if not math.sqrt(2.0 * max(train_b - train_e, 0.0)) >= t_min:
                    nll_e = nll_b  # gated by the training blocks' likelihood
                else:
                    opened += 1
            else:
                opened += 1
            base_nll.append(nll_b[b])
            ext_nll.append(nll_e[b])
            counts.append(self.score.counts[b])
            values.append(value)
        nb, ne, nn = (np.asarray(x, dtype=float) for x in (base_nll, ext_nll, counts))
        total, per = block_gains(nb, ne, nn)
        se, jack = block_spread(per, values)
        return {
            "cause": cause,
            "score": "innovations",
            "gain_pct": 100.0 * total,
            "gain_se_pct": 100.0 * se,
            "gain_nats": float(np.sum(nb - ne)),
            "block_gains_pct": [round(100.0 * x, 3) for x in per],
            "block_values": [float(x) for x in values],
            "value_se": jack,
            "folds_open": opened,
        }

    def bearing_ml(
        self, value: dict[str, float], lags: int = 20, viscous: bool = True
    ) -> dict[str, Any]:
        """The bearing's Coulomb and viscous terms by maximum likelihood on the whole
        record: the filter with ``log f_c`` free beside its other parameters and no
        viscous torque, from the friction extension's all-data fit (:meth:`start`, the
        identity's ``value``), then the same with the viscous ``log c_v`` free too, from
        it (and the identity's viscous value, floored at 1e-4 1/s).

        The viscous fit is made with ``viscous`` (the caller's: where the identity makes
        the viscous term a candidate) and wherever the identity's bearing, its viscous
        term in, fits better than the Coulomb-only optimum. It is kept where its
        likelihood ratio passes the boundary test
        (``2 dnll > 2.71``: the chi-bar-squared law of a parameter on its boundary, 5 %);
        else the Coulomb fit stands. Why nested: with no viscous torque in the bearing its
        log runs flat towards minus infinity and a search with both free never met its
        criterion (session 15: a 6e-4 m bearing read 6.09e-4 and was discarded as not
        converged); the Coulomb-only fit is a regular problem.

        Why the likelihood: on a turbulence-driven run the identity splits a Coulomb
        bearing into a Coulomb and a viscous part (mu r 6e-4 m read 2.7-3.4e-4 and a
        viscous 8.5 N m s/rad, session 15's suite: the bearing sticks and slips, and the
        regression's smoothed ``sign p`` is not the torque of a stuck bearing). The
        filter carries the bearing's expected torque under the state's uncertainty, as
        the friction stage's filter does.

        ``usable``: the searches reached at least the likelihood of the identity's bearing
        (the friction extension as scored) in the family that holds it, so the value
        given is the better supported one. Not the search's ``converged``: these searches end where no step lowers the
        nll with a Newton decrement of ~2.5 left and the nll unchanged to 1e-3 over ten
        more iterations (session 16: a noise parameter at the boundary of its log scale),
        so the criterion reads False at the optimum; the profile over mu r of a 1e-4 m
        bearing on the stable run (seed 0) was lowest at 1.10-1.15e-4, where the search
        stopped (1.127e-4, CRB 7 %). Returns ``coulomb`` (mu r [m], at the median radial
        load), ``coulomb_se``, ``viscous`` [N m s/rad] (0 where not kept),
        ``viscous_se`` (Cramer-Rao; 0 where not kept), ``viscous_lr`` (``2 dnll``),
        ``decrement`` (the Newton decrement left), ``converged``, ``usable`` and
        ``adequacy`` (the sized extension's, :meth:`adequacy`)."""
        causes = ("bearing_friction",)
        m_id = self.model(causes, value, -1)  # the identity's bearing, as scored
        m_c = replace(m_id, cv=0.0, free=("fc",))
        zc0 = np.concatenate([self.start(causes), m_c.start_logs()])
        z_c, nll_c, conv_c, _ = self.score.fit_nll(m_c, zc0, self.scales, self.vib)
        m_v = replace(m_c, free=("fc", "cv"), cv=m_id.cv)
        z_v, nll_v, conv_v = z_c, nll_c, False
        id_nll = self.start_fits[causes][1]
        # the viscous term is freed too where the identity's bearing (its viscous term
        # in) fits better than the Coulomb-only optimum: the two-term family holds the
        # identity's point, so its search must reach that likelihood (measured: 4e-5 m
        # on the stable run, the identity's insignificant viscous 0.19 N m s/rad)
        viscous = viscous or nll_c > id_nll
        if viscous:
            run_v = self.score._objective(m_v, slice(None), self.scales, self.vib)
            # from the Coulomb-only optimum with the identity's viscous term, or from the
            # identity's bearing itself, whichever is the likelier start
            starts = (
                np.concatenate([z_c, m_v.start_logs()[1:]]),
                np.concatenate([self.start(causes), m_v.start_logs()]),
            )
            zv0 = min(starts, key=lambda z: run_v(z)[0])
            z_v, nll_v, conv_v, _ = self.score.fit_nll(m_v, zv0, self.scales, self.vib)
        if viscous and z_v[-1] <= -19.0 and nll_v < nll_c:
            # the viscous log ran to its floor (no torque): the search found a better
            # Coulomb-only point, not a viscous term (session 16, seed 10 at 6e-4: 2 dnll
            # 24.8 with c_v 2e-9 N m s/rad, whose zero information made every SE inf)
            z_c, nll_c, conv_c = z_v[:-1], nll_v, conv_v
        lr = 2.0 * (nll_c - nll_v)
        keep_v = bool(lr > 2.71)
        m, z, converged, nll = (m_v, z_v, conv_v, nll_v) if keep_v else (m_c, z_c, conv_c, nll_c)
        run = self.score._objective(m, slice(None), self.scales, self.vib)
        _, v, sv = run(z)
        # the information and gradient of the model given at its value (where the viscous
        # log ran to its floor, ``z`` came from the two-term search: the Coulomb-only
        # model's information is not the search's)
        grad, info = information(run, z, v, sv, step=m.steps(z))
        decrement = (
            0.5 * float(grad @ np.linalg.pinv(info, hermitian=True) @ grad)
            if np.all(np.isfinite(info)) and np.all(np.isfinite(grad))
            else math.inf
        )
        se_log = _tail_se(info, len(m.free))
        coulomb = self.coulomb_m(m, z, causes, value)
        cv_nms = m.bearing(z)[2] * self.ixx if keep_v else 0.0
        return {
            "coulomb": coulomb,
            "coulomb_se": coulomb * float(se_log[0]),
            "viscous": cv_nms,
            "viscous_se": cv_nms * float(se_log[1]) if keep_v else 0.0,
            "viscous_lr": float(lr),
            "decrement": decrement,
            "converged": bool(converged),
            # the searches reached the identity's likelihood (in the family that holds it)
            "usable": bool(math.isfinite(coulomb) and coulomb > 0 and min(nll_c, nll_v) <= id_nll),
            # the sized extension's adequacy (:meth:`adequacy`'s keys)
            "adequacy": self._whiteness("bearing_friction", v, sv, lags),
        }

    def _whiteness(self, model: str, v: np.ndarray, sv: np.ndarray, lags: int) -> dict[str, Any]:
        k = self.score.nskip
        inn = standardised(v[k:], sv[k:])
        p, ps = whiteness_p(inn, lags)
        return {
            "model": model,
            "p": p,
            "encoder_p": ps[0],
            "balance_p": ps[1],
            "lags": lags,
            #: balance samples replaced as spikes (by the baseline's prediction)
            "balance_spikes": len(self.spike_times),
            #: the Ljung-Box statistics' excess over their white-noise mean, both channels
            "excess": float(sum(ljung_box(inn[:, c], lags) - lags for c in range(2))),
        }

    def adequacy(self, causes: Sequence[str], value: dict[str, float], lags: int = 20):  # noqa: ANN201
        """The whiteness of the filter's standardised innovations of the baseline extended
        by ``causes`` at the identity's all-data ``value``, fitted on the whole record
        (Ljung-Box over ``lags`` on each channel, Bonferroni over the two: a test of size
        ``alpha`` rejects at ``p < alpha``)."""
        m = self.model(tuple(causes), value, -1)
        z = self.start(tuple(causes))
        run = self.score._objective(m, slice(None), self.scales, self.vib)
        _, v, sv = run(z)
        return self._whiteness("+".join(causes) or "baseline", v, sv, lags)


def _ratio(causes: Sequence[str], value: dict[str, float]) -> float:
    """The inertia ratio the friction torque is divided by (1 without the inertia cause:
    the stated inertia)."""
    return max(value["inertia"], 1e-3) if "inertia_error" in causes else 1.0


def _tail_se(info: np.ndarray, k: int) -> np.ndarray:
    """Cramer-Rao standard errors of the last ``k`` parameters from the information
    ``info``: the inverse of their Schur complement, the others profiled out (inf where
    it is not positive definite: the term is not identified, e.g. a Coulomb log run to
    fc ~ 0, where a pseudo-inverse's truncation had given it a zero variance; inf where
    the term's own sensitivities are not finite)."""
    # a nuisance parameter whose sensitivities left the model's domain (its row and
    # column NaN: a difference step past a log scale's bound) is dropped, not the
    # bearing's SE with it
    n = info.shape[0]
    keep = np.isfinite(np.diag(info))
    keep[n - k :] = True
    sub = info[np.ix_(keep, keep)]
    if not np.all(np.isfinite(sub)):
        return np.full(k, math.inf)
    a, b, c = sub[:-k, :-k], sub[:-k, -k:], sub[-k:, -k:]
    schur = c - b.T @ np.linalg.pinv(a, hermitian=True) @ b
    try:
        np.linalg.cholesky(schur)
    except np.linalg.LinAlgError:
        return np.full(k, math.inf)
    return np.sqrt(np.diag(np.linalg.inv(schur)))
