"""Group stage ``compare``: derivative model vs transfer function in the time domain.

Both models are simulated on the measured motion and scored on data their fit did not
see (DOMAIN.md):

- a sweep run: contiguous time blocks held out in turn, each model re-fitted in the
  time domain on the rest (:func:`rollpipe.models.atf_compare.holdout_time_rms`);
- the sine runs of a series: each run held out in turn, both models re-fitted over
  frequency on the other runs and simulated on the held-out run's motion (mean and
  linear trend removed from measurement and prediction alike).

``qs_rms`` and ``atf_rms`` are the RMS of all held-out residuals; every run of the
series carries the series' values.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.signal import savgol_filter

from rollpipe.models.atf import QuasiSteadyModel, TransferFunctionModel
from rollpipe.models.atf_compare import holdout_time_rms
from rollpipe.options import option
from rollpipe.physics.oscillation import FrequencyResponse
from rollpipe.stages._series import series_id
from rollpipe.stages.base import Contract, GroupMember, GroupResult, StageSpec
from rollpipe.stages.handoffs import IngestSummary, SeriesFit, SeriesPoint


@dataclass(frozen=True)
class CompareConfig:
    """Settings of the compare stage."""

    n_blocks: int = option(5, lo=2, hi=50, doc="sweep runs: contiguous held-out time blocks")
    min_sine_runs: int = option(4, lo=3, hi=100, doc="sine series: runs needed for hold-one-out")
    smooth_motion: bool = option(
        True, doc="simulate on the motion smoothed with the ingest window (not raw encoder)"
    )


def _motion(member: GroupMember, frame, smooth: bool):
    """Time, motion and response of a member; the motion smoothed like ingest's rate.

    The models' rate term differentiates the motion they are given: a raw encoder
    signal would put its differentiated noise into both predictions (on a simulated
    pitch series with 0.05 deg of motion noise it set a residual floor 5x the balance
    noise). The ingest's zero-phase Savitzky-Golay window smooths it instead.
    """
    t, x, y = (frame[c].to_numpy() for c in ("time_s", "motion_rad", "response"))
    ingest = member.get(IngestSummary)
    window = ingest.diff_window_samples if ingest else None
    if smooth and window and ingest.differentiator == "savgol":
        x = savgol_filter(x, int(window), int(ingest.diff_polyorder), mode="interp")
    return t, x, y


def _detrended(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    a = np.column_stack([np.ones_like(t), t - t.mean()])
    return y - a @ np.linalg.lstsq(a, y, rcond=None)[0]


def _sine_holdout(members, atf, vel, length, smooth):
    """Hold each sine run out, fit on the others' frequency points, score on its time history."""
    res = {"qs": [], "atf": []}
    example = None
    for i, m in enumerate(members):
        others = [o.get(SeriesPoint).fr for j, o in enumerate(members) if j != i]
        fr = FrequencyResponse.concatenate(others)
        models = {
            "qs": QuasiSteadyModel().fit(fr),
            "atf": TransferFunctionModel(n_lags=atf.n_lags_, rate_term=atf.rate_term_).fit(fr),
        }
        t, x, y = _motion(m, m.load_frame(), smooth)
        yd = _detrended(t, y)
        preds = {}
        for name, model in models.items():
            pred = _detrended(
                t, model.simulate(t, x, velocity_mps=vel, length_m=length, offset=0.0)
            )
            res[name].append(yd - pred)
            preds[name] = pred
        if example is None:
            example = (m.run_id, t, yd, preds)
    return res, example


def run_group(members: list[GroupMember], cfg: CompareConfig, state: dict[str, Any]) -> GroupResult:
    """Held-out time-domain residual RMS of both models for the series."""
    sid = series_id(members[0].meta)
    fit = state.get(SeriesFit)
    atf = fit.atf if fit is not None else None
    if atf is None:
        note = f"series {sid}: no transfer function fitted; no time-domain comparison"
        return GroupResult(notes=[note])
    meta = members[0].meta
    vel, length = float(meta["velocity_mps"]), float(meta["span_m"])
    sse = {"qs": 0.0, "atf": 0.0}
    count = 0
    block_rms: dict[str, list[float]] = {"qs": [], "atf": []}
    example = None
    sweeps = [m for m in members if m.meta.get("forcing") != "sine"]
    sines = [m for m in members if m.meta.get("forcing") == "sine"]
    for m in sweeps:
        t, x, y = _motion(m, m.load_frame(), cfg.smooth_motion)
        out = holdout_time_rms(
            t,
            x,
            y,
            {
                "qs": QuasiSteadyModel,
                "atf": lambda: TransferFunctionModel(n_lags=atf.n_lags_, rate_term=atf.rate_term_),
            },
            velocity_mps=vel,
            length_m=length,
            n_blocks=cfg.n_blocks,
        )
        for name in sse:  # every sample is held out once
            sse[name] += out[name]["rms"] ** 2 * t.size
            block_rms[name] += out[name]["block_rms"]
        count += t.size
        if example is None:
            preds = {
                name: out[name]["models"][0].simulate(t, x, velocity_mps=vel, length_m=length)
                for name in sse
            }
            example = (m.run_id, t, y, preds)
    if len(sines) >= cfg.min_sine_runs:
        res, ex = _sine_holdout(sines, atf, vel, length, cfg.smooth_motion)
        for name in sse:
            sse[name] += float(sum(e @ e for e in res[name]))
            block_rms[name] += [float(np.sqrt(np.mean(e**2))) for e in res[name]]
        count += sum(e.size for e in res["qs"])
        example = example or ex
    if count == 0:
        note = (
            f"series {sid}: fewer than {cfg.min_sine_runs} sine runs and no sweep; "
            "no held-out time-domain comparison"
        )
        return GroupResult(notes=[note])
    rms = {name: float(np.sqrt(sse[name] / count)) for name in sse}
    ratio = rms["atf"] / rms["qs"] if rms["qs"] > 0 else float("nan")
    better = sum(a < q for a, q in zip(block_rms["atf"], block_rms["qs"], strict=True))
    note = (
        f"series {sid}: held-out time-domain residual RMS, transfer function "
        f"{rms['atf']:.3g} vs derivative model {rms['qs']:.3g} (ratio {ratio:.2f}; "
        f"better in {better} of {len(block_rms['qs'])} held-out pieces)"
    )
    scalars = {
        "qs_rms": rms["qs"],
        "atf_rms": rms["atf"],
        "rms_ratio": ratio,
        "qs_block_rms": block_rms["qs"],
        "atf_block_rms": block_rms["atf"],
    }
    per_run = {m.run_id: {"qs_rms": rms["qs"], "atf_rms": rms["atf"]} for m in members}
    plot_data = {}
    if example is not None:
        run_id, t, y, preds = example
        plot_data = {"title": f"{sid}: {run_id}, held-out fit", "t": t, "y": y, "preds": preds}
    return GroupResult(scalars=scalars, per_run=per_run, plot_data=plot_data, notes=[note])


SPEC = StageSpec(
    name="compare",
    run=None,
    config_cls=CompareConfig,
    test_types=("forced_oscillation",),
    doc="held-out time-domain residuals of the derivative model and the transfer function",
    level="group",
    run_group=run_group,
    group_key=series_id,
    group_dir="series",
    requires=Contract(scalars=("fr",), models=("atf",)),
    verdict=("qs_rms", "atf_rms"),
)
