"""The paper's closed forms around the aerodynamic transfer function (second paper).

- :func:`separated_gain`, :func:`steady_dynamic_derivative`,
  :func:`atf_time_constant_s`: the relations between the ATF's parameters and the
  measured derivatives (its Eqs. 24-25 and the time constant in seconds);
- :class:`NormalisedTransferFunction`, :func:`normalised_form`: the paper's normalised
  writing ``0.30 (1 - 3.33 s)/(1 + 4 s)``;
- :class:`CrossPlotEstimate`, :func:`cross_plot_estimate`: the cross plot of dynamic
  against static derivative, a line of slope ``-T`` for one lag without a rate term.

Re-exported by :mod:`rollpipe.models.atf`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


def separated_gain(c_static0: float, c_att: float) -> float:
    """Separated-flow gain from the steady-state and attached-flow derivatives.

    Notes
    -----
    The paper's Eq. 18b: ``C_sep = C_x,0 - C_att`` [per rad].
    """
    return float(c_static0) - float(c_att)


def steady_dynamic_derivative(c_sep: ArrayLike, time_constant: ArrayLike) -> float:
    """Zero-frequency dynamic derivative of the lag terms.

    Notes
    -----
    The paper's Eq. 13 generalised to several lags: ``C_xdot,0 = -sum_i C_sep,i T_i``
    (plus any rate term ``C_xdot``). For the worked example ``-0.55 * 4 = -2.2``.
    """
    return float(-np.sum(np.asarray(c_sep, float) * np.asarray(time_constant, float)))


def atf_time_constant_s(time_constant: ArrayLike, velocity_mps: float, length_m: float):
    """Lag time constant in seconds.

    Parameters
    ----------
    time_constant : array_like
        Nondimensional ``T`` [units of ``l / 2V``].
    velocity_mps, length_m : float
        ``V`` [m/s], ``l`` [m].

    Returns
    -------
    float or ndarray
        ``T l / (2 V)`` [s].
    """
    out = np.asarray(time_constant, dtype=float) * length_m / (2.0 * velocity_mps)
    return float(out) if out.ndim == 0 else out


def _poly_str(coefs: list[float], var: str = "s", digits: int = 2) -> str:
    terms = []
    for p, c in enumerate(coefs):
        if p > 0 and abs(c) < 0.5 * 10**-digits:
            continue
        mag = f"{abs(c):.{digits}f}".rstrip("0").rstrip(".") if p > 0 else f"{c:g}"
        body = mag if p == 0 else (f"{mag} {var}" if p == 1 else f"{mag} {var}^{p}")
        if p == 0:
            terms.append(body)
        else:
            terms.append(("- " if c < 0 else "+ ") + body)
    return " ".join(terms)


@dataclass(frozen=True)
class NormalisedTransferFunction:
    """``G(s) = gain * N(s) / D(s)`` with ``N(0) = D(0) = 1``.

    Attributes
    ----------
    gain : float
        Steady-state gain ``G(0)`` [per rad].
    numerator, denominator : tuple of float
        Ascending-power coefficients of ``N`` and ``D`` (leading 1).
    """

    gain: float
    numerator: tuple[float, ...]
    denominator: tuple[float, ...]

    def __call__(self, s: ArrayLike) -> NDArray:
        """Evaluate at complex nondimensional ``s``."""
        ss = np.asarray(s, dtype=complex)
        num = np.polynomial.polynomial.polyval(ss, self.numerator)
        den = np.polynomial.polynomial.polyval(ss, self.denominator)
        return self.gain * num / den

    def __str__(self) -> str:
        num = _poly_str(list(self.numerator))
        if len(self.denominator) == 1:
            return f"{self.gain:.2f} ({num})"
        return f"{self.gain:.2f} ({num})/({_poly_str(list(self.denominator))})"


def normalised_form(
    c_att: float, c_sep: ArrayLike = (), time_constant: ArrayLike = (), c_dot: float = 0.0
) -> NormalisedTransferFunction:
    """The paper's normalised form of a derivative model or an ATF (Eq. 25).

    Parameters
    ----------
    c_att : float
        Attached-flow (instantaneous) gain, or ``C_x`` of the derivative model [per rad].
    c_sep, time_constant : array_like
        Separated-flow gains [per rad] and nondimensional time constants (empty for the
        derivative model).
    c_dot : float
        Rate term ``C_xdot`` [per rad].

    Returns
    -------
    NormalisedTransferFunction
        ``str()`` gives e.g. ``0.30 (1 - 3.33 s)/(1 + 4 s)``.

    Notes
    -----
    ``G = [ (C_att + C_xdot s) D(s) + sum_i C_sep,i prod_{j != i}(1 + T_j s) ] / D(s)``
    with ``D = prod_i (1 + T_i s)``, then numerator divided by ``G(0)``. For the paper's
    example ``-0.25 + 0.55/(1 + 4 s) = (0.30 - 1.0 s)/(1 + 4 s) = 0.30 (1 - 3.33 s)/(1 + 4 s)``
    and ``0.30 - 2.2 s = 0.30 (1 - 7.33 s)``.
    """
    P = np.polynomial.polynomial
    cs = np.atleast_1d(np.asarray(c_sep, dtype=float))
    Ts = np.atleast_1d(np.asarray(time_constant, dtype=float))
    if cs.size != Ts.size:
        raise ValueError(f"c_sep has {cs.size} entries but time_constant has {Ts.size}")
    den = np.array([1.0])
    for T in Ts:
        den = P.polymul(den, [1.0, T])
    num = P.polymul([c_att, c_dot], den)
    for i, c in enumerate(cs):
        part = np.array([c])
        for j, T in enumerate(Ts):
            if j != i:
                part = P.polymul(part, [1.0, T])
        num = P.polyadd(num, part)
    num = np.trim_zeros(np.asarray(num, dtype=float), "b")
    gain = float(num[0])
    if gain == 0:
        raise ValueError("the steady-state gain is zero; the normalised form is undefined")
    return NormalisedTransferFunction(
        gain=gain, numerator=tuple(num / gain), denominator=tuple(den)
    )


# --------------------------------------------------------------------------------------
# Cross plot (the paper's Eq. 21)
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CrossPlotEstimate:
    """Line ``dynamic = slope * static + intercept`` and what it implies.

    Attributes
    ----------
    time_constant, time_constant_se : float
        ``T = -slope`` and its standard error [units of l/2V].
    c_att, c_att_se : float
        Intercept on the static axis ``C_att = -intercept / slope`` [per rad].
    slope, intercept : float
        The fitted line.
    """

    time_constant: float
    time_constant_se: float
    c_att: float
    c_att_se: float
    slope: float
    intercept: float


def cross_plot_estimate(
    static_deriv: ArrayLike, dynamic_deriv: ArrayLike, dynamic_se: ArrayLike | None = None
) -> CrossPlotEstimate:
    """The paper's cross-plot estimate of a single lag (no rate term).

    Parameters
    ----------
    static_deriv, dynamic_deriv : array_like
        Measured derivatives at several frequencies [per rad].
    dynamic_se : array_like, optional
        Standard errors of the dynamic derivatives (weights ``1/se^2``).

    Returns
    -------
    CrossPlotEstimate

    Notes
    -----
    First-order lag with ``C_xdot = 0`` (Eq. 21):
    ``C_xdot,Omega = -T (C_x,Omega - C_att)``, a straight line of slope ``-T`` crossing
    the static axis at ``C_att``. Weighted least squares of dynamic on static; the
    standard error of ``C_att`` by the delta method. Errors in the static derivative are
    ignored (as in the paper's graphical method), so with noisy static derivatives the
    slope is biased toward zero (attenuation).
    """
    x = np.asarray(static_deriv, dtype=float)
    y = np.asarray(dynamic_deriv, dtype=float)
    w = np.ones_like(y) if dynamic_se is None else 1.0 / np.asarray(dynamic_se, float) ** 2
    A = np.column_stack([x, np.ones_like(x)])
    sw = np.sqrt(w)
    coef, *_ = np.linalg.lstsq(A * sw[:, None], y * sw, rcond=None)
    r = (y - A @ coef) * sw
    dof = max(x.size - 2, 1)
    cov = np.linalg.pinv((A * sw[:, None]).T @ (A * sw[:, None])) * float(r @ r) / dof
    b, a = coef
    T = -b
    c_att = -a / b
    grad = np.array([a / b**2, -1.0 / b])
    return CrossPlotEstimate(
        time_constant=float(T),
        time_constant_se=float(np.sqrt(cov[0, 0])),
        c_att=float(c_att),
        c_att_se=float(np.sqrt(grad @ cov @ grad)),
        slope=float(b),
        intercept=float(a),
    )
