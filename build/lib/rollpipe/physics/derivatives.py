"""Roll-derivative conventions: input names, the rig's path directions, the paper's combinations.

Conventions (the first paper's, Eqs. 3, 4, 8-10; angles in rad, rates as hat rates
``r b/2V``):

- partials ``Clp = dCl/dp_hat``, ``Clbeta = dCl/dbeta`` [1/rad],
  ``Clbetadot = dCl/dbetadot_hat``, ``Clphi = dCl/dphi`` [1/rad],
  ``Clalpha``, ``Clalphadot`` likewise, ``Cl_alpha_phi = d2Cl/dalpha dphi`` [1/rad^2];
- ``(Clp)_osc = Clp + Clbetadot sin(alpha)`` (Eq. 8);
- ``C_phi = Clphi + Cl_alpha_phi alpha`` [1/rad] (Eq. 4, the paper's sign: its Eq. 2
  has ``+C_phi phi`` on the left, so *its* ``C_phi`` there is positive when restoring
  only with the opposite sign; rollpipe keeps Eq. 4 as written);
- ``C_phidot = (Clp + Clbetadot dbeta/dphi) b/2V`` [1/(rad/s)] (Eq. 3);
- contributions ``dCl_phi = Clphi phi``, ``dCl_alphaphi = Cl_alpha_phi alpha phi``
  (Eq. 9) and ``dCl_osc = Clp p_hat + Clbetadot betadot_hat sin(alpha)`` (Eq. 10) [-].

The totals along the rig's path, which one run does determine (DOMAIN.md):

- ``dcl_dphi_total = dCl/dphi`` with alpha and beta following the kinematics
  (``dalpha/dphi = -sin(phi) tan(theta) cos^2(alpha)``, ``dbeta/dphi = sin(alpha)``)
  and the rates fixed [1/rad]; rollpipe's stiffness is ``K = -dcl_dphi_total``,
  positive when restoring;
- ``damping_total = Clp + Clbetadot dbeta/dphi + Clalphadot dalpha/dphi`` [-]: the
  derivative along ``p_hat`` with ``betadot_hat`` and ``alphadot_hat`` following it.
  Derivative sign: negative is damped (stable), positive destabilising.

Everything here is kinematics on the model's input names; the derivatives of a
fitted model along these directions are in :mod:`rollpipe.models.model_derivatives`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from rollpipe.physics.kinematics import ftr_alpha_beta, ftr_path_slopes, roll_from_sideslip

ALPHA, BETA, PHI = "alpha_rad", "beta_rad", "phi_rad"
P_HAT, ALPHADOT, BETADOT = "p_hat", "alphadot_hat", "betadot_hat"
#: inputs whose products with each other may form a kinematic relation
ANGLE_INPUTS = frozenset({ALPHA, BETA, PHI, "theta_rad"})


def axis(names: Sequence[str], name: str, n: int) -> NDArray[np.float64]:
    """Direction of one input (zeros if the model has no such input)."""
    out = np.zeros((n, len(names)))
    if name in names:
        out[:, list(names).index(name)] = 1.0
    return out


def roll_angle(
    X: NDArray[np.float64], names: Sequence[str], theta_rad: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Roll angle at each row of the model inputs ``X`` [rad].

    The ``phi_rad`` input when the model has it, else from the sideslip input
    (:func:`~rollpipe.physics.kinematics.roll_from_sideslip` at the sting pitch
    ``theta_rad`` [rad]), else zeros.
    """
    names = list(names)
    if PHI in names:
        return X[:, names.index(PHI)]
    if BETA not in names:
        return np.zeros(X.shape[0])
    return roll_from_sideslip(X[:, names.index(BETA)], theta_rad)


def path_directions(
    names: Sequence[str], phi_rad: NDArray[np.float64], theta_rad: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Directions of the two path totals in the model's input space.

    Returns
    -------
    stiffness_dir, damping_dir : ndarray, shape (n, d)
        ``d(inputs)/dphi`` at fixed rates, and ``d(inputs)/dp_hat`` with the other
        hat rates following (``dbeta/dphi``, ``dalpha/dphi`` from the kinematics).
    """
    n = phi_rad.size
    dadphi, dbdphi = ftr_path_slopes(phi_rad, theta_rad)
    stiff = axis(names, PHI, n) + axis(names, ALPHA, n) * dadphi[:, None]
    stiff += axis(names, BETA, n) * dbdphi[:, None]
    damp = axis(names, P_HAT, n) + axis(names, BETADOT, n) * dbdphi[:, None]
    damp += axis(names, ALPHADOT, n) * dadphi[:, None]
    return stiff, damp


def data_stiffness_direction(
    names: Sequence[str],
    phi_rad: NDArray[np.float64],
    theta_rad: NDArray[np.float64],
    p_hat: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``d(inputs)/dphi`` at fixed ``p_hat``: the direction the data can move in.

    At fixed roll rate the other hat rates follow phi (``betadot_hat = sin(alpha)
    p_hat``, ``alphadot_hat = (dalpha/dphi) p_hat``), so ``dcl_dphi_total``'s
    fixed-rates direction leaves the data; this one does not. The two derivatives
    differ by ``Clbetadot d(betadot_hat)/dphi + Clalphadot d(alphadot_hat)/dphi``.
    """
    n = phi_rad.size
    stiff, _ = path_directions(names, phi_rad, theta_rad)
    alpha, _ = ftr_alpha_beta(phi_rad, theta_rad)
    dadphi, _ = ftr_path_slopes(phi_rad, theta_rad)
    tt = np.tan(theta_rad)
    d2a = (
        -np.cos(phi_rad) * tt * np.cos(alpha) ** 2
        + np.sin(phi_rad) * tt * np.sin(2 * alpha) * dadphi
    )
    stiff = stiff + axis(names, BETADOT, n) * (np.cos(alpha) * dadphi * p_hat)[:, None]
    return stiff + axis(names, ALPHADOT, n) * (d2a * p_hat)[:, None]


def paper_combinations(
    d: dict[str, NDArray[np.float64]],
    alpha_rad: NDArray[np.float64],
    phi_rad: NDArray[np.float64],
    p_hat: NDArray[np.float64],
    betadot_hat: NDArray[np.float64],
    dbeta_dphi: NDArray[np.float64],
    b_over_2v_s: float,
) -> dict[str, NDArray[np.float64]]:
    """The paper's combinations (Eqs. 3, 4, 8-10) from the partials in ``d``."""
    sin_a = np.sin(alpha_rad)
    return {
        "clp_osc": d["clp"] + d["clbetadot"] * sin_a,
        "c_phi": d["clphi"] + d["cl_alpha_phi"] * alpha_rad,
        "c_phidot": (d["clp"] + d["clbetadot"] * dbeta_dphi) * b_over_2v_s,
        "dcl_phi": d["clphi"] * phi_rad,
        "dcl_alphaphi": d["cl_alpha_phi"] * alpha_rad * phi_rad,
        "dcl_osc": d["clp"] * p_hat + d["clbetadot"] * betadot_hat * sin_a,
    }
