"""The discrepancy loop on a 45 s, 200 Hz free-to-roll run (9,001 samples).

    .venv/bin/python bench/bench_discrepancy.py [--repeats 3]

The hidden-skew run of configs/synth/hidden_effects.yaml (every rig candidate is
significant on it, so every candidate is scored on five held-out blocks: the loop's
expensive case) and the nothing-hidden run (no candidate: replay only), each through
ingest -> friction -> filter -> fuzzy_fit once, then timed: tabulating the model, one
replay of every window, the whole stage. Prints medians of repeats.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._timing import median_time  # noqa: E402
from rollpipe.models.loop import ReplayLoop  # noqa: E402
from rollpipe.sim import load_spec, simulate_run  # noqa: E402
from rollpipe.stages import discrepancy  # noqa: E402
from rollpipe.stages.handoffs import FittedFuzzy, IngestSummary  # noqa: E402
from tests.stages._chain_runs import after, through_fuzzy_fit  # noqa: E402

SPEC = Path(__file__).resolve().parents[1] / "configs" / "synth" / "hidden_effects.yaml"


def _prepared(run_id: str):
    (run,) = [r for r in load_spec(SPEC) if r.run_id == run_id]
    frame, meta, _ = simulate_run(run)
    fitted, results = through_fuzzy_fit(frame, meta)
    return fitted, meta, after(**results)


def _bench(run_id: str, cfg: discrepancy.DiscrepancyConfig, repeats: int) -> None:
    frame, meta, up = _prepared(run_id)
    fz = up.get(FittedFuzzy)
    model = fz.model_for(frame)
    f_dom = float(up.get(IngestSummary).f_dominant_hz or 0.0)
    loop = ReplayLoop(frame, meta, cfg, model, fz.kept(frame), fz.nodes, f_dom)
    every = list(range(len(loop.starts)))
    tab, _ = median_time(lambda: loop.tabulate(model), repeats)
    rep, _ = median_time(lambda: loop.windows(loop.base_aero, loop.base_rig, every), repeats)
    stage, res = median_time(lambda: discrepancy.run(frame, meta, cfg, up), repeats)
    n_cand = len(res.scalars["candidates"])
    print(f"run {run_id}: {len(frame)} samples, {len(every)} windows, {n_cand} candidates")
    print(f"| tabulate Cl(phi, p) (241 x 121 grid) | {tab * 1000:.0f} ms |")
    print(f"| replay every window once | {rep * 1000:.0f} ms |")
    print(f"| discrepancy stage | {stage * 1000:.0f} ms |")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    for run_id in ("hid_skew", "hid_none"):
        _bench(run_id, discrepancy.DiscrepancyConfig(), args.repeats)


if __name__ == "__main__":
    main()
