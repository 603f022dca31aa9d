"""Derivative model and aerodynamic transfer function (ATF) of forced-oscillation data.

Two estimators in scikit-learn style (``fit(...) -> self``, fitted state ends in ``_``,
evaluation refuses an unfitted model):

- :class:`QuasiSteadyModel`, the conventional derivative model
  ``G(s) = C_x + C_xdot s``;
- :class:`TransferFunctionModel`, the ATF
  ``G(s) = C_att + C_xdot s + sum_i C_sep,i / (1 + T_i s)``.

``s`` is the nondimensional Laplace variable ``s l / 2V`` (``s = i omega_hat`` on the
frequency axis) and the ``T_i`` are nondimensional (units of ``l / 2V``). Both models fit
either the measured frequency response (static and dynamic derivatives versus
``omega_hat``; the series table) or a time history (``fit_time``: the lag states are
simulated on the measured motion), and both simulate on a measured motion.

The fits themselves are in :mod:`rollpipe.models.atf_fit_freq` and
:mod:`rollpipe.models.atf_fit_time`, the lag simulation in
:mod:`rollpipe.models.atf_lags`, the paper's closed forms and normalised form
(``0.30 (1 - 3.33 s)/(1 + 4 s)``) in :mod:`rollpipe.models.atf_forms`, the held-out
comparison and the cross-plot estimate in :mod:`rollpipe.models.atf_compare`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rollpipe.errors import NotFittedError
from rollpipe.models.atf_fit_freq import (
    fit_quasi_steady_frequency,
    fit_transfer_function_frequency,
    frequency_data,
    order_candidates,
)
from rollpipe.models.atf_fit_time import (
    fit_quasi_steady_time,
    fit_transfer_function_time,
    time_data,
)
from rollpipe.models.atf_forms import (
    NormalisedTransferFunction,
    atf_time_constant_s,
    normalised_form,
    transfer_function_response,
)
from rollpipe.models.atf_lags import lag_response, rate_hat

__all__ = ["QuasiSteadyModel", "TransferFunctionModel"]


def _check_fitted(model, attr: str) -> None:
    if not hasattr(model, attr):
        raise NotFittedError(
            f"this {type(model).__name__} is not fitted yet: call fit(), fit_time() "
            "or from_params() first"
        )


class _Base:
    """Shared evaluation of a fitted frequency-response model."""

    def predict(self, omega_hat: ArrayLike) -> NDArray:
        """Complex transfer function ``G(i omega_hat)`` [per rad]."""
        return self.frequency_response(omega_hat)

    def static_derivative(self, omega_hat: ArrayLike) -> NDArray:
        """In-phase derivative ``Re G`` [per rad] at ``omega_hat``."""
        return self.frequency_response(omega_hat).real

    def dynamic_derivative(self, omega_hat: ArrayLike) -> NDArray:
        """Quadrature derivative ``Im G / omega_hat`` [per rad] at ``omega_hat``."""
        om = np.asarray(omega_hat, dtype=float)
        return self.frequency_response(om).imag / om

    def amplitude_ratio(self, omega_hat: ArrayLike) -> NDArray:
        """``|G(i omega_hat)| / |G(0)|`` [-] (the paper's AR)."""
        return np.abs(self.frequency_response(omega_hat)) / abs(self.frequency_response(0.0))

    def phase_deg(self, omega_hat: ArrayLike) -> NDArray:
        """Phase of ``G(i omega_hat) / G(0)`` [deg] (negative = lag)."""
        g = self.frequency_response(omega_hat) / self.frequency_response(0.0)
        return np.degrees(np.unwrap(np.angle(np.atleast_1d(g))))


# --------------------------------------------------------------------------------------
# Conventional derivative model
# --------------------------------------------------------------------------------------
class QuasiSteadyModel(_Base):
    """Conventional derivative model ``G(s) = C_x + C_xdot s``.

    Fitted attributes
    -----------------
    c_x_, c_xdot_ : float
        Static and dynamic derivative [per rad].
    c_x_se_, c_xdot_se_ : float
        Standard errors.
    bias_ : float
        Response at zero motion (time-domain fit only; 0 otherwise).
    """

    @classmethod
    def from_params(cls, c_x: float, c_xdot: float, bias: float = 0.0) -> QuasiSteadyModel:
        """A model with given derivatives (e.g. the paper's ``0.30 - 2.2 s``)."""
        m = cls()
        m.c_x_, m.c_xdot_, m.bias_ = float(c_x), float(c_xdot), float(bias)
        m.c_x_se_ = m.c_xdot_se_ = float("nan")
        return m

    def fit(self, *args, **kwargs) -> QuasiSteadyModel:
        """Least squares over frequency.

        Parameters
        ----------
        omega_hat, static_deriv, dynamic_deriv : array_like
            Measured derivatives versus reduced frequency (or one
            :class:`~rollpipe.physics.oscillation.FrequencyResponse`).
        static_se, dynamic_se : array_like, optional
            Their standard errors (weights).

        Notes
        -----
        ``Re G = C_x`` and ``Im G / omega_hat = C_xdot`` at every frequency, so the fit
        is the weighted mean of each derivative; standard errors scaled by the
        scatter (reduced chi-square), which is what exposes a frequency dependence the
        model cannot follow
        (:func:`~rollpipe.models.atf_fit_freq.fit_quasi_steady_frequency`).
        """
        f = fit_quasi_steady_frequency(*frequency_data(*args, **kwargs)[:5])
        self.c_x_, self.c_x_se_ = f["c_x"], f["c_x_se"]
        self.c_xdot_, self.c_xdot_se_ = f["c_xdot"], f["c_xdot_se"]
        self.bias_ = 0.0
        self.chi2_ = f["chi2"]
        return self

    def fit_time(
        self,
        time_s: ArrayLike,
        motion_rad: ArrayLike,
        response: ArrayLike,
        *,
        velocity_mps: float,
        length_m: float,
        mask: ArrayLike | None = None,
    ) -> QuasiSteadyModel:
        """Least squares in the time domain: ``y = bias + C_x x + C_xdot xdot l/2V``.

        Parameters
        ----------
        time_s, motion_rad, response : array_like
            Time [s], motion [rad], response [-].
        velocity_mps, length_m : float
            ``V`` [m/s], ``l`` [m].
        mask : array_like of bool, optional
            Samples used in the fit (e.g. the training blocks).

        Notes
        -----
        Standard errors allow for coloured residuals (spectral sandwich,
        :func:`~rollpipe.models.atf_fit_time.coloured_covariance`).
        """
        t, x, y, m = time_data(time_s, motion_rad, response, mask)
        f = fit_quasi_steady_time(t, x, y, m, velocity_mps=velocity_mps, length_m=length_m)
        self.bias_, self.c_x_, self.c_xdot_ = f["bias"], f["c_x"], f["c_xdot"]
        self.c_x_se_, self.c_xdot_se_ = f["c_x_se"], f["c_xdot_se"]
        return self

    def frequency_response(self, omega_hat: ArrayLike) -> NDArray:
        """``G(i omega_hat) = C_x + i omega_hat C_xdot`` [per rad]."""
        _check_fitted(self, "c_x_")
        return self.c_x_ + 1j * np.asarray(omega_hat, dtype=float) * self.c_xdot_

    def simulate(
        self,
        time_s: ArrayLike,
        motion_rad: ArrayLike,
        *,
        velocity_mps: float,
        length_m: float,
        offset: float | None = None,
    ) -> NDArray:
        """Response to a measured motion: ``offset + C_x x + C_xdot xdot l/2V`` [-].

        ``offset`` defaults to the fitted ``bias_``.
        """
        _check_fitted(self, "c_x_")
        t = np.asarray(time_s, dtype=float)
        x = np.asarray(motion_rad, dtype=float)
        b = self.bias_ if offset is None else offset
        return b + self.c_x_ * x + self.c_xdot_ * rate_hat(t, x, velocity_mps, length_m)

    def normalised(self) -> NormalisedTransferFunction:
        """The paper's normalised form, e.g. ``0.30 (1 - 7.33 s)``."""
        _check_fitted(self, "c_x_")
        return normalised_form(self.c_x_, c_dot=self.c_xdot_)


# --------------------------------------------------------------------------------------
# Aerodynamic transfer function
# --------------------------------------------------------------------------------------
class TransferFunctionModel(_Base):
    """Aerodynamic transfer function ``C_att + C_xdot s + sum_i C_sep,i / (1 + T_i s)``.

    Parameters
    ----------
    n_lags : {1, 2, "auto"}
        Number of first-order lags; ``"auto"`` chooses 1 or 2 by ``selection``.
    rate_term : {True, False, "auto"}
        Include ``C_xdot s`` (needed where the motion's rate itself acts, e.g. pitch
        with ``q = alphadot``).
    selection : {"bic", "aicc", "cv"}
        Order criterion for the "auto" choices of a frequency fit: Schwarz's BIC
        (default) or corrected AIC (``-2 log L = chi2`` when standard errors are given,
        ``m log(chi2/m)`` otherwise), or leave-one-frequency-out cross-validation. A
        two-lag candidate is only eligible when every lag is significant (gains and
        ``T`` at least 2 standard errors from zero, the two ``T`` apart by 2 combined
        errors) and resolved by the band (``T omega_max >= 0.3``,
        ``T omega_min <= 10``). ``fit_time`` chooses "auto" orders by held-out
        contiguous time blocks instead.
    t_bounds : (float, float), optional
        Search range of ``T`` [units of l/2V]; default ``(0.05/omega_max, 50/omega_min)``.

    Fitted attributes
    -----------------
    n_lags_ : int
    rate_term_ : bool
    c_att_, c_dot_ : float
        Attached-flow gain and rate term [per rad] (``c_dot_ = 0`` without the term).
    c_sep_, T_ : ndarray
        Separated gains [per rad] and time constants [l/2V], dominant lag first
        (largest ``|C_sep|``).
    c_att_se_, c_dot_se_ : float; c_sep_se_, T_se_ : ndarray
        Standard errors.
    cov_ : ndarray
        Parameter covariance, order ``[c_att, (c_dot), c_sep..., T...]``.
    bias_ : float
        Response at zero motion (time-domain fit; 0 after a frequency fit).
    selection_ : list of dict
        One row per candidate tried: ``n_lags``, ``rate_term``, ``chi2``, ``n_params``,
        ``score``, ``chosen``.
    fit_domain_ : {"frequency", "time"}
    """

    def __init__(
        self,
        n_lags: int | str = 1,
        rate_term: bool | str = True,
        selection: str = "bic",
        t_bounds: tuple[float, float] | None = None,
    ) -> None:
        if n_lags not in (1, 2, "auto"):
            raise ValueError(f"n_lags must be 1, 2 or 'auto', got {n_lags!r}")
        if rate_term not in (True, False, "auto"):
            raise ValueError(f"rate_term must be True, False or 'auto', got {rate_term!r}")
        if selection not in ("bic", "aicc", "cv"):
            raise ValueError(f"selection must be 'bic', 'aicc' or 'cv', got {selection!r}")
        self.n_lags = n_lags
        self.rate_term = rate_term
        self.selection = selection
        self.t_bounds = t_bounds

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_params(
        cls,
        c_att: float,
        c_sep: ArrayLike,
        time_constant: ArrayLike,
        c_dot: float = 0.0,
        bias: float = 0.0,
    ) -> TransferFunctionModel:
        """A model with given parameters (e.g. the paper's ``-0.25 + 0.55/(1 + 4 s)``)."""
        cs = np.atleast_1d(np.asarray(c_sep, dtype=float))
        Ts = np.atleast_1d(np.asarray(time_constant, dtype=float))
        m = cls(n_lags=int(cs.size) if cs.size in (1, 2) else 1, rate_term=bool(c_dot))
        m._set(float(c_att), float(c_dot), cs, Ts, bool(c_dot), None, "given")
        m.bias_ = float(bias)
        return m

    def _set(self, c_att, c_dot, cs, Ts, rate, cov, domain) -> None:
        order = np.argsort(-np.abs(cs))
        cs, Ts = cs[order], Ts[order]
        n = cs.size
        self.n_lags_ = int(n)
        self.rate_term_ = bool(rate)
        self.c_att_ = float(c_att)
        self.c_dot_ = float(c_dot) if rate else 0.0
        self.c_sep_ = cs
        self.T_ = Ts
        self.fit_domain_ = domain
        if cov is None:
            k = 1 + int(rate) + 2 * n
            cov = np.full((k, k), np.nan)
        else:
            # reorder lag blocks of the covariance
            base = 1 + int(rate)
            idx = list(range(base)) + [base + i for i in order] + [base + n + i for i in order]
            cov = cov[np.ix_(idx, idx)]
        self.cov_ = cov
        se = np.sqrt(np.clip(np.diag(cov), 0, None))
        base = 1 + int(rate)
        self.c_att_se_ = float(se[0])
        self.c_dot_se_ = float(se[1]) if rate else float("nan")
        self.c_sep_se_ = se[base : base + n]
        self.T_se_ = se[base + n :]

    # ---------------------------------------------------------------- frequency fit
    def fit(self, *args, **kwargs) -> TransferFunctionModel:
        """Joint weighted nonlinear least squares over frequency.

        Parameters
        ----------
        omega_hat, static_deriv, dynamic_deriv : array_like
            Measured derivatives versus reduced frequency (or one
            :class:`~rollpipe.physics.oscillation.FrequencyResponse`).
        static_se, dynamic_se : array_like, optional
            Standard errors (weights); equal weights without them.

        Notes
        -----
        First order, per lag: in-phase ``C_att + C_sep/(1 + W^2 T^2)``, quadrature/W
        ``C_xdot - C_sep T/(1 + W^2 T^2)`` (``W = omega_hat``). The weighted residuals of
        both derivatives are minimised jointly. The model is linear in the gains for
        fixed ``T``: a grid over ``log T`` (variable projection) gives the start, then
        Levenberg-Marquardt on all parameters (``log T``). Covariance
        ``s^2 (J'J)^-1`` with ``J`` the weighted Jacobian and ``s^2`` the reduced
        chi-square (so mis-stated standard errors or model error widen it); see
        :func:`~rollpipe.models.atf_fit_freq.fit_transfer_function_frequency`.
        """
        om, st, dy, ss, ds, known = frequency_data(*args, **kwargs)
        f, rows = fit_transfer_function_frequency(
            om,
            st,
            dy,
            ss,
            ds,
            order_candidates(self.n_lags, self.rate_term),
            selection=self.selection,
            t_bounds=self.t_bounds,
            known_scale=known,
        )
        self._set(f["c_att"], f["c_dot"], f["c_sep"], f["T"], f["rate"], f["cov"], "frequency")
        self.bias_ = 0.0
        self.chi2_ = f["chi2"]
        self.dof_ = 2 * om.size - f["n_params"]
        self.selection_ = rows
        return self

    # ---------------------------------------------------------------- time fit
    def fit_time(
        self,
        time_s: ArrayLike,
        motion_rad: ArrayLike,
        response: ArrayLike,
        *,
        velocity_mps: float,
        length_m: float,
        mask: ArrayLike | None = None,
        t_bounds: tuple[float, float] | None = None,
        hold: str = "foh",
        n_blocks: int = 4,
    ) -> TransferFunctionModel:
        """Output-error fit to a time history (the lag states simulated on the motion).

        Parameters
        ----------
        time_s, motion_rad, response : array_like
            Time [s], motion [rad], response [-].
        velocity_mps, length_m : float
            ``V`` [m/s], ``l`` [m].
        mask : array_like of bool, optional
            Samples whose residuals enter the fit (the lag is simulated on the whole
            motion record, so held-out blocks stay held out without breaking the
            state).
        t_bounds : (float, float), optional
            Range of ``T`` [l/2V]; default ``(2 dt, record length)`` in ``l/2V`` units.
        hold : {"foh", "zoh"}
            Discretisation of the lag (:func:`~rollpipe.models.atf_lags.lag_response`).
        n_blocks : int
            Contiguous blocks of the fitted samples
            (:func:`~rollpipe.models.blocks.contiguous_blocks`) used to choose "auto"
            orders by held-out residuals.

        Notes
        -----
        ``y = bias + C_att x + C_xdot xdot l/2V + sum_i C_sep,i z_i``,
        ``T_i (l/2V) z_i' + z_i = x``. Variable projection: for given ``T`` the gains and
        the bias are linear least squares; ``log T`` is optimised on top. The covariance
        is the Newey-West sandwich of the full Jacobian (gains and ``T``) on the fitted
        samples (:func:`~rollpipe.physics.stats.spectral_covariance`; Newey-West on
        a non-uniform grid), so coloured residuals are allowed for; see
        :func:`~rollpipe.models.atf_fit_time.fit_transfer_function_time`.
        """
        t, x, y, m = time_data(time_s, motion_rad, response, mask)
        f, rows = fit_transfer_function_time(
            t,
            x,
            y,
            m,
            order_candidates(self.n_lags, self.rate_term),
            velocity_mps=velocity_mps,
            length_m=length_m,
            t_bounds=t_bounds,
            hold=hold,
            n_blocks=n_blocks,
        )
        self._set(f["c_att"], f["c_dot"], f["c_sep"], f["T"], f["rate"], f["cov"], "time")
        self.bias_ = f["bias"]
        self.bias_se_ = f["bias_se"]
        self.residual_rms_ = f["residual_rms"]
        self.selection_ = rows
        self.hold_ = hold
        return self

    # ---------------------------------------------------------------- evaluation
    def frequency_response(self, omega_hat: ArrayLike) -> NDArray:
        """``G(i omega_hat)`` [per rad].

        See :func:`~rollpipe.models.atf_forms.transfer_function_response`.
        """
        _check_fitted(self, "c_att_")
        return transfer_function_response(omega_hat, self.c_att_, self.c_dot_, self.c_sep_, self.T_)

    def simulate(
        self,
        time_s: ArrayLike,
        motion_rad: ArrayLike,
        *,
        velocity_mps: float,
        length_m: float,
        offset: float | None = None,
        hold: str = "foh",
    ) -> NDArray:
        """Response to a measured motion, the lag states discretised exactly [-].

        ``offset`` defaults to ``bias_``; lags start in steady state on the first sample.
        """
        _check_fitted(self, "c_att_")
        t = np.asarray(time_s, dtype=float)
        x = np.asarray(motion_rad, dtype=float)
        k = length_m / (2.0 * velocity_mps)
        y = (self.bias_ if offset is None else offset) + self.c_att_ * x
        if self.rate_term_:
            y = y + self.c_dot_ * rate_hat(t, x, velocity_mps, length_m)
        for c, T in zip(self.c_sep_, self.T_, strict=True):
            y = y + c * lag_response(t, x, T * k, hold)
        return y

    def time_constants_s(self, velocity_mps: float, length_m: float) -> NDArray:
        """``T_i l / 2V`` [s]."""
        _check_fitted(self, "T_")
        return atf_time_constant_s(self.T_, velocity_mps, length_m)

    def normalised(self) -> NormalisedTransferFunction:
        """The paper's normalised form, e.g. ``0.30 (1 - 3.33 s)/(1 + 4 s)``."""
        _check_fitted(self, "c_att_")
        return normalised_form(self.c_att_, self.c_sep_, self.T_, self.c_dot_)

    def summary(self, velocity_mps: float | None = None, length_m: float | None = None) -> dict:
        """Scalars in the verdict table's ATF names (OUTPUT_FORMAT.md)."""
        _check_fitted(self, "c_att_")
        nan = float("nan")

        def at(a, i):
            return float(a[i]) if len(a) > i else nan

        out = {
            "atf_order": self.n_lags_,
            "atf_T": at(self.T_, 0),
            "atf_T2": at(self.T_, 1),
            "atf_c_att": self.c_att_,
            "atf_c_sep": at(self.c_sep_, 0),
            "atf_c_sep2": at(self.c_sep_, 1),
            "atf_c_dot": self.c_dot_ if self.rate_term_ else nan,
            "atf_T_se": at(self.T_se_, 0),
            "atf_c_att_se": self.c_att_se_,
        }
        if velocity_mps is not None and length_m is not None:
            ts = atf_time_constant_s(self.T_, velocity_mps, length_m)
            out["atf_time_constant_s"] = at(np.atleast_1d(ts), 0)
            out["atf_time_constant2_s"] = at(np.atleast_1d(ts), 1)
        return out
