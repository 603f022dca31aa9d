"""Simulated free-to-roll runs shared by the identification-chain tests (not a test module)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from rollpipe.sim import load_spec, parse_spec, presets, simulate_run
from rollpipe.stages import derivatives, friction, fuzzy_fit, ingest
from rollpipe.stages import filter as filter_stage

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


def simulate(run_id: str, aero: dict, effects: dict, seed: int, **over):
    """(ingest+friction frame, meta, truth) of one simulated run."""
    spec = presets.ftr_spec(run_id, aero, effects, seed=seed, **over)
    (run,) = parse_spec({"runs": [spec]}, "test")
    return _prepare(run)


def _prepare(run):
    frame, meta, truth = simulate_run(run)
    ing = ingest.run(frame, meta, ingest.IngestConfig())
    fr = friction.run(ing.frame, meta, friction.FrictionConfig(), {"ingest": ing.scalars})
    return fr.frame, meta, truth


@lru_cache(maxsize=4)
def sample_run(run_id: str):
    """A sample run of configs/synth/sample_runs.yaml, simulated (same as sample_runs/)."""
    (run,) = [r for r in load_spec(ROOT / "configs/synth/sample_runs.yaml") if r.run_id == run_id]
    return _prepare(run)


def through_filter(frame, meta):
    """ingest -> friction -> filter on a raw run frame: (frame, upstream scalars)."""
    ing = ingest.run(frame, meta, ingest.IngestConfig())
    fr = friction.run(ing.frame, meta, friction.FrictionConfig(), {"ingest": ing.scalars})
    fi = filter_stage.run(fr.frame, meta, filter_stage.FilterConfig(), {})
    return fi.frame, {"ingest": ing.scalars, "filter": fi.scalars}


def through_fuzzy_fit(frame, meta):
    """... -> fuzzy_fit (defaults) on a raw run frame: (frame, upstream scalars)."""
    fi_frame, up = through_filter(frame, meta)
    fz = fuzzy_fit.run(fi_frame, meta, fuzzy_fit.FuzzyFitConfig(), {"filter": up["filter"]})
    return fz.frame, {**up, "fuzzy_fit": fz.scalars}


def chain(frame, meta, filter_cfg=None, fit_cfg=None, deriv_cfg=None):
    """filter -> fuzzy_fit -> derivatives; returns the three results."""
    r1 = filter_stage.run(frame, meta, filter_cfg or filter_stage.FilterConfig(), {})
    r2 = fuzzy_fit.run(
        r1.frame, meta, fit_cfg or fuzzy_fit.FuzzyFitConfig(), {"filter": r1.scalars}
    )
    r3 = derivatives.run(
        r2.frame,
        meta,
        deriv_cfg or derivatives.DerivativesConfig(),
        {"filter": r1.scalars, "fuzzy_fit": r2.scalars},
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
