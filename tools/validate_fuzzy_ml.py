"""The recovery grid of fuzzy_fit's filter-error correction (issue 12): `make validate-fuzzy`.

Part 1's grid (tools/validate_ml.py) holds linear aerodynamics on stationary stretches.
This one runs the whole chain a user runs (ingest, friction, filter, fuzzy_fit by least
squares, then :func:`rollpipe.stages._fuzzy_ml.ml_correction` over the whole record) on
rollpipe's simulator with the sample effects (spikes, vibration line, encoder, the sample
bearing: the friction stage's estimate of it goes into the filter, not the truth), on
runs that are partly driven and partly deterministic:

- ``release``: released from 10 deg, then turbulence-driven (the stable sample run);
  D -0.25 and -0.5, 45 s, and 20 s. Targets: K and D, medians along the path.
- ``drop``: one wing drop out of a metastable level well into a banked one (the
  ``ftr_wingdrop_a7p85`` sample aerodynamics, 60 s, turbulence 4.5e-4: at the sample's
  3e-4 one seed in four dropped, at 4.5e-4 eight of eight, once each). Targets: the
  damping in the well the run dwells in longest and the stiffness at the barrier next to
  it (negative; scored only on runs that crossed it, the truth's events).
- ``drops``: repeated drops between two banked wells (``ftr_wingdrops_a9p57``, 45 s).
  Targets: the damping in the longest-dwell well, the stiffness at the barrier (phi 0).
- ``roll_off``: the drop run's aerodynamics released from 16 deg, beyond the barrier: it
  rolls into the 25 deg well and stays there. Targets: damping and stiffness in that well.
- no regression, not in the pass count: ``wing rock`` (``ftr_wingrock_a4p85``, 45 s,
  medians along the path) and ``free decay`` (the stable run released from 20 deg at a
  tenth of the turbulence).

Local targets are the models' derivatives at the angle (p = 0): ``K = -dCl/dphi`` and
``D = dCl/dp_hat`` along the rig path (the truth from the simulator's model,
:func:`rollpipe.sim.truth.path_totals`; the estimates from the identified model tabulated
on the rig, the correction added).

The bound. The correction's Cramer-Rao bound where the shape of the moment is known: the
same filter-error fit with the *true* model tabulated in place of least squares' (the
"oracle" fit, same record, same bearing), whose Fisher information gives SE(dK) and
SE(dD): the bound on K and D at any angle. Per cell the bound is the RMS of the oracle's
SEs over the seeds. The oracle's own estimates are shown too: where it passes and the
least-squares table does not, the table's shape is what fails.

Decided before any result on these seeds (session 9; seeds 100-115, simulator seeds
30000 + seed; 16 per cell. Seeds 0-7 were looked at while the cells were built: the wing
drop's turbulence from their event counts, and one smoke run of seed 0 in three cells). Per grid cell (release x 3, drop, drops, roll_off), for the
correction (status ok) and for ``auto`` (ml where the correction exceeds 2 SE, else least
squares): fitted on >= 80 % of the runs; |median(D/D_true) - 1| <= 0.10 and RMS(D
error) <= 1.3 x the bound; the same for K. Pooled over the grid cells: 95 % interval
coverage of D and K in 88-98 %; the sign of D right on >= 99 % of the fitted runs and
on every run whose interval excludes 0. No-regression cells: auto's RMS error in K and
in D at most 1.1 x least squares' (the 10 % for seed noise between two estimators on the
same runs). Least squares on the same runs is shown (on the driven cells it must fail).

Expected before the run, from the smoke runs (seed 0): the barrier stiffness fails. The
correction moves K by one constant; least squares' table (three alpha nodes on this run)
reads the barrier as a chord of the double well, and one drop spends ~0.06 s within
1.5 deg of it: the correction gave -0.0073 against -0.0113 (least squares -0.0082, the
oracle -0.0107), while the oracle's shift-only bound, 0.00027, assumes the shape known.
A local correction (hat functions in phi; tried, not kept) gave honest, wide SEs where
the run has few samples, but still missed the barrier (+0.028 +- 0.015).

Session 10 (decided and committed before any result on seeds 116-131; ``--first-seed
116``): each row also carries the **local correction** (:mod:`rollpipe.models.local_correction`:
knots at least squares' equilibria within the data and at its ends; a Hermite moment with
a stiffness ``dK_j`` and a damping ``dD_j`` per knot) fitted on least squares' table, and
the same knots on the true table (the local oracle). Its bound is the local oracle's SE:
the Cramer-Rao bound where the shape near each equilibrium is free, which is the problem
a test team has (the uniform oracle's bound assumes the shape known). The local
correction is scored by the same criteria against that bound (``passes_local``). Seen on
development seed 0 before this was decided: roll-off, local K 1.00 and D 1.13 of the truth
(+-1 SE) against uniform 0.94 (11 SE off) and 0.92, the local oracle 1.00, 1.13; wing
drops, barrier K -0.0024 +- 0.0012 (truth -0.0013) and in-well D -0.0757 +- 0.019 (truth
-0.0592) against the local oracle's -0.0024 and -0.0745. Where the bound is large against
the target (the barrier's K: bound ~0.9 of |K|) the median-ratio criterion is out of reach
on 16 seeds for any estimator (the median's sampling error ~1.25 x 0.9 / 4 = 0.28); the
table shows bound/truth beside it, and only RMS/CRB and coverage speak there.

Session 12 (decided and committed before any result on seeds 132-147; docs/IDENTIFICATION.md
"Session 12"): the wing drop at turbulence 7e-4 and the free decay at 1e-4 (as first built,
stuck more than half the time on 13 of 16 and on 16 of 16 runs of seeds 116-131, so they
tested nothing); auto by the stage's joint Wald test (p < ``auto_alpha``) for both
corrections, and the default (auto with the local correction) in ``loc_auto``,
``loc_K_auto``, ``loc_D_auto``: the no-regression cells read it. Criteria unchanged.

Session 13 (decided and committed before any result on seeds 164-179; docs/IDENTIFICATION.md
"Session 13"): the local correction's knots are filled so that no gap exceeds 8 deg, and
least squares' table has its shape in phi (p = 0) projected onto the knots' Hermite space
before the fit; the local oracle is the same knots on the true table itself. Criteria
unchanged and read as written; each row also carries the local fits' times
(``loc_seconds``, ``loc_oracle_seconds``).

Session 13, second grid (decided and committed before any result on seeds 180-195): the
whole table projected onto the correction's form before the fit (the moment's Hermite in
phi and a damping linear in the rate, its slope piecewise linear in phi:
:func:`rollpipe.stages._fuzzy_ml.project_table`), as the stage now does. The rest as on
164-179.

Session 14 (decided and committed before any result on seeds 196-211; docs/IDENTIFICATION.md
"Session 14"): auto's determinism gate (:mod:`rollpipe.models.determinism`: least squares
where the roll angle's envelope is steadier than 99 % of Gaussian surrogates and its cv is
at most 0.25), in the default columns and the uniform ``auto``; session 13's ungated
default in ``loc_K_wald``, ``loc_D_wald``; the wing drops cell on 4 x the seeds (64: its
D bound is 0.37 of the target, the median's sampling error on 16 seeds ~0.12). Criteria
unchanged and read as written.

Usage::

    python tools/validate_fuzzy_ml.py [--seeds 16] [--first-seed 196] [--jobs 2]
"""

