"""Linear maximum likelihood (models/linear_ml.py) beside the equation-error fit, one run.

A 60 s, 200 Hz (12,001-sample) record of the linear rig driven by first-order
turbulence (tests/models/test_linear_ml.py's simulator), both fitted in the same
process: Whittle ML with forcing orders 1 and 2 (the default), and least squares of
``cl`` on ``(1, phi, p_hat)``. Then a 60 s record of rollpipe's simulator with the
sample bearing (tools/validate_ml.py's centre cell): the ML with the bearing in the rig's
equation of motion (the filter-error method, models/coulomb_filter.py), as classify runs
it, after one warm-up call (numba compiles the filter once per machine, cached on disk),
and the same filter on a record without a bearing (a linear Kalman filter).
Median of ``--repeats``.

.venv/bin/python bench/bench_linear_ml.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._timing import median_time  # noqa: E402
from rollpipe.models.linear_ml import LinearRollML  # noqa: E402
from tests.models.test_linear_ml import D_TRUE, RIG, linear_run  # noqa: E402
from tools import validate_ml  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    t, phi, cl, _ = linear_run(7, duration_s=60.0)

    def ls() -> float:
        p_hat = np.gradient(phi, t) * RIG.beta
        coef, *_ = np.linalg.lstsq(np.column_stack([np.ones_like(phi), phi, p_hat]), cl, rcond=None)
        return float(coef[2])

    t_ml, ml = median_time(lambda: LinearRollML().fit(t, phi, cl, RIG), args.repeats)
    t_ls, d_ls = median_time(ls, args.repeats)
    print(f"{t.size} samples; truth D {D_TRUE}")
    print(
        f"| Whittle ML, orders 1 and 2 | {t_ml:.2f} s | D {ml.damping_:+.4f} +- {ml.damping_se_:.4f} |"
    )
    print(f"| least squares (1, phi, p_hat) | {t_ls * 1000:.1f} ms | D {d_ls:+.4f} |")
    print(f"ratio ML / LS: {t_ml / t_ls:.0f}x")
    cell = replace(validate_ml.CENTRE, duration_s=60.0)
    frame, meta, bearing = validate_ml.simulate(cell, 0)

    def with_bearing() -> dict:
        t0 = float(frame.time_s.iloc[0])
        return validate_ml.stationary_ml(frame, meta, t0, bearing, 0.5, 10.0)

    import time

    start = time.perf_counter()
    with_bearing()
    first = time.perf_counter() - start
    t_b, out = median_time(with_bearing, args.repeats)
    print(
        f"| ML with the sample bearing ({len(frame)} samples, filter-error method) | {t_b:.2f} s |"
        f" D {out['damping_ml']:+.4f} +- {out['damping_ml_se']:.4f} (truth {cell.damping}) |"
        f" first call {first:.2f} s |"
    )

    # classify's estimator on a run without a bearing: the same filter, linear
    nb = replace(validate_ml.CENTRE, duration_s=60.0, bearing="none")
    frame_nb, meta_nb, bearing_nb = validate_ml.simulate(nb, 0)

    def without_bearing() -> dict:
        t0 = float(frame_nb.time_s.iloc[0])
        return validate_ml.stationary_ml(frame_nb, meta_nb, t0, bearing_nb, 0.5, 10.0)

    t_nb, out_nb = median_time(without_bearing, args.repeats)
    print(
        f"| ML without a bearing ({len(frame_nb)} samples, the same filter: linear) |"
        f" {t_nb:.2f} s | D {out_nb['damping_ml']:+.4f} +- {out_nb['damping_ml_se']:.4f}"
        f" (truth {nb.damping}) |"
    )


if __name__ == "__main__":
    main()
