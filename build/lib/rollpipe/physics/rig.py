"""Free-to-roll rig physics: the rig's constants, bearing friction and normal force.

:class:`RigParams` holds the true constants of one run (inertia, flow, bearing,
normal-force slope, roll stop); :func:`rig_from_metadata` builds them from a run's
metadata, :func:`rig_loads` evaluates the kinematics and the bearing loads of a
motion, :func:`roll_acceleration` its acceleration. The equation of motion is integrated in :mod:`rollpipe.physics.rig_integrator`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rollpipe.physics.friction import coulomb_viscous_torque
from rollpipe.physics.kinematics import bearing_radial_load, ftr_alpha_beta, ftr_rates


@dataclass(frozen=True)
class RigParams:
    """Physical constants of one free-to-roll run (true values, SI units).

    Attributes
    ----------
    theta_rad : float
        Sting pitch [rad].
    ixx_kgm2 : float
        Roll inertia of the model and the rotating parts [kg m^2], > 0.
    qbar_pa, area_m2, span_m, velocity_mps : float
        Dynamic pressure [Pa], reference area [m^2], span [m], flow velocity [m/s].
    weight_n, counterweight_n : float
        Model weight and counterweight [N] (radial bearing load).
    bearing_radius_m, bearing_mu : float
        Effective friction radius [m] and Coulomb coefficient [-].
    viscous_nms : float
        Viscous bearing coefficient [N m s/rad].
    static_friction_factor : float
        Static over sliding friction, >= 1 [-].
    cn0, cn_alpha : float
        Normal-force coefficient at zero alpha [-] and its slope [1/rad].
    roll_stop_rad : float or None
        Roll stop [rad] (none: free).
    restitution : float
        Rate kept (reversed) at a roll-stop impact [-].
    """

    theta_rad: float
    ixx_kgm2: float
    qbar_pa: float
    area_m2: float
    span_m: float
    velocity_mps: float
    weight_n: float = 0.0
    counterweight_n: float = 0.0
    bearing_radius_m: float = 0.0
    bearing_mu: float = 0.0
    viscous_nms: float = 0.0
    static_friction_factor: float = 1.0
    cn0: float = 0.0
    cn_alpha: float = 0.0
    roll_stop_rad: float | None = None
    restitution: float = 0.3

    def __post_init__(self) -> None:
        if not self.ixx_kgm2 > 0:
            raise ValueError(f"ixx_kgm2: expected a number > 0, found {self.ixx_kgm2!r}")
        if self.static_friction_factor < 1:
            raise ValueError("static_friction_factor: expected >= 1")

    @property
    def moment_scale_nm(self) -> float:
        """``qbar S b`` [N m per unit Cl]."""
        return self.qbar_pa * self.area_m2 * self.span_m

    @property
    def b_over_2v(self) -> float:
        """``b / 2V`` [s]: hat rate per dimensional rate."""
        return self.span_m / (2.0 * self.velocity_mps)


def normal_force(
    alpha_rad: ArrayLike, qbar_pa: float, area_m2: float, cn0: float, cn_alpha: float
) -> NDArray:
    """Aerodynamic normal force, positive in the lift direction [N].

    Notes
    -----
    ``F_N = qbar S (CN0 + CN_alpha alpha)`` (``CN_alpha`` per rad).
    """
    return qbar_pa * area_m2 * (cn0 + cn_alpha * np.asarray(alpha_rad, dtype=float))


def normal_force_coefficients(
    normal_force_n: ArrayLike, qbar_pa: ArrayLike, area_m2: float, alpha_rad: ArrayLike
) -> tuple[float, float]:
    """``(CN0, CN_alpha)`` of a measured normal force: least squares of ``F_N / (qbar S)``.

    Parameters
    ----------
    normal_force_n : array_like
        Balance normal force [N].
    qbar_pa : array_like
        Dynamic pressure per sample [Pa].
    area_m2 : float
        Reference area [m^2].
    alpha_rad : array_like
        Angle of attack per sample [rad].

    Returns
    -------
    cn0 : float
        Normal-force coefficient at zero alpha [-].
    cn_alpha : float
        Its slope [1/rad] (the inverse of :func:`normal_force`).

    Notes
    -----
    Samples with a non-finite force or ``qbar <= 0`` are left out.
    """
    fn = np.asarray(normal_force_n, dtype=float)
    qs = np.asarray(qbar_pa, dtype=float) * area_m2
    a = np.asarray(alpha_rad, dtype=float)
    ok = np.isfinite(fn) & (qs > 0)
    design = np.column_stack([np.ones(ok.sum()), a[ok]])
    coef, *_ = np.linalg.lstsq(design, fn[ok] / qs[ok], rcond=None)
    return float(coef[0]), float(coef[1])


def friction_torque(
    p_rad_s: ArrayLike,
    radial_load_n: ArrayLike,
    bearing_mu: float,
    bearing_radius_m: float,
    viscous_nms: float,
) -> NDArray:
    """Bearing friction torque of a moving model, signed like ``p`` [N m].

    Parameters
    ----------
    p_rad_s : array_like
        Roll rate [rad/s].
    radial_load_n : array_like
        Radial bearing load ``N`` [N] (RUN_FORMAT.md).
    bearing_mu : float
        Coulomb friction coefficient [-].
    bearing_radius_m : float
        Effective friction radius [m].
    viscous_nms : float
        Viscous coefficient [N m s/rad].

    Notes
    -----
    ``T_f = mu r N sign(p) + c p``; it enters the rig equation as
    ``Ixx phi'' = qbar S b Cl - T_f``. At ``p = 0`` (stuck) the holding torque is
    whatever balances the aerodynamic moment, up to the static limit; this function
    returns 0 there.
    """
    return coulomb_viscous_torque(
        p_rad_s, radial_load_n, bearing_mu * bearing_radius_m, viscous_nms
    )


def radial_load(
    alpha_rad: ArrayLike,
    phi_rad: ArrayLike,
    theta_rad: float,
    qbar_pa: float,
    area_m2: float,
    cn0: float,
    cn_alpha: float,
    weight_n: float,
    counterweight_n: float,
) -> NDArray:
    """Radial bearing load from the aerodynamic normal force and the weights [N]."""
    fn = normal_force(alpha_rad, qbar_pa, area_m2, cn0, cn_alpha)
    return bearing_radial_load(fn, weight_n, counterweight_n, theta_rad, phi_rad)


def rig_loads(
    phi_rad: ArrayLike, p_rad_s: ArrayLike, stuck: ArrayLike, rig: RigParams
) -> dict[str, NDArray]:
    """Vectorised kinematics, normal force, radial load and friction torque of a motion.

    At rest (``stuck``) the friction torque is reported as NaN-free 0 here; the holding
    torque equals the aerodynamic moment and is not friction of a sliding bearing.
    """
    phi = np.asarray(phi_rad, dtype=float)
    p = np.asarray(p_rad_s, dtype=float)
    alpha, beta = ftr_alpha_beta(phi, rig.theta_rad)
    alphadot, betadot = ftr_rates(phi, rig.theta_rad, p)
    fn = normal_force(alpha, rig.qbar_pa, rig.area_m2, rig.cn0, rig.cn_alpha)
    n = radial_load(
        alpha,
        phi,
        rig.theta_rad,
        rig.qbar_pa,
        rig.area_m2,
        rig.cn0,
        rig.cn_alpha,
        rig.weight_n,
        rig.counterweight_n,
    )
    tf = friction_torque(p, n, rig.bearing_mu, rig.bearing_radius_m, rig.viscous_nms)
    tf = np.where(np.asarray(stuck, dtype=bool), 0.0, tf)
    return {
        "alpha": alpha,
        "beta": beta,
        "alphadot": alphadot,
        "betadot": betadot,
        "normal_force_n": fn,
        "radial_load_n": n,
        "friction_nm": tf,
    }


def roll_acceleration(
    cl: ArrayLike, friction_nm: ArrayLike, stuck: ArrayLike, rig: RigParams
) -> NDArray:
    """Roll acceleration of the rig equation [rad/s^2], 0 while the bearing holds.

    Parameters
    ----------
    cl : array_like
        Total rolling-moment coefficient on the model, ``Cl_aero + Cl_forcing`` [-]
        (what an ideal balance reads).
    friction_nm : array_like
        Bearing torque ``T_f`` of the moving model [N m] (:func:`friction_torque`).
    stuck : array_like of bool
        At rest on the bearing (static friction holds the moment).
    rig : RigParams
        Inertia and ``qbar S b``.

    Notes
    -----
    ``Ixx phi'' = qbar S b Cl - T_f`` while moving, ``phi'' = 0`` while stuck.
    """
    acc = (
        rig.moment_scale_nm * np.asarray(cl, dtype=float) - np.asarray(friction_nm, dtype=float)
    ) / rig.ixx_kgm2
    return np.where(np.asarray(stuck, dtype=bool), 0.0, acc)


def rig_from_metadata(meta: dict[str, Any], friction: bool = False) -> RigParams:
    """Rig constants from a free-to-roll run's metadata (RUN_FORMAT.md keys).

    The default is the discrepancy loop's baseline, an ideal rig: the stated inertia
    and no bearing friction. ``friction=True`` adds the Coulomb part from
    ``bearing_mu``, ``bearing_radius_m`` and the weights (no normal-force slope: the
    radial load then uses the weights only, unless the caller replaces ``cn_alpha``).
    """
    stop = meta.get("roll_stop_deg")
    return RigParams(
        theta_rad=math.radians(float(meta["theta_deg"])),
        ixx_kgm2=float(meta["ixx_kgm2"]),
        qbar_pa=float(meta["qbar_pa"]),
        area_m2=float(meta["area_m2"]),
        span_m=float(meta["span_m"]),
        velocity_mps=float(meta["velocity_mps"]),
        weight_n=float(meta.get("weight_n", 0.0) or 0.0),
        counterweight_n=float(meta.get("counterweight_n", 0.0) or 0.0),
        bearing_radius_m=float(meta.get("bearing_radius_m", 0.0) or 0.0) if friction else 0.0,
        bearing_mu=float(meta.get("bearing_mu", 0.0) or 0.0) if friction else 0.0,
        roll_stop_rad=math.radians(float(stop)) if stop is not None else None,
    )