from __future__ import annotations

import argparse
import copy
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import yaml  # noqa: E402

from rollpipe.models import local_correction  # noqa: E402
from rollpipe.models.fuzzy_filter import FuzzyFilterML, _interp, gradient_tables  # noqa: E402
from rollpipe.models.linear_ml import RigConstants  # noqa: E402
from rollpipe.models.replay import TabulatedAero  # noqa: E402
from rollpipe.sim import parse_spec, simulate_run  # noqa: E402
from rollpipe.sim.aero import model_from_spec  # noqa: E402
from rollpipe.sim.truth import path_totals  # noqa: E402
from rollpipe.stages import filter as filter_stage  # noqa: E402
from rollpipe.stages import friction, fuzzy_fit, ingest  # noqa: E402
from rollpipe.stages._fuzzy_ml import (  # noqa: E402
    bearing_rates,
    local_start,
    ml_correction,
    significant,
)
from rollpipe.stages._stationary_ml import despike  # noqa: E402
from rollpipe.stages.handoffs import BearingTorque  # noqa: E402
from tools import _grid  # noqa: E402

SAMPLE_RUNS = ROOT / "configs" / "synth" / "sample_runs.yaml"
#: auto's test size: fuzzy_fit's default ``auto_alpha``
AUTO_ALPHA = fuzzy_fit.FuzzyFitConfig().auto_alpha


