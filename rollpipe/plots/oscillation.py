"""Forced-oscillation plots: Bode, polar (Nyquist) and the paper's cross plot.

Each function builds a :class:`matplotlib.figure.Figure` on an Agg canvas (no pyplot,
no global state), draws the measured points with error bars (one standard error) and any
number of fitted models, returns the figure, and writes it atomically when given a path.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from rollpipe.io.atomic import atomic_path
from rollpipe.models.atf import QuasiSteadyModel, TransferFunctionModel
from rollpipe.physics.oscillation import FrequencyResponse
from rollpipe.plots._draw import fixed_margins
from rollpipe.stages._series import fr_from_dict

__all__ = ["bode_figure", "cross_plot_figure", "polar_figure", "save_figure"]

_STYLES = ["-", "--", "-.", ":"]


def save_figure(fig: Figure, path: str | os.PathLike, dpi: int = 130) -> None:
    """Write ``fig`` to ``path`` atomically (temporary file, then rename).

    The format follows the suffix of ``path`` (``.png``, ``.svg``, ``.pdf``).
    """
    fmt = os.fspath(path).rsplit(".", 1)[-1].lower()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi)


def _new_figure(nrows: int, figsize: tuple[float, float]) -> tuple[Figure, NDArray]:
    fig = Figure(figsize=figsize)  # fixed margins, no constrained layout: cheaper
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, 1, sharex=nrows > 1, squeeze=False)[:, 0]
    fixed_margins(fig)
    return fig, axes


def _grid(fr: FrequencyResponse | None, omega_hat: ArrayLike | None) -> NDArray:
    if omega_hat is not None:
        return np.asarray(omega_hat, dtype=float)
    if fr is not None and fr.omega_hat.size:
        lo, hi = float(fr.omega_hat.min()), float(fr.omega_hat.max())
        return np.logspace(np.log10(lo) - 0.3, np.log10(hi) + 0.3, 300)
    return np.logspace(-2, 1, 300)


def _finish(fig: Figure, path, title: str | None) -> Figure:
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig


def bode_figure(
    fr: FrequencyResponse | None = None,
    models: Mapping[str, object] | None = None,
    *,
    omega_hat: ArrayLike | None = None,
    normalise: bool = False,
    title: str | None = None,
    path: str | os.PathLike | None = None,
) -> Figure:
    """Bode plot: amplitude (ratio) and phase versus reduced frequency.

    Parameters
    ----------
    fr : FrequencyResponse, optional
        Measured points (error bars: one standard error).
    models : mapping of str to model, optional
        Label to a fitted model with ``frequency_response(omega_hat)``.
    omega_hat : array_like, optional
        Grid of the model curves [-]; default spans the measured points.
    normalise : bool
        Plot the paper's amplitude ratio ``|G| / |G(0)|`` (``G(0)`` of the first model)
        instead of ``|G|`` [per rad].
    title : str, optional
    path : path-like, optional
        Save the figure there (atomically).

    Returns
    -------
    Figure

    Notes
    -----
    Phase ``arg G`` [deg] (negative = lag). With ``var(Re G) = var(Im G) = s^2`` the
    standard errors are ``s`` on ``|G|`` and ``s / |G|`` [rad] on the phase.
    """
    models = dict(models or {})
    fig, (ax_a, ax_p) = _new_figure(2, (7.0, 6.0))
    w = _grid(fr, omega_hat)
    ref = 1.0
    if normalise:
        if not models:
            raise ValueError("normalise=True needs a model for G(0)")
        ref = abs(complex(np.atleast_1d(next(iter(models.values())).frequency_response(0.0))[0]))
    for i, (label, m) in enumerate(models.items()):
        g = np.asarray(m.frequency_response(w))
        ax_a.plot(w, np.abs(g) / ref, _STYLES[i % 4], color=f"C{i}", label=label)
        ax_p.plot(w, np.degrees(np.unwrap(np.angle(g))), _STYLES[i % 4], color=f"C{i}")
    if fr is not None:
        s = np.sqrt(0.5 * (fr.g_cov[:, 0, 0] + fr.g_cov[:, 1, 1]))
        amp = np.abs(fr.g)
        ax_a.errorbar(
            fr.omega_hat, amp / ref, yerr=s / ref, fmt="o", ms=3.5, color="k", label="measured"
        )
        ax_p.errorbar(
            fr.omega_hat,
            np.degrees(np.angle(fr.g)),
            yerr=np.degrees(s / amp),
            fmt="o",
            ms=3.5,
            color="k",
        )
    ax_a.set_xscale("log")
    ax_a.set_ylabel("amplitude ratio |G|/|G(0)| [-]" if normalise else "|G| [per rad]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("reduced frequency omega l/2V [-]")
    for ax in (ax_a, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    if models or fr is not None:
        ax_a.legend(loc="best", fontsize=8)
    return _finish(fig, path, title)


def polar_figure(
    fr: FrequencyResponse | None = None,
    models: Mapping[str, object] | None = None,
    *,
    omega_hat: ArrayLike | None = None,
    title: str | None = None,
    path: str | os.PathLike | None = None,
) -> Figure:
    """Polar (Nyquist) plot: ``Im G`` versus ``Re G`` [per rad], models over ``omega_hat``.

    Error bars are one standard error in each of ``Re G`` and ``Im G``.
    """
    models = dict(models or {})
    fig, (ax,) = _new_figure(1, (6.0, 5.5))
    w = _grid(fr, omega_hat)
    for i, (label, m) in enumerate(models.items()):
        g = np.asarray(m.frequency_response(w))
        ax.plot(g.real, g.imag, _STYLES[i % 4], color=f"C{i}", label=label)
    if fr is not None:
        ax.errorbar(
            fr.g.real,
            fr.g.imag,
            xerr=np.sqrt(fr.g_cov[:, 0, 0]),
            yerr=np.sqrt(fr.g_cov[:, 1, 1]),
            fmt="o",
            ms=3.5,
            color="k",
            label="measured",
        )
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.axvline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("Re G = static derivative [per rad]")
    ax.set_ylabel("Im G = omega_hat x dynamic derivative [per rad]")
    ax.grid(True, alpha=0.3)
    if models or fr is not None:
        ax.legend(loc="best", fontsize=8)
    return _finish(fig, path, title)


def cross_plot_figure(
    fr: FrequencyResponse | None = None,
    models: Mapping[str, object] | None = None,
    *,
    omega_hat: ArrayLike | None = None,
    line: tuple[float, float] | None = None,
    title: str | None = None,
    path: str | os.PathLike | None = None,
) -> Figure:
    """The paper's cross plot: dynamic versus static derivative (Eq. 21).

    Parameters
    ----------
    fr : FrequencyResponse, optional
        Measured points, error bars one standard error on both derivatives.
    models : mapping of str to model, optional
        Curves ``(static(omega_hat), dynamic(omega_hat))``; a first-order lag without a
        rate term is a straight line of slope ``-T``, the derivative model a single
        point.
    line : (slope, intercept), optional
        A fitted cross-plot line (e.g. from
        :func:`rollpipe.models.atf_compare.cross_plot_estimate`) drawn across the points.
    omega_hat, title, path
        As in :func:`bode_figure`.

    Returns
    -------
    Figure
    """
    models = dict(models or {})
    fig, (ax,) = _new_figure(1, (6.0, 5.0))
    w = _grid(fr, omega_hat)
    for i, (label, m) in enumerate(models.items()):
        st, dy = m.static_derivative(w), m.dynamic_derivative(w)
        if np.ptp(st) < 1e-12 and np.ptp(dy) < 1e-12:
            ax.plot(st[:1], dy[:1], "s", ms=9, mec="w", zorder=5, color=f"C{i}", label=label)
        else:
            ax.plot(st, dy, _STYLES[i % 4], color=f"C{i}", label=label)
    if fr is not None:
        ax.errorbar(
            fr.static_deriv,
            fr.dynamic_deriv,
            xerr=fr.static_se,
            yerr=fr.dynamic_se,
            fmt="o",
            ms=3.5,
            color="k",
            label="measured",
        )
    if line is not None:
        slope, intercept = line
        xs = np.array(ax.get_xlim())
        if fr is not None:
            xs = np.array([fr.static_deriv.min(), fr.static_deriv.max()])
            pad = 0.1 * (xs[1] - xs[0] + 1e-12)
            xs = np.array([xs[0] - pad, -intercept / slope if slope else xs[1] + pad])
            xs.sort()
        ax.plot(
            xs, slope * xs + intercept, ":", color="0.3", label=f"cross-plot line, T = {-slope:.3g}"
        )
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("static derivative [per rad]")
    ax.set_ylabel("dynamic derivative [per rad]")
    ax.grid(True, alpha=0.3)
    if models or fr is not None:
        ax.legend(loc="best", fontsize=8)
    return _finish(fig, path, title)


def atf_fit_figures(plot_data: dict) -> dict:
    """The atf_fit stage's Bode, polar and cross-plot figures from its ``plot_data``:
    ``series_id``, ``fr`` (:func:`~rollpipe.stages._series.fr_to_dict`), ``models`` by
    label (the derivative model's ``c_x, c_xdot, bias``; the transfer function's
    ``c_att, c_sep, time_constant, c_dot, bias``), ``cross_line`` = slope, intercept."""
    sid, fr = plot_data["series_id"], fr_from_dict(plot_data["fr"])
    models = {
        label: (
            TransferFunctionModel.from_params(**p)
            if "c_att" in p
            else QuasiSteadyModel.from_params(**p)
        )
        for label, p in plot_data["models"].items()
    }
    return {
        "bode": bode_figure(fr, models, title=f"{sid}: Bode"),
        "polar": polar_figure(fr, models, title=f"{sid}: polar"),
        "cross": cross_plot_figure(
            fr, models, line=tuple(plot_data["cross_line"]), title=f"{sid}: cross plot"
        ),
    }
