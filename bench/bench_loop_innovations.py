"""The loop's innovations score on a 60 s, 200 Hz turbulence-driven run (12,001 samples).

    taskset -c 0 .venv/bin/python bench/bench_loop_innovations.py [--repeats 1]

The stable sample run (``ftr_stable_a6`` of configs/synth/sample_runs.yaml, its bearing
included) made 60 s long, through ingest -> friction -> filter -> fuzzy_fit once; then timed, with
``t_min: 0`` so that every rig candidate is scored (the issue's worst case):

- the whole discrepancy stage (score ``innovations``: every candidate's held-out
  innovations likelihood over five blocks, the drop-one joint fits where two or more are
  accepted);
- the three candidates' held-out gains alone, warm-started (the baseline's all-data fit
  starts each fold's baseline, which starts the fold's extensions) and cold (every fit
  from the equation-error start), with the filter passes each made and the largest
  difference of their gains (both must reach the same optima).

Prints medians of repeats (one core: compare the ratios of one run).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import yaml  # noqa: E402

from rollpipe.models.loop import CAUSES, ReplayLoop  # noqa: E402
from rollpipe.models.loop_innovations import InnovationLoop  # noqa: E402
from rollpipe.sim import parse_spec, simulate_run  # noqa: E402
from rollpipe.stages import discrepancy  # noqa: E402
from rollpipe.stages.handoffs import FittedFuzzy, IngestSummary  # noqa: E402
from tests.stages._chain_runs import after, through_fuzzy_fit  # noqa: E402

SPEC = Path(__file__).resolve().parents[1] / "configs" / "synth" / "sample_runs.yaml"


def _gains(loop: ReplayLoop, warm: bool) -> tuple[float, dict, dict]:
    t0 = time.perf_counter()
    inn = InnovationLoop(loop, warm=warm)
    gains = {c: inn.gain(c)["gain_nats"] for c in CAUSES}
    return time.perf_counter() - t0, gains, dict(inn.score.passes)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    data = yaml.safe_load(SPEC.read_text())
    (raw,) = [r for r in data["runs"] if r["run_id"] == "ftr_stable_a6"]
    raw["duration_s"] = 60.0  # 12,001 samples at 200 Hz (the sample run is 45 s)
    spec = {**{k: v for k, v in data.items() if k != "runs"}, "runs": [raw]}
    (run,) = parse_spec(spec, "bench")
    frame, meta, _ = simulate_run(run)
    fitted, results = through_fuzzy_fit(frame, meta)
    up = after(**results)
    cfg = dataclasses.replace(discrepancy.DiscrepancyConfig(), t_min=0.0, score="innovations")
    fz = up.get(FittedFuzzy)
    f_dom = float(up.get(IngestSummary).f_dominant_hz or 0.0)
    stage, warm, cold = [], [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        res = discrepancy.run(fitted, meta, cfg, up)
        stage.append(time.perf_counter() - t0)
        loop = ReplayLoop(fitted, meta, cfg, fz.model_for(fitted), fz.kept(fitted), fz.nodes, f_dom)
        warm.append(_gains(loop, True))
        cold.append(_gains(loop, False))
    med = sorted(stage)[len(stage) // 2]
    s = res.scalars
    print(f"run ftr_stable_a6: {len(fitted)} samples, {len(s['candidates'])} candidates scored")
    print(
        f"cause {s['cause']}; candidates "
        + ", ".join(f"{c['cause']} {c['gain_nats']:+.1f} nats" for c in s["candidates"])
    )
    print(f"| discrepancy stage, every candidate scored (innovations) | {med:.1f} s |")
    for name, runs in (("warm", warm), ("cold", cold)):
        secs, gains, passes = sorted(runs, key=lambda r: r[0])[len(runs) // 2]
        print(
            f"| three candidates' held-out gains, {name} starts | {secs:.1f} s | "
            f"{passes['fit']} fit passes, {passes['score']} scoring passes |"
        )
    dev = max(abs(warm[0][1][c] - cold[0][1][c]) for c in CAUSES)
    print(
        f"largest |warm - cold| gain: {dev:.2f} nats; cold / warm time "
        f"{cold[0][0] / warm[0][0]:.2f}"
    )


if __name__ == "__main__":
    main()