@dataclass(frozen=True)
class Cell:
    name: str
    kind: str  #: release | drop | drops | roll_off | wing_rock | decay
    base: str  #: the sample run whose specification is the cell's start
    over: dict = field(default_factory=dict, hash=False)  #: spec keys replaced
    grid: bool = True  #: in the pass count (False: the no-regression table)
    seeds_factor: int = 1  #: this many times the grid's seeds (session 14: wing drops 4)


def _cells() -> list[Cell]:
    stable = "ftr_stable_a6"
    drop = "ftr_wingdrop_a7p85"
    return [
        Cell("release, D -0.25", "release", stable),
        Cell("release, D -0.5", "release", stable, {"aero": {"cl_p": -0.5}}),
        Cell("release, 20 s", "release", stable, {"duration_s": 20.0}),
        # session 12: 7e-4 (was 4.5e-4, stuck > 50 % on 13 of 16 runs of seeds 116-131)
        Cell("wing drop", "drop", drop, {"effects": {"turbulence": {"rms_cl": 7e-4}}}),
        # session 14: 64 seeds (the median's sampling error at 16 was ~0.12 of the target)
        Cell("wing drops", "drops", "ftr_wingdrops_a9p57", seeds_factor=4),
        Cell("roll-off", "roll_off", drop, {"initial": {"phi_deg": 16.0}, "duration_s": 45.0}),
        Cell("wing rock", "wing_rock", "ftr_wingrock_a4p85", grid=False),
        Cell(
            "free decay",
            "decay",
            stable,
            # session 12: 1e-4 (was 3e-5, stuck 98 % on every run of seeds 116-131)
            {"initial": {"phi_deg": 20.0}, "effects": {"turbulence": {"rms_cl": 1e-4}}},
            grid=False,
        ),
    ]


CELLS = _cells()


def spec_of(cell: Cell, seed: int) -> dict:
    """The run specification of one grid run: the sample runs' defaults, the base run,
    the cell's replacements (merged one level into dicts), the grid's seed."""
    data = yaml.safe_load(SAMPLE_RUNS.read_text())
    (raw,) = [r for r in data["runs"] if r["run_id"] == cell.base]
    run = copy.deepcopy(raw)
    for key, value in cell.over.items():
        if isinstance(value, dict):
            run[key] = {**run.get(key, {}), **value}
        else:
            run[key] = value
    run.update(run_id=f"grid_{cell.kind}_{seed}", seed=30_000 + seed)
    return {**{k: v for k, v in data.items() if k != "runs"}, "runs": [run]}


def simulate(cell: Cell, seed: int):
    """(frame after filter, meta, upstream hand-offs, truth, run spec) of one grid run."""
    from tests.stages._chain_runs import after

    (run,) = parse_spec(spec_of(cell, seed), "validate_fuzzy_ml")
    frame, meta, truth = simulate_run(run)
    ing = ingest.run(frame, meta, ingest.IngestConfig())
    fr = friction.run(ing.frame, meta, friction.FrictionConfig(), after(ingest=ing))
    fi = filter_stage.run(
        fr.frame, meta, filter_stage.FilterConfig(), after(ingest=ing, friction=fr)
    )
    return fi.frame, meta, after(ingest=ing, friction=fr, filter=fi), truth, run


def true_table(run, frame, meta) -> TabulatedAero:
    """The simulator's model on the rig, tabulated over the record as fuzzy_fit's is."""
    model = model_from_spec(run.aero, run.geometry.span_m, run.flow.velocity_mps, run.rig.theta_deg)
    if model.n_states:
        raise ValueError(f"{run.run_id}: the true model has internal states (no table)")

    def predict(cols):
        # TabulatedAero hands the rig states by name; the simulator's model takes them
        # positionally
        cl, _ = model(
            cols["phi_rad"].to_numpy(),
            cols["p_rad_s"].to_numpy(),
            cols["alpha_rad"].to_numpy(),
            cols["beta_rad"].to_numpy(),
            cols["alphadot_rad_s"].to_numpy(),
            cols["betadot_rad_s"].to_numpy(),
            0.0,
            (),
        )
        return np.asarray(cl, dtype=float) * np.ones(len(cols))

    names = ["phi_rad", "p_rad_s", "alpha_rad", "beta_rad", "alphadot_rad_s", "betadot_rad_s"]
    return TabulatedAero.from_model(predict, names, frame, dict(meta))


