"""classify on turbulent double-well runs: a departure counts only when the roll settles.

Simulated double-well runs (the sample fighter at theta 9.57 deg, ``cl_beta`` +0.012,
``cl_beta3`` -4.3: wells at -18.4 and +18.7 deg, barrier at -0.3 deg), released in the
upper well; turbulence drives swings toward the barrier of every size, some past it
and back, and real drops. A *true drop* is a truth event (``<run_id>.truth.yaml``:
the simulator's well-to-well commitments on the true motion) after which the motion
stays at least ``settle_s`` = 1 s (about one in-well swing period) in the new well, taken in sequence (a return from a
visit shorter than that is no drop either). A detected departure matches a true drop
within 0.5 s (one to one).

Measured, 10 seeds per level (tolerance 0.5 s, settle 1 s; ``python
tests/stages/test_classify_events.py`` prints it):

==================  =====  =====================  =====================
turbulence rms_cl   drops  new: precision/recall  old: precision/recall
==================  =====  =====================  =====================
0.0005              23     1.00 / 1.00  (23/23)   0.68 / 1.00  (23/34)
0.0007              78     0.98 / 0.78  (61/62)   0.26 / 0.99  (77/301)
pooled              101    0.99 / 0.83  (84/85)   0.30 / 0.99  (100/335)
==================  =====  =====================  =====================

The old code (every commitment of the averaged angle counted, wells at every density
mode) reported 335 events for 101 drops. The drops the new code misses are visits of
1-2 s that the 2-s averaged angle does not carry half-way into the new well.
Asserted, pooled: precision >= 0.9 and recall >= 0.75 (the measured recall less 2.2
binomial standard errors, 0.037); per level precision >= 0.85 and recall >= 0.65 (the
0.0007 level's recall less 2.8 SE, 0.047). The old code's pooled precision (0.30)
fails the first by far (tested below at 0.0007: < 0.5).
"""

from __future__ import annotations

import pytest

from rollpipe.sim import parse_spec, presets, simulate_run
from rollpipe.stages import classify, ingest

DOUBLE_WELL = {
    "model": "derivative",
    "cl0": 0.00001,
    "cl_beta": [0.012],
    "cl_beta3": -4.3,
    "cl_p": -0.30,
    "cl_betadot": 1.5,
}
TURBULENCE_RMS_CL = (0.0005, 0.0007)
SEEDS = range(10)
DURATION_S = 45.0
SETTLE_S = 1.0  #: the classify default
TOLERANCE_S = 0.5


def _spec(seed: int, rms_cl: float) -> dict:
    effects = {**presets.SAMPLE_EFFECTS, "turbulence": {"rms_cl": rms_cl, "bandwidth_hz": 8.0}}
    return presets.ftr_spec(
        f"double_well_{seed}",
        aero=DOUBLE_WELL,
        effects=effects,
        seed=seed,
        duration_s=DURATION_S,
        verdict="wing_drop",
        rig={"theta_deg": 9.57},
        initial={"phi_deg": 18.0},
    )


def settled_drops(events: list[dict], t_end_s: float, settle_s: float) -> list[float]:
    """Times [s] of the truth events after which the motion stays >= settle_s in the new well."""
    if not events:
        return []
    cur, out = events[0]["from_phi_deg"], []
    for k, e in enumerate(events):
        end = events[k + 1]["t_s"] if k + 1 < len(events) else t_end_s
        stays = end - e["t_s"] >= settle_s or k + 1 == len(events)
        if stays and e["to_phi_deg"] != cur:
            out.append(e["t_s"])
            cur = e["to_phi_deg"]
    return out


def match(detected: list[float], true: list[float], tol_s: float) -> int:
    """Detected events matching a true one within ``tol_s``, one to one."""
    used: set[int] = set()
    for d in detected:
        free = [k for k, t in enumerate(true) if abs(t - d) <= tol_s and k not in used]
        if free:
            used.add(free[0])
    return len(used)


def _score(cfg: classify.ClassifyConfig, rms_cl: float) -> tuple[int, int, int]:
    """(matched, detected, true) over the seeds."""
    tp = n_det = n_true = 0
    for seed in SEEDS:
        (run,) = parse_spec({"runs": [_spec(seed, rms_cl)]}, "double-well test")
        frame, meta, truth = simulate_run(run)
        ing = ingest.run(frame, meta, ingest.IngestConfig())
        got = classify.run(ing.frame, meta, cfg, None).scalars["wing_drop_times_s"]
        true = settled_drops(truth.get("events", []), DURATION_S, SETTLE_S)
        tp += match(got, true, TOLERANCE_S)
        n_det += len(got)
        n_true += len(true)
    return tp, n_det, n_true


@pytest.fixture(scope="module")
def scores() -> dict[float, tuple[int, int, int]]:
    cfg = classify.ClassifyConfig(settle_s=SETTLE_S)
    return {rms: _score(cfg, rms) for rms in TURBULENCE_RMS_CL}


def test_departures_on_turbulent_double_well_runs_are_the_drops(scores):
    tp = sum(s[0] for s in scores.values())
    n_det = sum(s[1] for s in scores.values())
    n_true = sum(s[2] for s in scores.values())
    assert n_true >= 80, scores  # enough drops for the rates to mean something
    assert tp / n_det >= 0.9, scores
    assert tp / n_true >= 0.75, scores
    for tp_l, det_l, true_l in scores.values():  # no level carried by the other
        assert tp_l / max(det_l, 1) >= 0.85 and tp_l / max(true_l, 1) >= 0.65, scores


def test_settle_time_is_what_separates_excursions_from_drops():
    # without the settle condition and the barrier-depth check (the old rule), the
    # swings past the barrier and back are counted: precision falls far below 0.9
    old = classify.ClassifyConfig(settle_s=0.0, barrier_max_dip=1.0)
    tp, n_det, n_true = _score(old, TURBULENCE_RMS_CL[1])
    assert tp / n_det < 0.5, (tp, n_det, n_true)


if __name__ == "__main__":  # print the table of the module docstring
    for cfg, name in [
        (classify.ClassifyConfig(settle_s=SETTLE_S), "new"),
        (classify.ClassifyConfig(settle_s=0.0, barrier_max_dip=1.0), "old"),
    ]:
        pooled = [0, 0, 0]
        for rms in TURBULENCE_RMS_CL:
            s = _score(cfg, rms)
            pooled = [a + b for a, b in zip(pooled, s, strict=True)]
            print(name, rms, s, f"P {s[0] / max(s[1], 1):.3f} R {s[0] / max(s[2], 1):.3f}")
        tp, det, true = pooled
        print(name, "pooled", pooled, f"P {tp / max(det, 1):.3f} R {tp / max(true, 1):.3f}")
