"""The filter-error correction's split step: time and damping at 2.5, 1 and 0.5 ms.

The benchmark record of bench/bench_fuzzy_ml.py (the stable sample run at 60 s, 12,001
samples), fuzzy_fit's least-squares model, then the local correction (fuzzy_fit's
default) with :class:`rollpipe.models.fuzzy_filter.FuzzyFilterML`'s step set to each value
in turn (a warm-up call, then one timed call each, in one process: compare the ratios).
The step's kick is O(h), so the damping's moves between steps show its error.

    taskset -c 0 .venv/bin/python bench/bench_fuzzy_step.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.bench_fuzzy_ml import least_squares, record  # noqa: E402
from rollpipe.models import fuzzy_filter  # noqa: E402
from rollpipe.stages._fuzzy_ml import ml_correction  # noqa: E402
from rollpipe.stages.handoffs import BearingTorque  # noqa: E402

STEPS = (2.5e-3, 1e-3, 5e-4)


def main() -> None:
    frame, meta, up, _ = record()
    model = least_squares(frame, meta, up)
    bearing = up.get(BearingTorque)
    init = fuzzy_filter.FuzzyFilterML.__init__
    try:
        for step in STEPS:

            def with_step(self, step_s=step, skip_s=0.2):
                init(self, step_s, skip_s)

            fuzzy_filter.FuzzyFilterML.__init__ = with_step
            ml_correction(model, frame, meta, bearing, 0.5, 1e-3, "local")
            start = time.perf_counter()
            _, s = ml_correction(model, frame, meta, bearing, 0.5, 1e-3, "local")
            took = time.perf_counter() - start
            print(
                f"| {step * 1e3:g} ms | {took:.2f} s | {s['fuzzy_ml_damping']:+.4f} +-"
                f" {s['fuzzy_ml_dD_se']:.4f} | {s['fuzzy_ml_status']} |"
            )
    finally:
        fuzzy_filter.FuzzyFilterML.__init__ = init


if __name__ == "__main__":
    main()
