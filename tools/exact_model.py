"""Issue 11's D -0.5 question: does the filter's *own* model fail the stiffness criterion too?

Session 10's grid (fresh seeds 200-279) failed one cell, D -0.5's stiffness (RMS 2.24x the
Cramer-Rao bound), on one fit: seed 203 at 4.93x K and 2.46x D, preferred by its own record
(likelihood ratio 12.2 against the truth's frequency). With zeta near 1 the roll mode is
nearly two real poles and can trade places with the forcing's pole. If records simulated
from the filter's exact model (white encoder and balance noise, a first-order Gauss-Markov
forcing, Coulomb stick-slip and viscous bearing, nothing else) do the same as often, then no
estimator that reads the record alone meets a local-bound RMS criterion in this cell: the
far optimum is where the likelihood is, and the bound (27 % of K) describes only the
quadratic region. If they do not, the simulator's effects hold a model error to be found.

Decided before running (session 11): seeds 0-79, the D -0.5 cell's values (K 0.01254 at
theta 6 deg, D -0.5, forcing one pole at 8 Hz with rms 3e-4, 45 s at 5 ms, the sample
bearing's 0.993 rad/s^2 Coulomb and 0.0222 1/s viscous, encoder 0.03 deg, balance 1e-4),
and the same without a bearing; classify's gates as they are (:func:`rollpipe.stages.
_stationary_ml.gate`). Reported per cell: fitted / withheld, medians, RMS over the
Cramer-Rao bound of the true model (:func:`tools.validate_ml.cramer_rao`), coverage, and
the fits with K outside x0.5-x2 of the truth ("far").

``--simulator``: the same table from rollpipe's simulator (tools/validate_ml.py's D -0.5
cell, as classify runs it) on development seeds 120-199, with the stiffness gate off in the
fit and applied after it, so that the far fits it withholds are seen too.

Usage::

    python tools/exact_model.py [--seeds 80] [--jobs 2] [--journal docs/exact_model_runs.jsonl]
    python tools/exact_model.py --simulator [--journal docs/exact_model_sim_runs.jsonl]
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rollpipe.models.coulomb_filter import CoulombFilterML  # noqa: E402
from rollpipe.models.linear_ml import RigConstants  # noqa: E402
from rollpipe.stages._stationary_ml import (  # noqa: E402
    MAX_STIFFNESS_LOG_SE,
    MISFIT_P,
    gate,
    stationary_ml,
)
from tools import _grid, validate_ml  # noqa: E402
from tools.validate_ml import CELLS, CENTRE, cramer_rao, simulate  # noqa: E402

#: the files whose code makes a row: the grid's, and this one (journal rows are reused
#: only under the same code, :func:`tools._grid.run_grid`)
SOURCES = (*validate_ml.SOURCES, "tools/exact_model.py")

#: the grid's rig (docs/SIMULATOR.md's sample model on the sample rig)
META = {
    "qbar_pa": 29800.0,
    "area_m2": 0.465,
    "span_m": 1.36,
    "velocity_mps": 262.0,
    "ixx_kgm2": 0.9,
}
RIG = RigConstants.from_meta(META)
#: the sample bearing [rad/s^2] and [1/s]: 0.8934 N m and 0.02 N m s on 0.9 kg m^2
SAMPLE_FC, SAMPLE_CV = 0.8934 / 0.9, 0.02 / 0.9


def euler_record(
    seed: int,
    fc: float,
    K: float,
    D: float,
    seconds: float = 45.0,
    dt: float = 0.005,
    a: float = 2 * math.pi * 8,
    sig_w: float = 3e-4,
    cv: float = 0.0,
    rig: RigConstants = RIG,
    encoder_rad: float = math.radians(0.03),
    balance: float = 1e-4,
):
    """(t, phi, cl) of the filter's own model, integrated by Euler at 0.25 ms.

    ``cl = -K phi + D beta p + w`` (the balance reads the aerodynamic moment), the motion
    ``p' = alpha cl - cv p - fc sgn`` with Coulomb stick-slip (stuck while ``|alpha cl -
    cv p| <= fc`` at rest), ``w`` a first-order Gauss-Markov forcing of corner ``a`` and
    stationary rms ``sig_w``; white encoder and balance noise."""
    rng = np.random.default_rng(100 + seed)
    h = 2.5e-4
    n, dec = int(seconds / h), int(round(dt / h))
    xi = rng.standard_normal(n) * math.sqrt(2 * a * sig_w**2 * h)
    phi = p = w = 0.0
    out = np.empty((n // dec, 3))
    for i in range(n // dec * dec):
        aero = rig.alpha * (-K * phi + D * rig.beta * p + w)
        if p == 0.0 and abs(aero) <= fc:
            acc = 0.0
        else:
            acc = (
                aero - cv * p - fc * (math.copysign(1.0, p) if p != 0 else math.copysign(1.0, aero))
            )
        pn = p + h * acc
        if fc > 0 and pn * p < 0 and abs(aero) <= fc:
            pn = 0.0
        phi += h * p
        p = pn
        w += -a * w * h + xi[i]
        if i % dec == 0:
            out[i // dec] = (phi, p, w)
    phi_t, p_t, w_t = out.T
    y1 = phi_t + rng.standard_normal(phi_t.size) * encoder_rad
    y2 = -K * phi_t + D * rig.beta * p_t + w_t + rng.standard_normal(phi_t.size) * balance
    return np.arange(phi_t.size) * dt, y1, y2


CELL = replace(CENTRE, name="exact D -0.5", damping=-0.5)
#: (name, Coulomb [rad/s^2], viscous [1/s])
BEARINGS = (("sample bearing", SAMPLE_FC, SAMPLE_CV), ("no bearing", 0.0, 0.0))


def one(task: tuple[str, float, float, int]) -> dict:
    name, fc, cv, seed = task
    t, y1, y2 = euler_record(seed, fc, CELL.stiffness, CELL.damping, CELL.duration_s, cv=cv)
    m = CoulombFilterML().fit(t, y1, y2, RIG, fc, cv)
    status = gate(m, MISFIT_P, MAX_STIFFNESS_LOG_SE)
    lo, hi = m.stiffness_interval_
    return {
        "cell": name,
        "seed": seed,
        "status": status,
        "K_ratio": m.stiffness_ / CELL.stiffness,
        "D_ratio": m.damping_ / CELL.damping,
        "K_se": m.stiffness_se_,
        "D_se": m.damping_se_,
        "K": m.stiffness_,
        "D": m.damping_,
        "log_se": m.stiffness_log_se_,
        "set_lo": lo,
        "set_hi": hi,
        "order": m.forcing_order_,
        "zeta": m.damping_ratio_,
        "n": t.size,
    }


def one_simulated(seed: int) -> dict:
    """A D -0.5 grid run of rollpipe's simulator, the stiffness gate applied after the fit."""
    cell = next(c for c in CELLS if c.name == "D -0.5")
    frame, meta, bearing = simulate(cell, seed)
    ml = stationary_ml(
        frame, meta, float(frame.time_s.iloc[0]), bearing, 0.5, 10.0, max_stiffness_se=math.inf
    )
    log_se = float(ml["ml_stiffness_log_se"])
    status = ml["ml_status"]
    if status == "ok" and log_se > MAX_STIFFNESS_LOG_SE:
        status = f"not_identifiable: the stiffness's log SE {log_se:.3f} > {MAX_STIFFNESS_LOG_SE}"
    K, D = ml["stiffness_ml"], ml["damping_ml"]
    return {
        "cell": "simulator",
        "seed": seed,
        "status": status,
        "K_ratio": K / cell.stiffness,
        "D_ratio": D / cell.damping,
        "K_se": ml["stiffness_ml_se"],
        "D_se": ml["damping_ml_se"],
        "K": K,
        "D": D,
        "log_se": log_se,
        "set_lo": math.nan,
        "set_hi": math.nan,
        "order": ml["forcing_order"],
        "zeta": math.nan,
        "n": len(frame),
        "coulomb_nm": bearing.coulomb_torque_nm(float(np.median(frame.radial_load_n))),
    }


