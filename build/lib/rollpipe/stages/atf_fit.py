"""Group stage ``atf_fit``: derivative model and aerodynamic transfer function per series.

The runs of one frequency series (RUN_FORMAT ``series_id`` or its default key) are
joined into one derivatives-versus-frequency table and fitted with

- the conventional derivative model ``G(s) = C_x + C_xdot s`` (least squares), and
- the aerodynamic transfer function ``C_att + C_xdot s + sum_i C_sep,i/(1 + T_i s)``
  (joint weighted nonlinear least squares over frequency, one or two lags chosen by
  an information criterion, the rate term on, off or chosen),

plus the paper's cross-plot estimate (slope ``-T``, for ``C_xdot = 0``). A series with
fewer than three frequencies gets its derivatives and null transfer-function columns,
with the reason in ``verdict_evidence``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.models.atf import QuasiSteadyModel, TransferFunctionModel
from rollpipe.models.atf_compare import cross_plot_estimate
from rollpipe.options import option
from rollpipe.physics.oscillation import FrequencyResponse
from rollpipe.stages._series import fr_to_dict, series_id
from rollpipe.stages.base import Contract, GroupMember, GroupResult, StageSpec
from rollpipe.stages.handoffs import SeriesFit, SeriesPoint

MIN_FREQUENCIES = 3


@dataclass(frozen=True)
class AtfFitConfig:
    """Settings of the atf_fit stage."""

    n_lags: int = option(0, lo=0, hi=2, doc="number of lags; 0 = choose 1 or 2")
    rate_term: bool | str = option(
        "auto", choices=("auto",), doc="C_xdot s term: true, false or auto"
    )
    selection: str = option("bic", choices=("bic", "aicc", "cv"), doc="order criterion")


def _series_fr(members: list[GroupMember]) -> tuple[FrequencyResponse, list[str]]:
    parts, owners = [], []
    for m in members:
        fr = m.get(SeriesPoint).fr
        parts.append(fr)
        owners += [m.run_id] * fr.frequency_hz.size
    order = np.argsort(np.concatenate([p.frequency_hz for p in parts]), kind="stable")
    return FrequencyResponse.concatenate(parts), [owners[i] for i in order]


def run_group(members: list[GroupMember], cfg: AtfFitConfig, state: dict[str, Any]) -> GroupResult:
    """Fit both models to the series; table one row per frequency (OUTPUT_FORMAT.md)."""
    sid = series_id(members[0].meta)
    meta = members[0].meta
    vel, length = float(meta["velocity_mps"]), float(meta["span_m"])
    fr, owners = _series_fr(members)
    n = fr.frequency_hz.size
    table = pd.DataFrame({"series_id": sid, "run_id": owners, **fr.columns()})
    scalars: dict[str, Any] = {"series_id": sid, "n_runs": len(members), "n_frequencies": n}
    per_run_common: dict[str, Any] = {"series_id": sid}
    state_out: dict[type, Any] = {SeriesFit: SeriesFit(fr)}
    if n < MIN_FREQUENCIES:
        reason = (
            f"series {sid}: {n} frequenc{'y' if n == 1 else 'ies'}; the transfer function "
            f"needs at least {MIN_FREQUENCIES}: derivatives only"
        )
        for col in ("qs_static", "qs_dynamic", "atf_static", "atf_dynamic"):
            table[col] = np.nan
        per_run_common["verdict_evidence"] = reason
        return GroupResult(
            table,
            scalars,
            {m.run_id: dict(per_run_common) for m in members},
            notes=[reason],
            state=state_out,
        )
    qs = QuasiSteadyModel().fit(fr)
    n_lags = cfg.n_lags if cfg.n_lags else "auto"
    atf = TransferFunctionModel(n_lags=n_lags, rate_term=cfg.rate_term, selection=cfg.selection)
    atf.fit(fr)
    w = fr.omega_hat
    table["qs_static"] = qs.static_derivative(w)
    table["qs_dynamic"] = qs.dynamic_derivative(w)
    table["atf_static"] = atf.static_derivative(w)
    table["atf_dynamic"] = atf.dynamic_derivative(w)
    summary = atf.summary(vel, length)
    # frequency domain: how far each model is from the measured derivatives, in SEs
    dof_qs = max(2 * n - 2, 1)
    dof_atf = max(2 * n - len(atf.cov_), 1)
    qs_chi2_red = qs.chi2_ / dof_qs
    atf_chi2_red = atf.chi2_ / dof_atf
    worst = int(np.argmax(np.abs(fr.static_deriv - qs.static_derivative(w)) / fr.static_se))
    cross = cross_plot_estimate(fr.static_deriv, fr.dynamic_deriv, fr.dynamic_se)
    scalars.update(summary)
    scalars.update(
        qs_c_x=qs.c_x_,
        qs_c_xdot=qs.c_xdot_,
        cross_T=cross.time_constant,
        cross_T_se=cross.time_constant_se,
        cross_c_att=cross.c_att,
        cross_c_att_se=cross.c_att_se,
        atf_rate_term=bool(atf.rate_term_),
        atf_normalised=str(atf.normalised()),
        qs_normalised=str(qs.normalised()),
        qs_chi2_red=qs_chi2_red,
        atf_chi2_red=atf_chi2_red,
        atf_selection=[{k: v for k, v in row.items() if k != "model"} for row in atf.selection_],
    )
    lags = ", ".join(
        f"T{i + 1} = {T:.3g} +- {se:.2g} ({T * length / (2 * vel):.3g} s)"
        for i, (T, se) in enumerate(zip(atf.T_, atf.T_se_, strict=True))
    )
    evidence = (
        f"series {sid}: {len(members)} runs, {n} frequencies; transfer function with "
        f"{atf.n_lags_} lag{'s' if atf.n_lags_ > 1 else ''}"
        f"{' + rate term' if atf.rate_term_ else ''}: {lags}, C_att = {atf.c_att_:.3g}; "
        f"reduced chi2 over frequency {atf_chi2_red:.3g} vs {qs_chi2_red:.3g} for the "
        f"derivative model, whose static derivative misses most at "
        f"{fr.frequency_hz[worst]:.3g} Hz ({qs.static_derivative(w)[worst]:.3g} vs measured "
        f"{fr.static_deriv[worst]:.3g})"
    )
    per_run_common.update(summary)
    per_run_common["verdict_evidence"] = evidence
    state_out[SeriesFit] = SeriesFit(fr, qs, atf)
    plot_data = {  # plain values: the figures are drawn (and redrawn) by rollpipe.plots
        "series_id": sid,
        "fr": fr_to_dict(fr),
        "models": {
            "derivative model": {"c_x": qs.c_x_, "c_xdot": qs.c_xdot_, "bias": qs.bias_},
            "transfer function": {
                "c_att": atf.c_att_,
                "c_sep": np.asarray(atf.c_sep_, dtype=float),
                "time_constant": np.asarray(atf.T_, dtype=float),
                "c_dot": atf.c_dot_,
                "bias": atf.bias_,
            },
        },
        "cross_line": [cross.slope, cross.intercept],
    }
    return GroupResult(
        table=table,
        scalars=scalars,
        per_run={m.run_id: dict(per_run_common) for m in members},
        plot_data=plot_data,
        state=state_out,
        notes=[evidence],
    )


SPEC = StageSpec(
    name="atf_fit",
    run=None,
    config_cls=AtfFitConfig,
    test_types=("forced_oscillation",),
    doc="derivative model and aerodynamic transfer function fitted per frequency series",
    level="group",
    run_group=run_group,
    group_key=series_id,
    group_dir="series",
    requires=Contract(scalars=("fr",)),
    provides=Contract(models=("atf", "qs")),
    verdict=(
        "verdict_evidence",
        "atf_order",
        "atf_T",
        "atf_T2",
        "atf_time_constant_s",
        "atf_time_constant2_s",
        "atf_c_att",
        "atf_c_sep",
        "atf_c_sep2",
        "atf_c_dot",
        "atf_T_se",
        "atf_c_att_se",
    ),
)
