"""Kinematics of the free-to-roll rig (RUN_FORMAT.md) and the bearing radial load."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def ftr_alpha_beta(phi_rad: ArrayLike, theta_rad: ArrayLike) -> tuple[NDArray, NDArray]:
    """Angle of attack and sideslip of a model rolling on a sting held at pitch ``theta``.

    Parameters
    ----------
    phi_rad : array_like
        Roll angle [rad].
    theta_rad : array_like
        Sting pitch attitude [rad] (the angle of attack at ``phi = 0``).

    Returns
    -------
    alpha_rad, beta_rad : ndarray
        Angle of attack and sideslip [rad].

    Notes
    -----
    ``sin(beta) = sin(phi) sin(theta)`` and ``tan(alpha) = cos(phi) tan(theta)``;
    ``arctan2`` keeps alpha on the right branch for ``|phi| > 90 deg``.
    """
    phi = np.asarray(phi_rad, dtype=float)
    theta = np.asarray(theta_rad, dtype=float)
    beta = np.arcsin(np.clip(np.sin(phi) * np.sin(theta), -1.0, 1.0))
    alpha = np.arctan2(np.cos(phi) * np.sin(theta), np.cos(theta))
    return alpha, beta


def roll_from_sideslip(beta_rad: ArrayLike, theta_rad: ArrayLike) -> NDArray:
    """Roll angle from the sideslip on the rig: ``sin(beta) = sin(phi) sin(theta)``.

    Parameters
    ----------
    beta_rad : array_like
        Sideslip [rad].
    theta_rad : array_like
        Sting pitch attitude [rad].

    Returns
    -------
    ndarray
        Roll angle [rad] on the branch ``|phi| <= 90 deg``.

    Notes
    -----
    ``phi = arcsin(clip(sin(beta) / max(sin|theta|, 1e-12), -1, 1))``: the floor keeps
    ``theta = 0`` finite (phi is then undetermined by beta), the clip keeps noisy
    data on the branch.
    """
    s = np.sin(beta_rad) / np.maximum(np.sin(np.abs(theta_rad)), 1e-12)
    return np.arcsin(np.clip(s, -1.0, 1.0))


def ftr_path_slopes(phi_rad: ArrayLike, theta_rad: ArrayLike) -> tuple[NDArray, NDArray]:
    """Slopes of alpha and beta along the rig's path at fixed ``theta``.

    Returns
    -------
    dalpha_dphi, dbeta_dphi : ndarray
        [rad/rad]. ``dbeta/dphi = sin(alpha)`` and
        ``dalpha/dphi = -sin(phi) tan(theta) cos^2(alpha)`` exactly.
    """
    phi = np.asarray(phi_rad, dtype=float)
    theta = np.asarray(theta_rad, dtype=float)
    alpha, _ = ftr_alpha_beta(phi, theta)
    return -np.sin(phi) * np.tan(theta) * np.cos(alpha) ** 2, np.sin(alpha)


def ftr_rates(
    phi_rad: ArrayLike,
    theta_rad: ArrayLike,
    p_rad_s: ArrayLike,
    thetadot_rad_s: ArrayLike = 0.0,
) -> tuple[NDArray, NDArray]:
    """Time rates of alpha and beta from the roll rate (and sting pitch rate).

    Returns
    -------
    alphadot_rad_s, betadot_rad_s : ndarray
        [rad/s].

    Notes
    -----
    Differentiating the kinematic relations:
    ``cos(beta) beta' = cos(phi) sin(theta) phi' + sin(phi) cos(theta) theta'`` and
    ``sec^2(alpha) alpha' = -sin(phi) tan(theta) phi' + cos(phi) sec^2(theta) theta'``.
    """
    phi = np.asarray(phi_rad, dtype=float)
    theta = np.asarray(theta_rad, dtype=float)
    p = np.asarray(p_rad_s, dtype=float)
    thetadot = np.asarray(thetadot_rad_s, dtype=float)
    alpha, beta = ftr_alpha_beta(phi, theta)
    betadot = (np.cos(phi) * np.sin(theta) * p + np.sin(phi) * np.cos(theta) * thetadot) / np.cos(
        beta
    )
    alphadot = np.cos(alpha) ** 2 * (
        -np.sin(phi) * np.tan(theta) * p + np.cos(phi) / np.cos(theta) ** 2 * thetadot
    )
    return alphadot, betadot


def bearing_radial_load(
    normal_force_n: ArrayLike,
    weight_n: float,
    counterweight_n: float,
    theta_rad: ArrayLike,
    phi_rad: ArrayLike,
) -> NDArray:
    """Radial load on the roll bearing [N].

    Parameters
    ----------
    normal_force_n : array_like
        Balance normal force, positive in the lift direction [N].
    weight_n, counterweight_n : float
        Model and counterweight weight [N].
    theta_rad, phi_rad : array_like
        Sting pitch and roll angle [rad].

    Notes
    -----
    ``W_r = (W + W_c) cos(theta)``, ``N = sqrt(F_N^2 + W_r^2 - 2 F_N W_r cos(phi))``
    (lift up, weight down at ``phi = 0``).
    """
    fn = np.asarray(normal_force_n, dtype=float)
    w_r = (weight_n + counterweight_n) * np.cos(np.asarray(theta_rad, dtype=float))
    n_sq = fn**2 + w_r**2 - 2.0 * fn * w_r * np.cos(np.asarray(phi_rad, dtype=float))
    return np.sqrt(np.maximum(n_sq, 0.0))


def nondim_rate(rate_rad_s: ArrayLike, span_m: float, velocity_mps: float) -> NDArray:
    """Nondimensional rate ``omega b / (2 V)`` [-]."""
    return np.asarray(rate_rad_s, dtype=float) * span_m / (2.0 * velocity_mps)