def _exact_key(task: tuple[str, float, float, int]) -> tuple[str, int]:
    return task[0], task[3]


def _simulated_key(seed: int) -> tuple[str, int]:
    return "simulator", seed


def _far(x: dict) -> bool:
    """K fitted outside x0.5-x2 of the truth (a far optimum)."""
    return math.isfinite(x["K_ratio"]) and not 0.5 <= x["K_ratio"] <= 2.0


def summary(rows: list[dict], name: str, fc: float, cv: float) -> str:
    r = [x for x in rows if x["cell"] == name]
    ok = [x for x in r if x["status"] == "ok"]
    if name == "simulator":  # the grid's bound: the bearing's torque at its median load
        fc = float(np.median([x["coulomb_nm"] for x in r])) / META["ixx_kgm2"]
    crb_k, crb_d = cramer_rao(
        CELL, META, r[0]["n"], 0.005, fc * META["ixx_kgm2"], cv * META["ixx_kgm2"]
    )
    K = np.array([x["K"] for x in ok])
    D = np.array([x["D"] for x in ok])
    Kse = np.array([x["K_se"] for x in ok])
    Dse = np.array([x["D_se"] for x in ok])
    kt, dt_ = CELL.stiffness, CELL.damping
    far_all = [x for x in r if _far(x)]
    far_ok = [x for x in ok if _far(x)]
    with_set = [x for x in r if math.isfinite(x["set_lo"])]
    in_set = sum(x["set_lo"] <= kt <= x["set_hi"] for x in with_set)
    return (
        f"| {name} | {len(r)} | {len(ok)} | {np.median(D / dt_):.3f} | "
        f"{math.sqrt(np.mean((D - dt_) ** 2)) / crb_d:.2f} | "
        f"{np.mean(np.abs(D - dt_) <= 1.96 * Dse):.0%} | {np.median(K / kt):.3f} | "
        f"{math.sqrt(np.mean((K - kt) ** 2)) / crb_k:.2f} | "
        f"{np.mean(np.abs(K - kt) <= 1.96 * Kse):.0%} | {crb_k / kt:.0%} | "
        f"{len(far_all)} ({len(far_ok)}) | "
        + (f"{in_set}/{len(with_set)} |" if with_set else "- |")
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, default=80)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--journal", type=Path, default=None)
    p.add_argument("--simulator", action="store_true", help="rollpipe's simulator, seeds 120-199")
    args = p.parse_args(argv)
    stem = "exact_model_sim_runs" if args.simulator else "exact_model_runs"
    args.journal = args.journal or ROOT / "docs" / f"{stem}.jsonl"
    if args.simulator:
        cells = (("simulator", SAMPLE_FC, SAMPLE_CV),)
        fn, tasks = one_simulated, list(range(120, 120 + args.seeds))
        key = _simulated_key
    else:
        cells, fn, key = BEARINGS, one, _exact_key
        tasks = [(n, fc, cv, s) for n, fc, cv in BEARINGS for s in range(args.seeds)]
    stamp = _grid.source_hash(ROOT, SOURCES)
    done = _grid.run_grid(fn, tasks, key, stamp, args.jobs, args.journal)
    print(
        "| cell | runs | fitted | median D/Dt | D RMS/CRB | D cov | median K/Kt | K RMS/CRB |"
        " K cov | CRB K/Kt | far K (fitted) | truth in K set |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n, fc, cv in cells:
        print(summary(done, n, fc, cv))
    far = [x for x in done if _far(x)]
    for x in sorted(far, key=lambda x: (x["cell"], x["seed"])):
        print(
            f"far: {x['cell']} seed {x['seed']}: K x{x['K_ratio']:.2f}, D x{x['D_ratio']:.2f}, "
            f"log SE {x['log_se']:.3f}, status {x['status'][:60]}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
