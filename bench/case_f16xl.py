"""F-16XL water-tunnel Schroeder sweep (run r1263e): the case study of docs/FORCED_OSCILLATION.md.

Reads ``../shared/reference/f16xl_r1263e`` (never copied into the project), estimates the
frequency response, fits the derivative model and the aerodynamic transfer function in the
frequency and the time domain, compares them on held-out time blocks, prints the numbers
(Markdown) and writes the figures to ``docs/img/``.

.venv/bin/python bench/case_f16xl.py [--out docs/img]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from rollpipe.models.atf import QuasiSteadyModel, TransferFunctionModel  # noqa: E402
from rollpipe.models.atf_compare import cross_plot_estimate, holdout_time_rms  # noqa: E402
from rollpipe.models.blocks import contiguous_blocks  # noqa: E402
from rollpipe.physics.sweep import sweep_frequency_response  # noqa: E402
from rollpipe.plots.oscillation import (  # noqa: E402
    bode_figure,
    cross_plot_figure,
    polar_figure,
    save_figure,
)

REF = REPO / ".." / "shared" / "reference" / "f16xl_r1263e"


def sidpac_form(m: TransferFunctionModel, k: float) -> dict[str, float]:
    """The ATF as ``(b2 s^2 + b1 s + b0)/(s + a0)`` in dimensional ``s`` [1/s] (SIDPAC's
    Example 7.2 parameterisation, model file ``flonuatf``)."""
    tau = m.T_[0] * k
    a0 = 1.0 / tau
    b2 = m.c_dot_ * k
    b1 = m.c_att_ + b2 * a0
    b0 = (m.c_att_ + m.c_sep_[0]) * a0
    return {"b2": b2, "b1": b1, "b0": b0, "a0": a0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "docs" / "img"))
    args = ap.parse_args()
    out = Path(args.out)
    if not (REF / "f16xl_r1263e.csv").exists():
        raise SystemExit(f"reference run not found under {REF}")
    meta = yaml.safe_load((REF / "f16xl_r1263e.yaml").read_text())
    d = pd.read_csv(REF / "f16xl_r1263e.csv")
    t = d["time_s"].to_numpy()
    x = np.deg2rad(d[meta["motion_variable"]].to_numpy())
    y = d[meta["response"]].to_numpy()
    V, L = float(meta["velocity_mps"]), float(meta["span_m"])
    k = L / (2 * V)
    band = tuple(meta["frequency_band_hz"])

    fr = sweep_frequency_response(t, x, y, velocity_mps=V, length_m=L, band_hz=band)
    qs_f = QuasiSteadyModel().fit(fr)
    atf_f = TransferFunctionModel(n_lags="auto", rate_term=True).fit(fr)
    atf_auto = TransferFunctionModel(n_lags="auto", rate_term="auto").fit(fr)
    atf_t = TransferFunctionModel(n_lags=1, rate_term=True).fit_time(
        t, x, y, velocity_mps=V, length_m=L
    )
    qs_t = QuasiSteadyModel().fit_time(t, x, y, velocity_mps=V, length_m=L)
    cp = cross_plot_estimate(fr.static_deriv, fr.dynamic_deriv, fr.dynamic_se)

    print(
        f"## F-16XL r1263e  (l/2V = {k:.4f} s, {fr.frequency_hz.size} lines "
        f"{fr.frequency_hz.min():.4f}-{fr.frequency_hz.max():.4f} Hz, "
        f"omega_hat {fr.omega_hat.min():.3f}-{fr.omega_hat.max():.3f})\n"
    )
    print("order choice (frequency fit, rate term on):")
    for r in atf_f.selection_:
        print(
            f"  n_lags={r['n_lags']} rate={r['rate_term']} chi2={r['chi2']:.1f} "
            f"BIC={r['score']:.1f} significant={r['significant']} resolved={r['resolved']} "
            f"chosen={r['chosen']}"
        )
    print("order choice (frequency fit, rate term auto):")
    for r in atf_auto.selection_:
        print(
            f"  n_lags={r['n_lags']} rate={r['rate_term']} chi2={r['chi2']:.1f} "
            f"BIC={r['score']:.1f} significant={r['significant']} resolved={r['resolved']} "
            f"chosen={r['chosen']}"
        )
    print(
        f"  reduced chi2 of the chosen frequency fit: {atf_f.chi2_ / atf_f.dof_:.2f} "
        f"(dof {atf_f.dof_})\n"
    )

    print("| quantity | frequency-domain fit | time-domain fit |")
    print("|---|---|---|")
    rows = [
        ("T [l/2V]", atf_f.T_[0], atf_f.T_se_[0], atf_t.T_[0], atf_t.T_se_[0]),
        (
            "tau = T l/2V [s]",
            atf_f.T_[0] * k,
            atf_f.T_se_[0] * k,
            atf_t.T_[0] * k,
            atf_t.T_se_[0] * k,
        ),
        ("C_att [1/rad]", atf_f.c_att_, atf_f.c_att_se_, atf_t.c_att_, atf_t.c_att_se_),
        ("C_sep [1/rad]", atf_f.c_sep_[0], atf_f.c_sep_se_[0], atf_t.c_sep_[0], atf_t.c_sep_se_[0]),
        ("C_xdot [1/rad]", atf_f.c_dot_, atf_f.c_dot_se_, atf_t.c_dot_, atf_t.c_dot_se_),
        (
            "C_att + C_sep (steady) [1/rad]",
            atf_f.c_att_ + atf_f.c_sep_[0],
            np.nan,
            atf_t.c_att_ + atf_t.c_sep_[0],
            np.nan,
        ),
    ]
    for name, a, ase, b, bse in rows:
        print(f"| {name} | {a:.3f} ± {ase:.3f} | {b:.3f} ± {bse:.3f} |")
    print(
        f"| derivative model C_x [1/rad] | {qs_f.c_x_:.3f} ± {qs_f.c_x_se_:.3f} | "
        f"{qs_t.c_x_:.3f} ± {qs_t.c_x_se_:.3f} |"
    )
    print(
        f"| derivative model C_xdot [1/rad] | {qs_f.c_xdot_:.3f} ± {qs_f.c_xdot_se_:.3f} | "
        f"{qs_t.c_xdot_:.3f} ± {qs_t.c_xdot_se_:.3f} |"
    )
    print(f"\nATF normalised (frequency fit): {atf_f.normalised()}")
    print(
        f"cross plot (assumes C_xdot = 0, so not valid here): T = {cp.time_constant:.2f}, "
        f"C_att = {cp.c_att:.3f}"
    )
    for name, m in (("frequency", atf_f), ("time", atf_t)):
        sp = sidpac_form(m, k)
        print(
            f"SIDPAC form ({name} fit): ({sp['b2']:.3f} s^2 + {sp['b1']:.3f} s + "
            f"{sp['b0']:.4f})/(s + {sp['a0']:.4f})"
        )
    print(f"time-domain fit residual RMS (all samples): {atf_t.residual_rms_:.4f}\n")

    print("held-out time blocks (contiguous; each fitted on the rest):")
    print("| blocks | derivative model RMS | ATF RMS | ratio |")
    print("|---|---|---|---|")
    res5 = None
    for nb in (4, 5, 8):
        res = holdout_time_rms(
            t,
            x,
            y,
            {"qs": QuasiSteadyModel, "atf": lambda: TransferFunctionModel(1, True)},
            velocity_mps=V,
            length_m=L,
            n_blocks=nb,
        )
        if nb == 5:
            res5 = res
        q, a = res["qs"]["rms"], res["atf"]["rms"]
        print(f"| {nb} | {q:.4f} | {a:.4f} | {a / q:.3f} |")
    assert res5 is not None
    print(
        "per block (5):",
        [
            f"{a:.4f}/{q:.4f}"
            for a, q in zip(res5["atf"]["block_rms"], res5["qs"]["block_rms"], strict=True)
        ],
    )
    Ts = [m.T_[0] for m in res5["atf"]["models"]]
    print(f"T over the 5 folds: {np.round(Ts, 2).tolist()}")

    print("\nsensitivity of the frequency fit:")
    for R in (2, 3, 5):
        for det in ("mean", "linear"):
            f2 = sweep_frequency_response(
                t, x, y, velocity_mps=V, length_m=L, band_hz=band, half_window=R, detrend=det
            )
            m2 = TransferFunctionModel(n_lags="auto", rate_term=True).fit(f2)
            print(
                f"  R={R} detrend={det}: n_lags={m2.n_lags_} T={m2.T_[0]:.2f} ± "
                f"{m2.T_se_[0]:.2f}, chi2/dof={m2.chi2_ / m2.dof_:.2f}"
            )
    for sel in ("bic", "aicc", "cv"):
        m3 = TransferFunctionModel(n_lags="auto", rate_term=True, selection=sel).fit(fr)
        print(f"  selection={sel}: n_lags={m3.n_lags_}")

    models = {"derivative model": qs_f, "transfer function (1 lag + rate)": atf_f}
    title = "F-16XL r1263e, C_N to alpha, alpha = 35 deg (water tunnel)"
    save_figure(bode_figure(fr, models, title=title), out / "f16xl_bode.png")
    save_figure(polar_figure(fr, models, title=title), out / "f16xl_polar.png")
    save_figure(cross_plot_figure(fr, models, title=title), out / "f16xl_cross.png")

    # held-out time histories, block 3 of 5
    fig = Figure(figsize=(8.0, 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    blocks = contiguous_blocks(t.size, 5)
    b = blocks[2]
    pq = res5["qs"]["models"][2].simulate(t, x, velocity_mps=V, length_m=L)
    pa = res5["atf"]["models"][2].simulate(t, x, velocity_mps=V, length_m=L)
    ax.plot(t[b], y[b], color="k", lw=1.0, label="measured C_N")
    ax.plot(t[b], pq[b], "--", color="C0", lw=1.0, label="derivative model (held out)")
    ax.plot(t[b], pa[b], "-", color="C1", lw=1.0, label="transfer function (held out)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("C_N [-]")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    save_figure(fig, out / "f16xl_holdout.png")
    print(f"\nfigures written to {out}")


if __name__ == "__main__":
    main()
