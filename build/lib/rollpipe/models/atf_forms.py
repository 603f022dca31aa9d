"""The paper's closed forms around the aerodynamic transfer function (second paper).

- :func:`transfer_function_response`: the ATF itself,
  ``G(i omega_hat) = C_att + C_xdot i omega_hat + sum_i C_sep,i / (1 + i omega_hat T_i)``;
- :func:`separated_gain`, :func:`steady_dynamic_derivative`,
  :func:`atf_time_constant_s`: the relations between the ATF's parameters and the
  measured derivatives (its Eqs. 13, 18b and the time constant in seconds);
- :class:`NormalisedTransferFunction`, :func:`normalised_form`: the paper's normalised
  writing ``0.30 (1 - 3.33 s)/(1 + 4 s)`` (Eq. 25).

The estimators are in :mod:`rollpipe.models.atf`, the cross-plot estimate (Eq. 21) in
:mod:`rollpipe.models.atf_compare`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


def transfer_function_response(
    omega_hat: ArrayLike, c_att: float, c_dot: float, c_sep: ArrayLike, time_constant: ArrayLike
) -> NDArray:
    """The aerodynamic transfer function on the frequency axis.

    Parameters
    ----------
    omega_hat : array_like
        Reduced frequency ``omega l / 2V`` [-].
    c_att, c_dot : float
        Attached-flow gain and rate term ``C_xdot`` [per rad].
    c_sep, time_constant : array_like
        Separated-flow gains [per rad] and nondimensional time constants [units of
        ``l / 2V``], one per lag (empty for none).

    Returns
    -------
    ndarray of complex
        ``G(i omega_hat) = C_att + C_xdot s + sum_i C_sep,i / (1 + T_i s)``,
        ``s = i omega_hat`` [per rad].
    """
    s = 1j * np.asarray(omega_hat, dtype=float)
    g = c_att + c_dot * s
    for c, t in zip(np.atleast_1d(c_sep), np.atleast_1d(time_constant), strict=True):
        g = g + c / (1.0 + t * s)
    return g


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