def derivatives(aero: TabulatedAero, phi_rad, p_rad_s, beta: float) -> tuple:
    """(K, D) of a table at the points ``(phi, p)`` (bilinear in its gradients)."""
    d_phi, d_p = gradient_tables(aero)
    pts = np.column_stack([phi_rad, p_rad_s])
    return -_interp(aero, d_phi, pts), _interp(aero, d_p, pts) / beta


def targets(cell: Cell, run, truth, frame) -> dict:
    """Where the cell's K and D are read (``angles``: None = medians along the path) and
    their true values."""
    if cell.kind in ("release", "wing_rock", "decay"):
        tt = truth["totals"]
        return {
            "K_at": None,
            "D_at": None,
            "K_true": float(tt["stiffness_k_median"]),
            "D_true": float(tt["damping_total_median"]),
        }
    eq = truth["equilibria"]
    wells = np.radians([e["phi_deg"] for e in eq if e["stable"]])
    bars = np.radians([e["phi_deg"] for e in eq if not e["stable"]])
    phi = frame["phi_rad"].to_numpy(dtype=float)
    nearest = np.argmin(np.abs(phi[:, None] - wells[None, :]), axis=1)
    well = float(wells[np.bincount(nearest, minlength=wells.size).argmax()])
    if cell.kind == "roll_off":
        k_at = well
    else:
        k_at = float(bars[np.argmin(np.abs(bars - well))])
    crossed = cell.kind == "roll_off" or truth["n_events"] > 0
    model = model_from_spec(run.aero, run.geometry.span_m, run.flow.velocity_mps, run.rig.theta_deg)
    b2v = run.geometry.span_m / (2 * run.flow.velocity_mps)
    theta = math.radians(run.rig.theta_deg)
    at = np.array([k_at, well])
    tot = path_totals(model, theta, b2v, at, np.zeros(2), np.zeros((2, 0)))
    return {
        "K_at": k_at,
        "D_at": well,
        # a barrier the run never crossed is not in its data: not scored
        "K_true": -float(tot["dcl_dphi_total"][0]) if crossed else math.nan,
        "D_true": float(tot["damping_total"][1]),
    }


def read(aero: TabulatedAero, tg: dict, frame, rig: RigConstants, dK=0.0, dD=0.0) -> tuple:
    """(K, D) of a table plus a correction at the cell's targets."""
    if tg["K_at"] is None:
        phi = frame["phi_rad"].to_numpy(dtype=float)
        k, d = derivatives(aero, phi, frame["p_rad_s"].to_numpy(dtype=float), rig.beta)
        return float(np.median(k)) + dK, float(np.median(d)) + dD
    k, d = derivatives(aero, [tg["K_at"], tg["D_at"]], [0.0, 0.0], rig.beta)
    return float(k[0]) + dK, float(d[1]) + dD


