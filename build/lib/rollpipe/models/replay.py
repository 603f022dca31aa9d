"""Simulate the rig with an identified roll model: the discrepancy loop's "show" step.

DOMAIN.md, "Simulation, discrepancy and extension". On the free-to-roll rig every
state input of a roll model is a function of ``(phi, p)`` (the kinematics fix alpha,
beta and their rates at the sting pitch), so the identified fuzzy model *is* a
function ``Cl(phi, p)`` in the rig: :class:`TabulatedAero` evaluates it once on a
fine ``(phi, p)`` grid (one batched ``predict``) and interpolates bilinearly inside
the integrator (:func:`rollpipe.physics.rig_integrator.simulate_ftr`, which supplies
friction, sticking and the roll stop). Inputs that are not states (``k_local``, ``mach``,
``qbar_pa``) are held at their run medians.

- :func:`replay_windows`: restart the simulation from the measured ``(phi, p)`` at
  the start of each window and integrate over the window;
- :func:`replay_run`: integrate the whole run from its first measured state.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from rollpipe.physics import kinematics as kin
from rollpipe.physics.rig import RigParams
from rollpipe.physics.rig_integrator import simulate_ftr


def rig_inputs(
    phi: NDArray[np.float64],
    p: NDArray[np.float64],
    theta_rad: float,
    span_m: float,
    velocity_mps: float,
) -> dict[str, NDArray[np.float64]]:
    """Every state input of a roll model at roll angle ``phi`` [rad] and rate ``p`` [rad/s]."""
    alpha, beta = kin.ftr_alpha_beta(phi, theta_rad)
    alphadot, betadot = kin.ftr_rates(phi, theta_rad, p)
    return {
        "phi_rad": phi,
        "alpha_rad": alpha,
        "beta_rad": beta,
        "p_rad_s": p,
        "alphadot_rad_s": alphadot,
        "betadot_rad_s": betadot,
        "p_hat": kin.nondim_rate(p, span_m, velocity_mps),
        "alphadot_hat": kin.nondim_rate(alphadot, span_m, velocity_mps),
        "betadot_hat": kin.nondim_rate(betadot, span_m, velocity_mps),
    }


@dataclass
class TabulatedAero:
    """``Cl(phi, p)`` of a model on the rig, bilinear on a grid (module doc).

    Outside the grid the value at the nearest edge is used (the fuzzy model itself
    clamps its inputs to the end nodes).
    """

    phi_grid: NDArray[np.float64]
    p_grid: NDArray[np.float64]
    table: NDArray[np.float64]  #: shape (phi, p)

    @classmethod
    def from_model(
        cls,
        predict: Callable[[pd.DataFrame], NDArray[np.float64]],
        names: list[str],
        frame: pd.DataFrame,
        meta: dict,
        n_phi: int = 241,
        n_p: int = 121,
        margin: float = 0.25,
    ) -> TabulatedAero:
        """Tabulate ``predict`` (on a frame of the model inputs ``names``) over the run's range.

        The grid spans the run's roll angle and rate plus ``margin`` of their ranges.
        """
        phi = frame["phi_rad"].to_numpy(dtype=float)
        p = frame["p_rad_s"].to_numpy(dtype=float)
        lo, hi = float(phi.min()), float(phi.max())
        span = max(hi - lo, 1e-3)
        phi_grid = np.linspace(lo - margin * span, hi + margin * span, n_phi)
        pmax = max(float(np.max(np.abs(p))), 1e-3) * (1 + margin)
        p_grid = np.linspace(-pmax, pmax, n_p)
        pg, qg = np.meshgrid(phi_grid, p_grid, indexing="ij")
        theta = math.radians(float(meta["theta_deg"]))
        states = rig_inputs(
            pg.ravel(), qg.ravel(), theta, float(meta["span_m"]), float(meta["velocity_mps"])
        )
        cols = {}
        for name in names:
            if name in states:
                cols[name] = states[name]
            elif name in frame.columns:
                cols[name] = np.full(pg.size, float(np.nanmedian(frame[name].to_numpy(float))))
            else:
                raise ValueError(f"model input '{name}': not a rig state and not in the frame")
        table = np.asarray(predict(pd.DataFrame(cols)), dtype=float).reshape(pg.shape)
        return cls(phi_grid, p_grid, table)

    def __post_init__(self) -> None:
        self._phi0 = float(self.phi_grid[0])
        self._dphi = float(self.phi_grid[1] - self.phi_grid[0])
        self._p0 = float(self.p_grid[0])
        self._dp = float(self.p_grid[1] - self.p_grid[0])
        self._nphi = self.phi_grid.size
        self._np = self.p_grid.size
        self._rows = self.table.tolist()

    def cl(self, phi: float, p: float) -> float:
        """Bilinear ``Cl`` at one ``(phi [rad], p [rad/s])``."""
        u = (phi - self._phi0) / self._dphi
        v = (p - self._p0) / self._dp
        u = min(max(u, 0.0), self._nphi - 1.000001)
        v = min(max(v, 0.0), self._np - 1.000001)
        i, j = int(u), int(v)
        fu, fv = u - i, v - j
        r0, r1 = self._rows[i], self._rows[i + 1]
        return (r0[j] * (1 - fv) + r0[j + 1] * fv) * (1 - fu) + (
            r1[j] * (1 - fv) + r1[j + 1] * fv
        ) * fu

    def __call__(self, phi, p, alpha, beta, alphadot, betadot, t, x):  # noqa: ANN001, ANN204
        """``Cl`` at ``(phi, p)``: the integrator's ``aero_fn`` interface.

        :func:`rollpipe.physics.rig_integrator.simulate_ftr` calls it with angles [rad],
        rates [rad/s] and time [s]; only ``phi`` and ``p`` matter on the rig.
        """
        return self.cl(phi, p)


@dataclass(frozen=True)
class Window:
    """One replay window: sample range and the simulated roll angle over it."""

    start: int
    stop: int
    phi_sim: NDArray[np.float64]

    def residual(self, phi_meas: NDArray[np.float64]) -> NDArray[np.float64]:
        """Simulated minus measured roll angle over the window [rad]."""
        return self.phi_sim - phi_meas[self.start : self.stop]

    def rms_error(self, phi_meas: NDArray[np.float64]) -> float:
        """RMS of simulated minus measured roll angle over the window [rad]."""
        return float(np.sqrt(np.mean(self.residual(phi_meas) ** 2)))

    def sse(self, phi_meas: NDArray[np.float64]) -> float:
        """Sum of squared simulated-minus-measured roll angles over the window [rad^2]."""
        return float(np.sum(self.residual(phi_meas) ** 2))


def window_starts(n: int, dt: float, window_s: float, stride_s: float | None = None) -> list[int]:
    """Start indices of windows of ``window_s`` every ``stride_s`` (default ``window_s``)."""
    length = max(2, int(round(window_s / dt)))
    stride = max(1, int(round((stride_s or window_s) / dt)))
    return list(range(0, n - length + 1, stride))


def replay_windows(
    aero: TabulatedAero,
    rig: RigParams,
    t: NDArray[np.float64],
    phi: NDArray[np.float64],
    p: NDArray[np.float64],
    starts: list[int],
    length: int,
) -> list[Window]:
    """Simulate each window from the measured ``(phi, p)`` at its start."""
    out = []
    for s in starts:
        e = min(s + length, t.size)
        res = simulate_ftr(aero, t[s:e], float(phi[s]), float(p[s]), rig)
        out.append(Window(s, e, res.phi_rad))
    return out


def replay_run(
    aero: TabulatedAero,
    rig: RigParams,
    t: NDArray[np.float64],
    phi0: float,
    p0: float,
) -> NDArray[np.float64]:
    """Simulated roll angle over the whole run from its first measured state [rad]."""
    return simulate_ftr(aero, t, float(phi0), float(p0), rig).phi_rad
