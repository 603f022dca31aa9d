"""Run-level report figures: reused figures are emptied between runs, and what they show."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rollpipe.plots import _draw
from rollpipe.plots.discrepancy import discrepancy_figure
from rollpipe.plots.ftr import derivatives_figure


def _ftr_frame(n: int = 4000, amp_deg: float = 20.0) -> pd.DataFrame:
    t = np.linspace(0.0, 40.0, n)
    phi = np.deg2rad(amp_deg) * np.sin(2 * np.pi * 1.0 * t)
    p = np.gradient(phi, t)
    theta = np.deg2rad(8.0)
    return pd.DataFrame(
        {
            "time_s": t,
            "phi_rad": phi,
            "p_rad_s": p,
            "beta_rad": np.arcsin(np.sin(theta) * np.sin(phi)),
            "amp_local_rad": np.full(n, np.deg2rad(amp_deg)),
            "freq_local_hz": np.ones(n),
            "dcl_dphi_total": -0.01 * (1 + phi**2),
            "damping_total": -0.05 + 0.1 * phi**2,
            "clp": np.full(n, -0.3),
            "clbeta": -0.1 + 0.2 * phi,
        }
    )


def test_a_reused_figure_is_emptied_and_rescaled():
    def build(fig):
        return _draw.subplots(fig, _draw.grid(fig, 2, 1), [0, 1])

    fig, (a, b) = _draw.reused("test-reuse", 3.0, build)
    a.plot([0, 1], [0, 100], label="x")
    _draw.legend(a)
    a.inset_axes([0.6, 0.6, 0.3, 0.3])
    _draw.subtitle(a, "first")
    _draw.title(fig, "first run")
    fig2, (a2, b2) = _draw.reused("test-reuse", 3.0, build)
    assert fig2 is fig and a2 is a
    assert not a.lines and a.get_legend() is None and not a.child_axes
    assert a.get_title() == "" and fig.get_suptitle() == ""
    a.plot([0, 1], [0, 2])
    fig.canvas.draw()
    assert a.get_ylim()[1] < 10  # the limits follow the new data, not the old


def test_the_derivatives_against_the_state_include_the_sideslip():
    figs = derivatives_figure(_ftr_frame(), {}, {"run_id": "r"})
    axes = figs["state"].axes
    assert [ax.get_xlabel() for ax in axes] == [
        "roll angle [deg]",
        "local amplitude [deg]",
        "sideslip beta [deg]",
    ]
    beta_panel = axes[2].collections[0].get_offsets()
    assert np.nanmax(np.abs(beta_panel[:, 0])) == pytest.approx(
        np.rad2deg(np.arcsin(np.sin(np.deg2rad(8.0)) * np.sin(np.deg2rad(20.0)))), rel=0.01
    )


def test_the_discrepancy_figure_draws_the_extension_where_it_is_judged():
    f = _ftr_frame()
    phi = f["phi_rad"].to_numpy()
    f["phi_replay_rad"] = 0.5 * phi
    f["phi_window_rad"] = 0.8 * phi
    f["window_error_deg"] = np.ones(len(f))
    f["phi_replay_ext_rad"] = 0.1 * phi  # dies out over the whole run ...
    f["phi_heldout_base_rad"] = 0.8 * phi
    f["phi_heldout_ext_rad"] = 0.95 * phi  # ... but holds the cycle on the windows
    scalars = {
        "cause": "bearing_friction",
        "gain_pct": 60.0,
        "replay_window_s": 4.0,
        "replay_measured": {"amplitude_deg": 20.0},
        "replay_extended": {"amplitude_deg": 2.0},
    }
    figs = discrepancy_figure(f, scalars, {"run_id": "r"})
    whole, zoom, err = figs[""].axes
    labels = [line.get_label() for line in zoom.lines]
    assert "extended (bearing_friction), held out" in labels
    (ext_line,) = [ln for ln in zoom.lines if ln.get_label().endswith("held out")]
    assert np.nanmax(np.abs(ext_line.get_ydata())) > 15  # the held-out replay, not 2 deg
    assert len(err.lines) == 2  # the baseline's and the extension's window errors
    assert "does not hold the measured cycle" in err.get_title()
    left, _ = figs["phase"].axes
    assert len(left.lines) == 3
