"""classify: a record cut while its swings grow is divergent, with or without a roll stop.

Simulated runs of the sample fighter at theta 6 deg with a destabilising
``cl_betadot`` (3.0: the swings grow from 2 deg at 0.05-1 1/s, depending on the seed's
turbulence, toward a large-amplitude cycle near 35 deg that kinematic saturation
allows); each record is cut (recording stopped, safety cut) at the first sample where
``|phi|`` reaches 25 deg, well inside the 60 deg roll stop. Classified from ingest alone
over 10 seeds, once with ``roll_stop_deg`` 60 in the metadata (not reached) and once
without it.

Measured: 20 of 20 divergent (the swings grew from 1.2-2.7 deg to 23-25 deg, cut
between 7.3 and 25.8 s). Before (v0.2) the same 20 records gave, with the stop in the
metadata, 8 stable and 2 wing_rock (a stop not reached made growth count for nothing)
and, without it, 8 divergent and 2 wing_rock (only second-half growth counted).
Asserted: every cut record divergent (a rule, not a rate: a cut record has no settled
motion to call anything else), and the full 60 s records of two seeds (fastest and
slowest growth), whose swings settle near 35 deg, wing_rock (all 10 are).
"""

from __future__ import annotations

import numpy as np
import pytest

from rollpipe.sim import parse_spec, presets, simulate_run
from rollpipe.stages import classify, ingest

GROWING = {"model": "derivative", "cl_beta": [-0.12], "cl_p": -0.3, "cl_betadot": 3.0}
SEEDS = range(10)
CUT_DEG = 25.0


def _simulate(seed: int):
    spec = presets.ftr_spec(
        f"growing_{seed}",
        aero=GROWING,
        effects=presets.SAMPLE_EFFECTS,
        seed=seed,
        duration_s=60.0,
        verdict="divergent",
        rig={"theta_deg": 6.0},
    )
    (run,) = parse_spec({"runs": [spec]}, "divergent test")
    frame, meta, _ = simulate_run(run)
    return frame, meta


def _verdict(frame, meta, roll_stop_deg):
    m = {k: v for k, v in meta.items() if k != "roll_stop_deg"}
    if roll_stop_deg is not None:
        m["roll_stop_deg"] = roll_stop_deg
    ing = ingest.run(frame, m, ingest.IngestConfig())
    return classify.run(ing.frame, m, classify.ClassifyConfig(), None).scalars


@pytest.fixture(scope="module")
def runs():
    return {seed: _simulate(seed) for seed in SEEDS}


@pytest.mark.parametrize("roll_stop_deg", [60.0, None], ids=["stop_not_reached", "no_stop"])
def test_record_cut_during_growth_is_divergent(runs, roll_stop_deg):
    got = {}
    for seed, (frame, meta) in runs.items():
        phi = frame["phi_deg"].to_numpy()
        k = int(np.argmax(np.abs(phi) >= CUT_DEG))
        assert k > 0, seed
        s = _verdict(frame.iloc[: k + 1].reset_index(drop=True), meta, roll_stop_deg)
        got[seed] = (s["verdict"], s["verdict_evidence"])
    assert all(v == "divergent" for v, _ in got.values()), got


def test_the_same_runs_settled_are_wing_rock(runs):
    for seed in (0, 3):  # the fastest and the slowest grower
        frame, meta = runs[seed]
        assert _verdict(frame, meta, 60.0)["verdict"] == "wing_rock", seed