def one(task: tuple[Cell, int]) -> dict:
    cell, seed = task
    frame, meta, up, truth, run = simulate(cell, seed)
    bearing = up.get(BearingTorque)
    rig = RigConstants.from_meta(dict(meta))
    tg = targets(cell, run, truth, frame)
    t0 = time.perf_counter()
    model = fuzzy_fit.run(frame, meta, fuzzy_fit.FuzzyFitConfig(estimator="lstsq"), up)
    model = model.models["model"]
    t_ls = time.perf_counter() - t0
    names = list(model.feature_names_)
    ls_table = TabulatedAero.from_model(lambda f: model.predict(f[names]), names, frame, dict(meta))
    k_ls, d_ls = read(ls_table, tg, frame, rig)
    t0 = time.perf_counter()
    _, s = ml_correction(model, frame, meta, bearing, 0.5, 1e-3)
    t_ml = time.perf_counter() - t0
    row = {
        "cell": cell.name,
        "seed": seed,
        **{k: tg[k] for k in ("K_true", "D_true", "K_at", "D_at")},
        "K_ls": k_ls,
        "D_ls": d_ls,
        "status": s.get("fuzzy_ml_status"),
        "stick": bearing.stick_fraction if bearing else math.nan,
        "seconds_ls": t_ls,
        "seconds_ml": t_ml,
        "n": len(frame),
        "n_events": int(truth["n_events"]),
    }
    if "fuzzy_ml_dK" in s:
        k_ml, d_ml = read(ls_table, tg, frame, rig, s["fuzzy_ml_dK"], s["fuzzy_ml_dD"])
        row.update(
            K=k_ml,
            D=d_ml,
            K_se=s["fuzzy_ml_dK_se"],
            D_se=s["fuzzy_ml_dD_se"],
            order=s["fuzzy_ml_forcing_order"],
            fit_p=s["fuzzy_ml_fit_p"],
            spikes=s["fuzzy_ml_spikes"],
        )
    ok = row["status"] == "ok"
    row["wald_p"] = s.get("fuzzy_ml_wald_p", math.nan)
    # session 14: auto's determinism gate, as the stage computes it
    motion = fuzzy_fit.motion_test(frame, fuzzy_fit.FuzzyFitConfig())
    row.update(env_cv=motion.cv, env_p=motion.p, env_f0_hz=motion.f0_hz)
    row["deterministic"] = motion.deterministic
    use_ml = fuzzy_fit.auto_takes_ml(ok, motion, s, AUTO_ALPHA)
    row["auto"] = "ml" if use_ml else "lstsq"
    row["K_auto"] = row["K"] if use_ml else k_ls
    row["D_auto"] = row["D"] if use_ml else d_ls
    row.update(_oracle(run, frame, meta, bearing, rig, tg))
    row.update(_local(run, frame, meta, bearing, rig, tg, ls_table, row.get("stick")))
    # the default (session 12): auto with the local correction, by the stage's test
    loc_test = {"fuzzy_ml_wald_p": row.get("loc_wald_p", math.nan)}
    loc_ok = row.get("loc_status") == "ok"
    # the session-13 default (no gate), for the record
    use_wald = loc_ok and significant(loc_test, AUTO_ALPHA)
    row["loc_K_wald"] = row["loc_K"] if use_wald else k_ls
    row["loc_D_wald"] = row["loc_D"] if use_wald else d_ls
    use_loc = fuzzy_fit.auto_takes_ml(loc_ok, motion, loc_test, AUTO_ALPHA)
    row["loc_auto"] = "ml" if use_loc else "lstsq"
    row["loc_K_auto"] = row["loc_K"] if use_loc else k_ls
    row["loc_D_auto"] = row["loc_D"] if use_loc else d_ls
    return row


def read_local(table: TabulatedAero, tg: dict, frame, rig: RigConstants, fit) -> tuple:
    """(K, K_se, D, D_se) of a table plus a fitted local correction at the cell's targets
    (medians along the path: the correction at every point, its SE at the median angle)."""
    if tg["K_at"] is None:
        phi = frame["phi_rad"].to_numpy(dtype=float)
        p = frame["p_rad_s"].to_numpy(dtype=float)
        k, d = derivatives(table, phi, p, rig.beta)
        _, Bd, L, _ = local_correction.basis(fit.knots_, phi)
        c, dk, dd = local_correction.unpack(fit.theta_, len(fit.knots_))
        k = k - Bd @ np.concatenate([c, -dk])
        d = d + L @ dd
        _, kse, _, dse = fit.correction_at(float(np.median(phi)))
        return float(np.median(k)), kse, float(np.median(d)), dse
    dk, kse, _, _ = fit.correction_at(tg["K_at"])
    _, _, dd, dse = fit.correction_at(tg["D_at"])
    k, d = read(table, tg, frame, rig, dk, dd)
    return k, kse, d, dse


