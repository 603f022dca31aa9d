"""Simulated free-to-roll runs shared by the identification-chain tests (not a test module)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from rollpipe.sim import load_spec, parse_spec, presets, simulate_run
from rollpipe.stages import REGISTRY, derivatives, friction, fuzzy_fit, ingest
from rollpipe.stages import filter as filter_stage
from rollpipe.stages.handoffs import Upstream

ROOT = Path(__file__).resolve().parents[2]
SAMPLE_EFFECTS = presets.SAMPLE_EFFECTS
LOW_NOISE = presets.LOW_NOISE_EFFECTS
WING_ROCK = presets.WING_ROCK_AERO
#: one configuration for a campaign: Clbeta(alpha) = -0.10 - 1.0 (alpha - 6 deg)
CAMPAIGN_AERO = {
    "model": "derivative",
    "alpha_ref_deg": 6.0,
    "cl_beta": [-0.10, -1.0],
    "cl_p": -0.10,
    "cl_betadot": 0.5,
}
CAMPAIGN_THETAS = (2.0, 4.0, 6.0, 8.0, 10.0)


def after(**results) -> Upstream:
    """The typed hand-offs of stage results (by stage name), as the pipeline passes them."""
    up = Upstream()
    for name, res in results.items():
        kind = REGISTRY[name].handoff
        if kind is not None:
            up.put(kind, lambda kind=kind, res=res: kind.from_outputs(res.scalars, res.models))
    return up


def simulate(run_id: str, aero: dict, effects: dict, seed: int, **over):
    """(ingest+friction frame, meta, truth) of one simulated run."""
    spec = presets.ftr_spec(run_id, aero, effects, seed=seed, **over)
    (run,) = parse_spec({"runs": [spec]}, "test")
    return _prepare(run)


def _prepare(run):
    frame, meta, truth = simulate_run(run)
    ing = ingest.run(frame, meta, ingest.IngestConfig())
    fr = friction.run(ing.frame, meta, friction.FrictionConfig(), after(ingest=ing))
    return fr.frame, meta, truth


@lru_cache(maxsize=4)
def sample_run(run_id: str):
    """A sample run of configs/synth/sample_runs.yaml, simulated (same as sample_runs/)."""
    (run,) = [r for r in load_spec(ROOT / "configs/synth/sample_runs.yaml") if r.run_id == run_id]
    return _prepare(run)


def through_filter(frame, meta):
    """ingest -> friction -> filter on a raw run frame: (frame, results by stage)."""
    ing = ingest.run(frame, meta, ingest.IngestConfig())
    fr = friction.run(ing.frame, meta, friction.FrictionConfig(), after(ingest=ing))
    fi = filter_stage.run(fr.frame, meta, filter_stage.FilterConfig(), after(ingest=ing))
    return fi.frame, {"ingest": ing, "friction": fr, "filter": fi}


#: fuzzy_fit as the chain's tests run it: least squares. The default (``auto``, the
#: filter-error correction where it is significant) has tests of its own
#: (tests/stages/test_estimator.py, test_discrepancy.py); the tests of the other stages
#: read a fitted model and need not pay for the filter-error fit on every run.
LSTSQ = fuzzy_fit.FuzzyFitConfig(estimator="lstsq")


def through_fuzzy_fit(frame, meta, fit_cfg=None):
    """... -> fuzzy_fit (``fit_cfg``, default :data:`LSTSQ`) on a raw run frame: (frame,
    results by stage)."""
    fi_frame, res = through_filter(frame, meta)
    fz = fuzzy_fit.run(fi_frame, meta, fit_cfg or LSTSQ, after(**res))
    return fz.frame, {**res, "fuzzy_fit": fz}


def chain(frame, meta, filter_cfg=None, fit_cfg=None, deriv_cfg=None):
    """filter -> fuzzy_fit (default :data:`LSTSQ`) -> derivatives; returns the three
    results."""
    r1 = filter_stage.run(frame, meta, filter_cfg or filter_stage.FilterConfig(), Upstream())
    r2 = fuzzy_fit.run(r1.frame, meta, fit_cfg or LSTSQ, after(filter=r1))
    r3 = derivatives.run(
        r2.frame,
        meta,
        deriv_cfg or derivatives.DerivativesConfig(),
        after(filter=r1, fuzzy_fit=r2),
    )
    return r1, r2, r3


def spike_rows(frame, truth) -> np.ndarray:
    """Frame rows of the simulator's injected spikes."""
    t = frame["time_s"].to_numpy()
    times = np.asarray(truth["spike_times_s"], dtype=float)
    return np.clip(np.searchsorted(t, times - 1e-9), 0, t.size - 1)


def truth_series(frame, truth, column: str):
    """(rows of the truth series in ``frame``, the true series) of a totals column."""
    ser = truth["totals"]["series"]
    rows = np.searchsorted(frame["time_s"].to_numpy(), np.asarray(ser["time_s"]) - 1e-9)
    return rows, np.asarray(ser[column], dtype=float)
