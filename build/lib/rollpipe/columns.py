"""Canonical column names and units of rollpipe's artifacts (OUTPUT_FORMAT.md)."""

from __future__ import annotations

#: name -> (unit, meaning); angles in radians inside artifacts.
COLUMNS: dict[str, tuple[str, str]] = {
    "time_s": ("s", "sample time"),
    "phi_rad": ("rad", "roll angle (encoder)"),
    "p_rad_s": ("rad/s", "roll rate dphi/dt (smoothing differentiator)"),
    "pdot_rad_s2": ("rad/s^2", "roll acceleration"),
    "theta_rad": ("rad", "sting pitch attitude"),
    "alpha_rad": ("rad", "angle of attack (measured, else rig kinematics)"),
    "beta_rad": ("rad", "sideslip (measured, else rig kinematics)"),
    "alphadot_rad_s": ("rad/s", "rate of angle of attack"),
    "betadot_rad_s": ("rad/s", "rate of sideslip"),
    "p_hat": ("-", "p b / 2V"),
    "betadot_hat": ("-", "betadot b / 2V"),
    "alphadot_hat": ("-", "alphadot b / 2V"),
    "freq_local_hz": ("Hz", "local oscillation frequency (sliding harmonic fits)"),
    "k_local": ("-", "reduced frequency omega b / 2V"),
    "amp_local_rad": ("rad", "local oscillation amplitude of phi"),
    "mach": ("-", "Mach number"),
    "qbar_pa": ("Pa", "dynamic pressure"),
    "cl_balance": ("-", "balance rolling-moment coefficient L / (qbar S b)"),
    "motion_rad": ("rad", "forced oscillation: the motion variable"),
    "motion_rate_rad_s": ("rad/s", "forced oscillation: rate of the motion variable"),
    "motion_rate_hat": ("-", "forced oscillation: motion rate x l / 2V"),
    "response": ("-", "forced oscillation: the analysed coefficient"),
}

INGEST_FTR = (
    "time_s",
    "phi_rad",
    "p_rad_s",
    "pdot_rad_s2",
    "alpha_rad",
    "beta_rad",
    "alphadot_rad_s",
    "betadot_rad_s",
    "p_hat",
    "betadot_hat",
    "alphadot_hat",
    "k_local",
    "amp_local_rad",
    "cl_balance",
)
INGEST_FO = ("time_s", "motion_rad", "motion_rate_rad_s", "motion_rate_hat", "response")

#: the first paper's eight motion variables, as rollpipe columns
PAPER_INPUTS = (
    "alpha_rad",
    "beta_rad",
    "phi_rad",
    "p_hat",
    "k_local",
    "mach",
    "alphadot_hat",
    "betadot_hat",
)
#: the default inputs of a roll model: the instantaneous state and hat rates. ``k_local``
#: (a property of the motion's recent history, ill-defined when the model sits still)
#: and ``mach`` are left out: on a simulated free decay the search used ``k_local`` as
#: an amplitude proxy and the total damping came out with the wrong sign (RMS error 2.5x
#: the truth's RMS, 0.21x without it). List PAPER_INPUTS in the config to reproduce the
#: paper.
STATE_INPUTS = ("alpha_rad", "beta_rad", "phi_rad", "p_hat", "alphadot_hat", "betadot_hat")
#: every model input the rig's state (phi, p) fixes at a given sting pitch (the keys of
#: :func:`rollpipe.models.replay.rig_inputs`): the angles and all their rates, in rad/s
#: and as hat rates
RIG_STATE_COLUMNS = (
    "phi_rad",
    "alpha_rad",
    "beta_rad",
    "p_hat",
    "alphadot_hat",
    "betadot_hat",
    "p_rad_s",
    "alphadot_rad_s",
    "betadot_rad_s",
)
