"""Bode, polar and cross plots: figures returned, files written atomically, no pyplot state."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from rollpipe.models.atf import QuasiSteadyModel, TransferFunctionModel
from rollpipe.models.atf_compare import cross_plot_estimate
from rollpipe.physics.oscillation import FrequencyResponse
from rollpipe.plots.oscillation import bode_figure, cross_plot_figure, polar_figure, save_figure

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture()
def measured():
    w = np.logspace(-2, np.log10(0.5), 8)
    truth = TransferFunctionModel.from_params(-0.25, [0.55], [4.0])
    rng = np.random.default_rng(0)
    g = truth.frequency_response(w) + 0.003 * (rng.standard_normal(8) + 1j * rng.standard_normal(8))
    fr = FrequencyResponse(
        frequency_hz=w / (2 * np.pi * 0.05),
        omega_hat=w,
        g=g,
        g_cov=np.broadcast_to(np.eye(2) * 0.003**2, (8, 2, 2)).copy(),
        amplitude_rad=np.full(8, 0.087),
        method="synthetic",
    )
    models = {
        "derivative model": QuasiSteadyModel().fit(fr),
        "transfer function": TransferFunctionModel(n_lags=1, rate_term=False).fit(fr),
    }
    return fr, models


def _no_pyplot_figures():
    import matplotlib.pyplot as plt

    return plt.get_fignums() == []


@pytest.mark.parametrize("make", [bode_figure, polar_figure, cross_plot_figure])
def test_figures_return_and_save(make, measured, tmp_path):
    fr, models = measured
    path = tmp_path / "sub" / f"{make.__name__}.png"
    fig = make(fr, models, title="synthetic", path=path)
    assert isinstance(fig, Figure)
    assert path.read_bytes()[:8] == PNG
    assert not list(path.parent.glob("*.tmp")), "temporary file left behind"
    assert _no_pyplot_figures()


def test_bode_has_amplitude_and_phase_with_error_bars(measured):
    fr, models = measured
    fig = bode_figure(fr, models)
    ax_a, ax_p = fig.axes
    assert ax_a.get_xscale() == "log"
    assert "phase" in ax_p.get_ylabel()
    labels = [t.get_text() for t in ax_a.get_legend().get_texts()]
    assert labels == ["derivative model", "transfer function", "measured"]
    assert len(ax_a.containers) == 1  # the measured error bars


def test_bode_normalised_paper_example(tmp_path):
    atf = TransferFunctionModel.from_params(-0.25, [0.55], [4.0])
    qs = QuasiSteadyModel.from_params(0.30, -2.2)
    fig = bode_figure(
        None,
        {"0.30 - 2.2 s": qs, str(atf.normalised()): atf},
        normalise=True,
        omega_hat=np.logspace(-2, 1, 100),
    )
    line_qs, line_atf = fig.axes[0].get_lines()[:2]
    assert line_qs.get_ydata()[-1] > 1 > line_atf.get_ydata()[-1]
    with pytest.raises(ValueError, match="normalise"):
        bode_figure(None, None, normalise=True)


def test_cross_plot_line_and_svg(measured, tmp_path):
    fr, models = measured
    cp = cross_plot_estimate(fr.static_deriv, fr.dynamic_deriv, fr.dynamic_se)
    path = tmp_path / "cross.svg"
    fig = cross_plot_figure(fr, models, line=(cp.slope, cp.intercept), path=path)
    assert path.read_text().lstrip().startswith("<?xml")
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any(lab.startswith("cross-plot line") for lab in labels)


def test_save_failure_leaves_no_file(tmp_path):
    fig = polar_figure()
    target = tmp_path / "bad.notaformat"
    with pytest.raises(ValueError):
        save_figure(fig, target)
    assert not target.exists()
    assert not list(tmp_path.glob("*.tmp"))


def _inside(fig: Figure) -> bool:
    """Whether every axes with its tick labels, axis labels and legend, and the title,
    lie inside the figure (nothing cut at the edges), and no two axes overlap."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.bbox
    parts = [ax.get_tightbbox(renderer) for ax in fig.axes]
    if fig._suptitle is not None:
        parts.append(fig._suptitle.get_window_extent(renderer))
    inside = all(
        b.x0 >= box.x0 - 1 and b.y0 >= box.y0 - 1 and b.x1 <= box.x1 + 1 and b.y1 <= box.y1 + 1
        for b in parts
    )
    frames = [ax.get_window_extent(renderer) for ax in fig.axes]
    apart = all(not a.overlaps(b) for i, a in enumerate(frames) for b in frames[i + 1 :])
    return inside and apart


@pytest.mark.parametrize("make", [bode_figure, polar_figure, cross_plot_figure])
def test_group_figures_at_fixed_margins_cut_nothing(make, measured):
    """The group figures are laid out at fixed margins (no constrained layout, which
    draws each figure once more before it is saved): everything still fits."""
    fr, models = measured
    fig = make(fr, models, title="fighter_sway_cl_a25_c0: a long series title")
    assert fig.get_layout_engine() is None
    assert _inside(fig)


def test_the_compare_and_campaign_figures_at_fixed_margins_cut_nothing():
    import pandas as pd

    from rollpipe.plots.campaign import campaign_figure
    from rollpipe.plots.oscillation_time import holdout_figure

    t = np.linspace(0.0, 20.0, 2000)
    y = 0.015 * np.sin(1.5 * t)
    held = holdout_figure(t, y, {"qs": 0.6 * y, "atf": 0.98 * y}, title="series: run, held out")
    theta = np.linspace(0.0, 0.3, 50)
    table = pd.DataFrame(
        {"run_id": "r0", "theta_rad": theta, "clbeta": -0.1 + theta, "clbeta_ident": theta}
    )
    camp = campaign_figure(table, title="campaign: clbeta")
    for fig in (held, camp):
        assert fig.get_layout_engine() is None
        assert _inside(fig)