def _local(run, frame, meta, bearing, rig, tg, ls_table, stick) -> dict:
    """The local correction on least squares' table, and on the true table with the same
    knots (its SEs: the bound where the shape near each equilibrium is free)."""
    if stick is not None and math.isfinite(stick) and stick > 0.5:
        return {"loc_status": "not_identifiable: stuck"}
    fc, cv = bearing_rates(frame, meta, bearing)
    col = {c: frame[c].to_numpy(dtype=float) for c in ("time_s", "phi_rad", "p_rad_s")}
    y = despike(frame["cl_balance"].to_numpy(dtype=float))
    # the knots and the projected table as the stage makes them
    knots, _, projected = local_start(ls_table, col["phi_rad"], col["p_rad_s"], rig.beta)
    out: dict = {"knots_deg": [round(math.degrees(x), 2) for x in knots]}
    args = (col["time_s"], col["phi_rad"], y, col["p_rad_s"])
    # the oracle: the same knots on the true table itself (its shape is the truth)
    for name, table in (("loc", projected), ("loc_oracle", None)):
        if table is None:
            try:
                table = true_table(run, frame, meta)
            except ValueError:
                continue
        t0 = time.perf_counter()
        try:
            fit = FuzzyFilterML().fit(*args, table, rig, fc, cv, knots=knots)
        except (ValueError, np.linalg.LinAlgError, FloatingPointError) as exc:
            out[f"{name}_status"] = f"not computed: {exc}"
            continue
        out[f"{name}_seconds"] = time.perf_counter() - t0
        k, kse, d, dse = read_local(table, tg, frame, rig, fit)
        ok = fit.converged_ and fit.whiteness_p_ >= 1e-3
        out.update(
            {
                f"{name}_K": k,
                f"{name}_K_se": kse,
                f"{name}_D": d,
                f"{name}_D_se": dse,
                f"{name}_nll": fit.nll_,
                f"{name}_p": fit.whiteness_p_,
                f"{name}_wald_p": fit.no_correction_test()[2],
                f"{name}_status": "ok" if ok else "misfit or not converged",
            }
        )
    return out


def _oracle(run, frame, meta, bearing, rig, tg) -> dict:
    """The same filter-error fit with the true model's table: the bound (module doc)."""
    try:
        table = true_table(run, frame, meta)
    except ValueError:
        return {"K_crb": math.nan, "D_crb": math.nan}
    fc, cv = bearing_rates(frame, meta, bearing)
    col = {c: frame[c].to_numpy(dtype=float) for c in ("time_s", "phi_rad", "p_rad_s")}
    fit = FuzzyFilterML().fit(
        col["time_s"],
        col["phi_rad"],
        despike(frame["cl_balance"].to_numpy(dtype=float)),
        col["p_rad_s"],
        table,
        rig,
        fc,
        cv,
    )
    k, d = read(table, tg, frame, rig, fit.dK_, fit.dD_)
    return {
        "K_crb": fit.dK_se_,
        "D_crb": fit.dD_se_,
        "K_oracle": k,
        "D_oracle": d,
        "oracle_p": fit.whiteness_p_,
        # the true table: no correction is the truth, so this p is the Wald test's size
        "oracle_wald_p": fit.no_correction_test()[2],
    }


#: the files whose code makes a row (journal rows are reused only under the same code)
SOURCES = (
    "rollpipe/models/fuzzy_filter.py",
    "rollpipe/models/determinism.py",
    "rollpipe/models/local_correction.py",
    "rollpipe/models/_coulomb_kernel.py",
    "rollpipe/models/coulomb_filter.py",
    "rollpipe/models/balance_line.py",
    "rollpipe/models/innovation_scoring.py",
    "rollpipe/models/fuzzy.py",
    "rollpipe/models/replay.py",
    "rollpipe/stages/_fuzzy_ml.py",
    "rollpipe/stages/fuzzy_fit.py",
    "rollpipe/stages/friction.py",
    "rollpipe/stages/filter.py",
    "rollpipe/stages/ingest.py",
    "rollpipe/sim/ftr.py",
    "rollpipe/sim/effects.py",
    "rollpipe/sim/truth.py",
    "tools/validate_fuzzy_ml.py",
)


def main(argv: list[str] | None = None) -> int:
    from tools import validate_fuzzy_report as report

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--first-seed", type=int, default=196)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cells", default="", help="comma-separated cell names (default: all)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "VALIDATION.md")
    args = ap.parse_args(argv)
    cells = [c for c in CELLS if not args.cells or c.name in args.cells.split(",")]
    journal = args.out.with_name("validation_fuzzy_runs.partial.jsonl")
    first = args.first_seed
    rows = _grid.run_grid(
        one,
        [(c, s) for c in cells for s in range(first, first + args.seeds * c.seeds_factor)],
        lambda task: (task[0].name, task[1]),
        _grid.source_hash(ROOT, SOURCES),
        args.jobs,
        journal,
    )
    cmd = (
        f"python tools/validate_fuzzy_ml.py --seeds {args.seeds} --first-seed "
        f"{args.first_seed} --jobs {args.jobs}"
    )
    print(report.write(rows, cells, args.out, cmd))
    journal.unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
