"""The nonlinear filter-error fit (issue 12) beside the equation-error fit, one run.

The stable sample run's specification (configs/synth/sample_runs.yaml, ftr_stable_a6:
released from 10 deg, then turbulence-driven; the sample bearing and effects) simulated
for 60 s at 200 Hz (12,001 samples), through ingest, friction and filter; then in the
same process: fuzzy_fit by least squares (the structure search included), the
filter-error correction of that model (:func:`rollpipe.stages._fuzzy_ml.ml_correction`,
uniform and local: tabulating the model, the extended Kalman filter's scoring over
forcing orders 1 and 2),
and part 1's linear filter-error fit on the stationary stretch (classify's estimator).
One warm-up call first (numba compiles the kernel once per machine, cached on disk).
Median of ``--repeats``. ``--run ftr_wingdrop_a7p85``: the single-drop run's specification
instead (60 s, 12,001 samples; its local correction has more knots: wells, barrier, ends,
gaps filled to 8 deg since session 13).

taskset -c 0 .venv/bin/python bench/bench_fuzzy_ml.py [--repeats 3] [--run RUN_ID]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import yaml  # noqa: E402

from bench._timing import median_time  # noqa: E402
from rollpipe.sim import parse_spec, simulate_run  # noqa: E402
from rollpipe.stages import filter as filter_stage  # noqa: E402
from rollpipe.stages import friction, fuzzy_fit, ingest  # noqa: E402
from rollpipe.stages._fuzzy_ml import ml_correction  # noqa: E402
from rollpipe.stages._stationary_ml import stationary_ml  # noqa: E402
from rollpipe.stages.handoffs import BearingTorque  # noqa: E402
from tests.stages._chain_runs import after  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def record(run_id: str = "ftr_stable_a6"):
    """The benchmark's run through ingest, friction and filter: (frame, meta, upstream
    hand-offs, truth)."""
    data = yaml.safe_load((ROOT / "configs/synth/sample_runs.yaml").read_text())
    (raw,) = [r for r in data["runs"] if r["run_id"] == run_id]
    spec = {k: v for k, v in data.items() if k != "runs"}
    (run,) = parse_spec({**spec, "runs": [{**raw, "duration_s": 60.0}]}, "bench_fuzzy_ml")
    frame, meta, truth = simulate_run(run)
    ing = ingest.run(frame, meta, ingest.IngestConfig())
    fr = friction.run(ing.frame, meta, friction.FrictionConfig(), after(ingest=ing))
    fi = filter_stage.run(
        fr.frame, meta, filter_stage.FilterConfig(), after(ingest=ing, friction=fr)
    )
    return fi.frame, meta, after(ingest=ing, friction=fr, filter=fi), truth


def least_squares(frame, meta, up):
    """fuzzy_fit's least-squares model of the record (the structure search included)."""
    cfg = fuzzy_fit.FuzzyFitConfig(estimator="lstsq")
    return fuzzy_fit.run(frame, meta, cfg, up).models["model"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--run", default="ftr_stable_a6", help="a sample run's specification")
    args = ap.parse_args()
    frame, meta, up, truth = record(args.run)
    bearing = up.get(BearingTorque)
    t_ls, model = median_time(lambda: least_squares(frame, meta, up), args.repeats)

    def ml(correction: str = "uniform"):
        return ml_correction(model, frame, meta, bearing, 0.5, 1e-3, correction)

    start = time.perf_counter()
    ml()
    first = time.perf_counter() - start
    t_ml, (_, s) = median_time(ml, args.repeats)
    # fuzzy_fit's default since session 12: one correction per knot
    t_loc, (_, sl) = median_time(lambda: ml("local"), args.repeats)

    def linear():
        return stationary_ml(frame, meta, 5.0, bearing, 0.5, 10.0)

    t_lin, lin = median_time(linear, args.repeats)
    tt = truth["totals"]
    print(
        f"{len(frame)} samples; truth K {-tt['dcl_dphi_total_median']:.5f} D {tt['damping_total_median']:+.4f}"
    )
    print(f"| fuzzy_fit, least squares (structure search included) | {t_ls:.2f} s | |")
    print(
        f"| the filter-error correction (fuzzy_filter) | {t_ml:.2f} s (first call {first:.2f} s) |"
        f" K {s['fuzzy_ml_stiffness']:.5f}, D {s['fuzzy_ml_damping']:+.4f} +- {s['fuzzy_ml_dD_se']:.4f}"
        f" ({s['fuzzy_ml_status']}) |"
    )
    print(
        f"| the local correction (fuzzy_fit's default; {len(sl['fuzzy_ml_knots_rad'])} knots) |"
        f" {t_loc:.2f} s | K {sl['fuzzy_ml_stiffness']:.5f}, D {sl['fuzzy_ml_damping']:+.4f}"
        f" +- {sl['fuzzy_ml_dD_se']:.4f} ({sl['fuzzy_ml_status']}) |"
    )
    print(
        f"| part 1's linear filter-error fit (stationary stretch from 5 s) | {t_lin:.2f} s |"
        f" D {lin['damping_ml']:+.4f} +- {lin['damping_ml_se']:.4f} |"
    )
    print(
        f"ratio nonlinear / least squares: {t_ml / t_ls:.1f}x; nonlinear / linear: {t_ml / t_lin:.1f}x"
    )


if __name__ == "__main__":
    main()
