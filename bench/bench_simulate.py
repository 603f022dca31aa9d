"""Simulator: a 60 s free-to-roll run at 200 Hz output with every effect on.

.venv/bin/python bench/bench_simulate.py [--repeats 7]

Prints the median wall time of (a) the integration alone, (b) one whole run in memory
(integration, effects, truth totals, equilibria, events) and (c) the run written to
disk (CSV + sidecar + truth.yaml) via ``simulate_spec``. Target: (c) <= 1 s.
"""

from __future__ import annotations

import argparse
import copy
import math
import sys
import tempfile
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._timing import median_time  # noqa: E402
from rollpipe.physics.rig_integrator import simulate_ftr  # noqa: E402
from rollpipe.sim import presets, simulate_run, simulate_spec  # noqa: E402
from rollpipe.sim.aero import model_from_spec  # noqa: E402
from rollpipe.sim.ftr import output_times, rig_from_spec  # noqa: E402
from rollpipe.sim.spec import parse_spec  # noqa: E402

RUN = presets.ftr_spec(
    "bench_ftr",
    effects={  # every effect on
        **presets.SAMPLE_EFFECTS,
        "time_skew": {"balance_delay_s": 0.004},
        "inertia_error": {"fraction": 0.05},
    },
    verdict="wing_rock",
    seed=1,
    duration_s=60.0,
)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--aero", default="derivative", choices=["derivative", "lag"])
    args = ap.parse_args()
    raw = copy.deepcopy(RUN)
    if args.aero == "lag":
        raw["aero"] = {
            "model": "lag",
            "cl_beta": [-0.04],
            "cl_p": -0.08,
            "c_sep": -0.15,
            "t_lag": 12.0,
            "beta_sat_deg": 1.0,
        }
    run = parse_spec({"runs": [raw]}, "bench")[0]
    rig = rig_from_spec(run)
    model = model_from_spec(run.aero, rig.span_m, rig.velocity_mps, run.rig.theta_deg)
    t = output_times(run.duration_s, run.sample_rate_hz)
    simulate_run(run)  # warm up imports
    # from 10 deg: the limit cycle is sustained without turbulence (from 2 deg friction wins)
    integ = median_time(lambda: simulate_ftr(model, t, math.radians(10.0), 0.0, rig), args.repeats)[
        0
    ]
    whole = median_time(lambda: simulate_run(run), args.repeats)[0]
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "bench.yaml"
        spec.write_text(yaml.safe_dump({"runs": [raw]}))
        written = median_time(lambda: simulate_spec(spec, Path(tmp) / "out"), args.repeats)[0]
    n = t.size
    print(f"free-to-roll run, {run.duration_s:g} s at {run.sample_rate_hz:g} Hz ({n} samples),")
    print(f"aero {run.aero.model}, every effect on, {args.repeats} repeats (median):")
    print(f"  integration only (RK4, 2.5 ms step)   {integ * 1e3:7.0f} ms")
    print(f"  whole run in memory (+effects, truth) {whole * 1e3:7.0f} ms")
    print(f"  simulate_spec, files written          {written * 1e3:7.0f} ms  (target <= 1000 ms)")


if __name__ == "__main__":
    main()
