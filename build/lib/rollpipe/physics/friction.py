"""Bearing friction of the free-to-roll rig: the paper's estimate and the inertial one."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def equivalent_harmonic_friction(
    p_rad_s: ArrayLike,
    radial_load_n: ArrayLike,
    coulomb_m: float,
    freq_hz: ArrayLike,
    amp_rad: ArrayLike,
) -> NDArray:
    """The paper's friction torque from the equivalent harmonic oscillation [N m].

    Parameters
    ----------
    p_rad_s : array_like
        Roll rate [rad/s].
    radial_load_n : array_like
        Radial bearing load ``N`` [N].
    coulomb_m : float
        ``mu r``: bearing friction coefficient times friction radius [m].
    freq_hz, amp_rad : array_like
        Local oscillation frequency [Hz] and amplitude [rad].

    Notes
    -----
    A Coulomb torque ``T_c = mu r N`` dissipates ``4 T_c A`` per cycle of an oscillation
    ``A sin(omega t)``; the viscous torque dissipating the same is ``c_eq p`` with
    ``c_eq = 4 T_c / (pi omega A)``. So ``T_f = 4 mu r N p / (pi omega A)``, signed like
    ``p`` (the paper: the modelled torque is positive and takes the sign of
    ``dphi/dt``). ``|p|/(omega A)`` is capped at 1.5 where the local fit sees no
    oscillation.
    """
    p = np.asarray(p_rad_s, dtype=float)
    omega_a = 2.0 * np.pi * np.asarray(freq_hz, dtype=float) * np.asarray(amp_rad, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(omega_a > 0, p / omega_a, np.sign(p) * 1.5)
    ratio = np.clip(ratio, -1.5, 1.5)
    return 4.0 / np.pi * coulomb_m * np.asarray(radial_load_n, dtype=float) * ratio


def coulomb_viscous_torque(
    p_rad_s: ArrayLike, radial_load_n: ArrayLike, coulomb_m: float, viscous_nms: float
) -> NDArray:
    """``T_f = mu r N sign(p) + c p`` [N m], signed like ``p``."""
    p = np.asarray(p_rad_s, dtype=float)
    return coulomb_m * np.asarray(radial_load_n, dtype=float) * np.sign(p) + viscous_nms * p


def inertial_residual_torque(
    pdot_rad_s2: ArrayLike, cl_balance: ArrayLike, ixx_kgm2: float, moment_scale_nm: ArrayLike
) -> NDArray:
    """``Ixx phi'' - qbar S b Cl_balance`` [N m], which equals ``-T_f`` on the rig."""
    return ixx_kgm2 * np.asarray(pdot_rad_s2, dtype=float) - np.asarray(
        moment_scale_nm, dtype=float
    ) * np.asarray(cl_balance, dtype=float)
