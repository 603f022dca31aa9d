"""Issue 12: why the oracle (the filter-error correction on the *true* table) reads the
release cells' damping low (seeds 116-131: median D/D_true 0.92 at 45 s, 0.90 at D -0.5,
0.85 at 20 s), where part 1's linear fit of the same simulator on the stretch from 5 s is
unbiased (0.98-1.00 over 80 seeds).

Per run of a release cell (development seeds, not a grid's): the uniform oracle over the
whole record (as the grid fits it), the same fit on the record from 5 s (the release left
out), and part 1's linear filter-error fit from 5 s (classify's estimator). If the bias
goes with the release, the record from 5 s reads D right in both.

    python tools/probe_release_bias.py [--seeds 16] [--first-seed 0] [--jobs 2]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from rollpipe.models.fuzzy_filter import FuzzyFilterML  # noqa: E402
from rollpipe.models.linear_ml import RigConstants  # noqa: E402
from rollpipe.stages._fuzzy_ml import bearing_rates  # noqa: E402
from rollpipe.stages._stationary_ml import despike, stationary_ml  # noqa: E402
from rollpipe.stages.handoffs import BearingTorque  # noqa: E402
from tools import _grid  # noqa: E402
from tools import validate_fuzzy_ml as V  # noqa: E402

CELLS = ("release, D -0.25", "release, 20 s", "release, D -0.5")
SOURCES = (*V.SOURCES, "rollpipe/stages/_stationary_ml.py", "tools/probe_release_bias.py")


def _oracle(frame, meta, run, bearing, rig, tg, start_s: float) -> tuple[float, float]:
    """(D, D_se) of the uniform oracle fitted on the record from ``start_s``."""
    table = V.true_table(run, frame, meta)
    fc, cv = bearing_rates(frame, meta, bearing)
    keep = frame["time_s"].to_numpy() >= frame["time_s"].iloc[0] + start_s
    part = frame[keep].reset_index(drop=True)
    fit = FuzzyFilterML().fit(
        part["time_s"].to_numpy(float),
        part["phi_rad"].to_numpy(float),
        despike(part["cl_balance"].to_numpy(float)),
        part["p_rad_s"].to_numpy(float),
        table,
        rig,
        fc,
        cv,
    )
    # the target read along the whole record's path, as the grid reads it
    _, d = V.read(table, tg, frame, rig, fit.dK_, fit.dD_)
    ok = fit.converged_ and fit.whiteness_p_ >= 1e-3
    return (d if ok else math.nan), fit.dD_se_


def one(task) -> dict:
    name, seed = task
    (cell,) = [c for c in V.CELLS if c.name == name]
    frame, meta, up, truth, run = V.simulate(cell, seed)
    bearing = up.get(BearingTorque)
    rig = RigConstants.from_meta(dict(meta))
    tg = V.targets(cell, run, truth, frame)
    row = {"cell": name, "seed": seed, "D_true": tg["D_true"]}
    row["D_full"], row["se_full"] = _oracle(frame, meta, run, bearing, rig, tg, 0.0)
    row["D_from5"], row["se_from5"] = _oracle(frame, meta, run, bearing, rig, tg, 5.0)
    lin = stationary_ml(frame, meta, 5.0, bearing, 0.5, 10.0)
    row["D_linear"] = lin["damping_ml"] if lin["ml_status"] == "ok" else math.nan
    row["se_linear"] = lin["damping_ml_se"]
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--journal", type=Path, default=Path("/tmp/probe_release_bias.jsonl"))
    args = ap.parse_args(argv)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    rows = _grid.run_grid(
        one,
        [(c, s) for c in CELLS for s in seeds],
        lambda t: t,
        _grid.source_hash(ROOT, SOURCES),
        args.jobs,
        args.journal,
    )
    print("| cell | runs | oracle, whole record | oracle, from 5 s | linear, from 5 s |")
    print("|---|---|---|---|---|")
    for name in CELLS:
        r = [x for x in rows if x["cell"] == name]
        cols = []
        for k in ("D_full", "D_from5", "D_linear"):
            q = np.array([x[k] / x["D_true"] for x in r], float)
            q = q[np.isfinite(q)]
            se = 1.2533 * np.std(q) / math.sqrt(max(q.size, 1))
            cols.append(f"{np.median(q):.3f} +- {se:.3f} (mean {np.mean(q):.3f}, n {q.size})")
        print(f"| {name} | {len(r)} | " + " | ".join(cols) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
