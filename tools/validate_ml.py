"""The recovery grid of the stationary-stretch maximum likelihood (issue 11): `make validate`.

Every run is simulated by rollpipe's own free-to-roll simulator (RK4 rig with Coulomb
stick-slip and static friction 1.2x, ``rollpipe.sim``; not the estimator's model: the
filter's bearing is the Gaussian expectation of ``sign p``, its balance line a continuous
oscillator where the simulator's is a digital AR(2)) with a linear aerodynamic model whose
totals are known (``cl_beta``, ``cl_p``; no ``cl_betadot``): ``K = -cl_beta sin(theta)``,
``D = cl_p``. The record starts at rest in the turbulence, the first 5 s are dropped, and
the classify stage's estimator (``_stationary_ml``: the friction stage's bearing replaced
by the simulator's true ``mu r``, viscous coefficient and stuck fraction) and least squares
of ``cl`` on ``(1, phi, p_hat)`` run on the same record.

Cells vary one factor at a time around a centre (theta 6 deg, D -0.25, 45 s, turbulence
3e-4, first-order forcing at 8 Hz, the sample bearing); the forcing outside a one-pole
model has two real poles (1.9 and 13 Hz). A resonant forcing is not identifiable from a
stationary record (it trades places with the roll mode: the motion holds only the
product of the two spectra), so its cells are shown apart, where ``not_identifiable`` is
the right answer. Per cell: the median of
``D / D_true``, RMS error, the Cramer-Rao bound at the truth (Whittle's Fisher
information of the linear model; with a bearing, of its self-consistent statistical
linearisation), 95 % interval coverage, the sign. Cells outside the issue's grid (the
bearing stuck more than 10 % of the time; a resonant forcing) are shown apart and not
pooled.

Seeds: 80 per cell (``make validate``; 40 until session 8). The RMS-over-bound criterion (<= 1.3) is itself
an estimate: over n seeds its relative standard error is about ``1 / sqrt(2 n)``, 0.16
at 20 seeds, so an efficient estimator (true ratio 1.0) fails a cell about 3 % of the
time and one of 13 cells about a third of the time. At 40 seeds (0.11) a cell at 1.0
fails with probability ~0.4 %, one at 1.1 with ~4 %. (Session 5's 20 seeds had both
D -0.05 cells at 1.44-1.50; 60 further seeds of the no-bearing one gave 1.05 and 1.01
per 30, i.e. seeds 0-19 are a tail draw shared by the cells through common seeds.)

Which seeds: 200-279 (``--seeds 80 --first-seed 200``) from session 10 on (below); 120-199
in session 9, decided in session 8 before any result on them. Seeds 0-39 were the grid of sessions 5-6, 40-79
that of session 7 and 80-119 that of session 8, and the estimator's later rules were
built looking at their failures (session 7, from 0-39: order 2 on every record, seeds 2,
5, ... of the two-real-pole cell; the finer profile ladder, D -0.5 seeds 14, 24, 29, 32,
36. Session 8, from 40-79: order 2 kept only within 2x order 1's K and a misfit withheld
at whiteness p < 0.001, 20 s seed 51; the profile's confidence set read as one interval
or two islands, D -0.5 seeds 40-54, with the scoring converged on the Newton decrement.
From 80-119: the profile's width used only where a ladder point is within the bound, the
pooled K coverage having come out at 98.4 %). A grid on the seeds an estimator was tuned
on flatters it; each switch was decided, and committed, before the estimator's results
on the new seeds were seen.

Session 10 (decided and committed before any result on seeds 200-279): ``--first-seed
200``. Changed since the grid on 120-199, each from a failure seen there: (1) the profile
ladder walked further where a side's last point is within the bound (EXTEND_SCALES); (2)
the vibration line's running median padded with edge values (seed 181 misfit in 9 cells:
the 15 Hz edge beat the 45 Hz line); (3) ``damping_ml_total`` the filter's own equivalent
linear damping (it was Whittle's start), which also sets the bearing's share in D's SE;
(4) a new ``not_identifiable``: K's standard error on the log scale above 0.30 (the 95 %
profile set spanning more than a factor ~3.2 in K). (4) is the answer to the D -0.5 cell's
failure: four of its fits sat at 3.8-4.5x K and 2x D, preferred by their own records (at
90 s one still by a likelihood ratio of 13), and without a bearing at D -0.7 the same seeds
do it too: a roll mode with zeta near 1 trades places with the forcing's pole, and a local
bound cannot describe any estimator there. The cell's Cramer-Rao bound on K is itself 27 %
of K, so a large share of its runs is expected to be withheld; the share withheld per cell
is reported beside the criteria, which are taken over the fitted runs as before. Not
changed: every criterion, the cells, 80 seeds, the misfit bound.

Why 80 seeds: the cells share the seeds (common random numbers, so that cells are
compared on the same turbulence), so one seed set shifts every cell's median together:
the same estimator gave the centre cell a median D/D_true of 1.015 on seeds 40-79 and
0.934 on 80-119, and seeds 0-39 ran high. At 40 seeds the median's own sampling error
(~1.25 sigma / sqrt(n)) is 0.034 in the centre cell and 0.067 in D -0.5 (sigma 0.33 of
the truth), against the criterion's 0.10: an unbiased estimator fails D -0.5 about one
time in seven. 80 seeds halve the variance of every cell's median and of the seed set's
shared shift.

Usage::

    python tools/validate_ml.py [--seeds 80] [--first-seed 200] [--jobs 2] [--out docs/VALIDATION.md]
"""

from __future__ import annotations

import argparse
import copy
import math
import re
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rollpipe.models.linear_ml import RigConstants, _forcing_psd, rig_response  # noqa: E402
from rollpipe.physics.kinematics import bearing_radial_load  # noqa: E402
from rollpipe.sim.ftr import simulate_ftr_run  # noqa: E402
from rollpipe.sim.presets import SAMPLE_EFFECTS, ftr_spec  # noqa: E402
from rollpipe.sim.spec import parse_spec  # noqa: E402
from rollpipe.stages._stationary_ml import stationary_ml  # noqa: E402
from rollpipe.stages.handoffs import BearingTorque  # noqa: E402
from tools import _grid  # noqa: E402

SAMPLE_MU, SAMPLE_VISC = 0.004, 0.02
BEARINGS = {"none": (0.0, 0.0), "sample": (SAMPLE_MU, SAMPLE_VISC), "2.5x": (0.01, SAMPLE_VISC)}


@dataclass(frozen=True)
class Cell:
    name: str
    theta_deg: float = 6.0
    damping: float = -0.25
    duration_s: float = 45.0
    turbulence: float = 3e-4
    shape: str = "first_order"
    forcing_hz: float = 8.0  #: the one-pole corner, or the two-pole natural frequency
    forcing_zeta: float = 0.5  #: of the two-pole shape
    bearing: str = "sample"

    @property
    def stiffness(self) -> float:
        return 0.12 * math.sin(math.radians(self.theta_deg))


CENTRE = Cell("centre")
CELLS = [
    CENTRE,
    replace(CENTRE, name="theta 3", theta_deg=3.0),
    replace(CENTRE, name="theta 10", theta_deg=10.0),
    replace(CENTRE, name="D -0.05", damping=-0.05),
    replace(CENTRE, name="D -0.5", damping=-0.5),
    replace(CENTRE, name="20 s", duration_s=20.0),
    replace(CENTRE, name="60 s", duration_s=60.0),
    replace(CENTRE, name="turb 1.5e-4", turbulence=1.5e-4),
    replace(CENTRE, name="turb 1.5e-3", turbulence=1.5e-3),
    # outside a one-pole model: two real poles (1.9 and 13 Hz), the roll mode at 2.3 Hz
    replace(
        CENTRE,
        name="forcing 2 real poles",
        shape="second_order",
        forcing_hz=5.0,
        forcing_zeta=1.5,
    ),
    replace(CENTRE, name="no bearing", bearing="none"),
    replace(CENTRE, name="2.5x Coulomb", bearing="2.5x"),
    replace(CENTRE, name="no bearing, D -0.05", bearing="none", damping=-0.05),
]
#: outside the issue's grid (the bearing stuck more than 10 % of the time; a resonant
#: forcing, not identifiable), shown apart
OUTSIDE = [
    replace(CENTRE, name="turb 1e-4 (stuck > 10 %)", turbulence=1e-4),
    # a resonant forcing trades places with the roll mode (the motion holds only the
    # product of the two spectra): not identifiable, whatever the estimator
    replace(CENTRE, name="resonant forcing 4 Hz, zeta 0.5", shape="second_order", forcing_hz=4.0),
    replace(
        CENTRE,
        name="resonant forcing 8 Hz, zeta 0.7",
        shape="second_order",
        forcing_hz=8.0,
        forcing_zeta=0.7,
    ),
]


def simulate(cell: Cell, seed: int):
    """(frame, meta, rig constants, bearing hand-off, noise levels) of one grid run."""
    mu, visc = BEARINGS[cell.bearing]
    eff = copy.deepcopy(SAMPLE_EFFECTS)
    eff.pop("spikes")
    eff["turbulence"] = {
        "rms_cl": cell.turbulence,
        "bandwidth_hz": cell.forcing_hz,
        "shape": cell.shape,
    }
    if cell.shape == "second_order":
        eff["turbulence"]["damping_ratio"] = cell.forcing_zeta
    spec = ftr_spec(
        f"grid_{seed}",
        aero={"model": "derivative", "cl_beta": [-0.12], "cl_p": cell.damping},
        effects=eff,
        seed=10_000 + seed,
        duration_s=cell.duration_s + 5.0,
        initial={"phi_deg": 0.0},
        rig={"theta_deg": cell.theta_deg, "bearing_mu": mu, "viscous_nms": visc},
    )
    run = parse_spec({"runs": [spec]}, "validate_ml")[0]
    frame, meta, truth = simulate_ftr_run(run)
    frame = frame[frame.time_s >= 5.0].reset_index(drop=True)
    phi = np.deg2rad(frame.phi_deg.to_numpy())
    r = spec["rig"]
    load = bearing_radial_load(
        frame.normal_force_n.to_numpy(),
        r["weight_n"],
        r["counterweight_n"],
        math.radians(cell.theta_deg),
        phi,
    )
    frame = frame.assign(phi_rad=phi, cl_balance=frame.cl, radial_load_n=load)
    stuck = float(truth["friction"]["stuck_fraction"])
    bearing = BearingTorque("truth", mu * r["bearing_radius_m"], None, None, visc, stuck)
    return frame, meta, bearing


def least_squares(frame, meta) -> tuple[float, float]:
    """(K, D) of cl on (1, phi, p_hat), p from a 0.1 s Savitzky-Golay derivative."""
    from scipy.signal import savgol_filter

    t = frame.time_s.to_numpy()
    dt = float(t[1] - t[0])
    phi = frame.phi_rad.to_numpy()
    p = savgol_filter(phi, int(round(0.1 / dt)) | 1, 2, deriv=1, delta=dt)
    beta = float(meta["span_m"]) / (2 * float(meta["velocity_mps"]))
    X = np.column_stack([np.ones_like(phi), phi, p * beta])
    coef = np.linalg.lstsq(X, frame.cl_balance.to_numpy(), rcond=None)[0]
    return -float(coef[1]), float(coef[2])


def cramer_rao(
    cell: Cell, meta, n: int, dt: float, coulomb_nm: float = 0.0, viscous_nms: float = 0.0
) -> tuple[float, float]:
    """Standard deviations of (K, D) from Whittle's Fisher information of the true model
    at the truth, over the estimator's default band.

    With a bearing the model is its statistical linearisation (Booton; Caughey 1963),
    made self-consistent: the rig's damping is ``D + D_c + D_v`` with the Coulomb share
    ``D_c = -(F/I) sqrt(2/pi) / (sigma_p alpha beta)`` at the rate spread ``sigma_p`` the
    model itself implies, and the viscous share ``-c / (qSb beta)``; so the bound knows
    that the split between aerodynamics and bearing is fixed only through the response's
    level. (Within 3-7 % of the nonlinear rig's linear damping, docs/IDENTIFICATION.md.)
    """
    rig = RigConstants.from_meta(meta)
    ixx = float(meta["ixx_kgm2"])
    qsb = rig.alpha * ixx
    d_visc = -viscous_nms / (qsb * rig.beta)
    sig = cell.turbulence
    if cell.shape == "first_order":
        a = 2 * math.pi * cell.forcing_hz
        order, forcing = 1, [math.log(a), math.log(2 * sig**2 * a / dt)]
    else:
        w0, z = 2 * math.pi * cell.forcing_hz, cell.forcing_zeta
        order, forcing = 2, [math.log(w0), math.log(z), math.log(4 * z * w0**3 * sig**2 / dt)]
    n1 = math.radians(0.03) ** 2 + math.radians(0.0055) ** 2 / 12
    theta = np.array([cell.stiffness, cell.damping, *forcing, math.log(n1), math.log(1e-4**2)])
    f = np.fft.rfftfreq(n, dt)
    band = (2.0 / (n * dt), min(0.25 / dt, 15.0))
    w = 2 * math.pi * f[(f >= band[0]) & (f <= band[1])]

    w_all = np.linspace(1e-3, math.pi / dt, 20000)

    def total_damping(th) -> float:
        K, D = th[0], th[1]
        if coulomb_nm <= 0:
            return D + d_visc
        S_all = _forcing_psd(order, th, w_all)
        tot = D + d_visc
        for _ in range(200):
            G = rig_response(K, tot, w_all, rig)
            f = (w_all * rig.alpha) ** 2 * np.abs(G) ** 2 * S_all
            var_p = dt / math.pi * float(np.sum(f) * (w_all[1] - w_all[0]))
            d_c = (
                -(coulomb_nm / ixx)
                * math.sqrt(2 / math.pi)
                / (math.sqrt(var_p) * rig.alpha * rig.beta)
            )
            new = D + d_visc + d_c
            if abs(new - tot) < 1e-10:
                break
            tot = 0.5 * (tot + new)
        return tot

    def sigma(th):
        K, D = th[0], total_damping(th)
        G = rig_response(K, D, w, rig)
        v = np.stack([rig.alpha * G, -(w * w) * G])
        S = _forcing_psd(order, th, w)
        out = S[:, None, None] * v.T[:, :, None] * v.T.conj()[:, None, :]
        out[:, 0, 0] += math.exp(th[-2])
        out[:, 1, 1] += math.exp(th[-1])
        return out

    base = sigma(theta)
    inv = np.linalg.inv(base)
    derivs = []
    for j in range(theta.size):
        h = 1e-5 * max(abs(theta[j]), 1.0)
        e = np.zeros(theta.size)
        e[j] = h
        derivs.append((sigma(theta + e) - sigma(theta - e)) / (2 * h))
    fisher = np.empty((theta.size, theta.size))
    for i in range(theta.size):
        for j in range(i, theta.size):
            tr = np.einsum("fab,fbc,fcd,fda->f", inv, derivs[i], inv, derivs[j]).real
            fisher[i, j] = fisher[j, i] = float(tr.sum())
    cov = np.linalg.inv(fisher)
    return math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])


def one(args: tuple[Cell, int]) -> dict:
    cell, seed = args
    frame, meta, bearing = simulate(cell, seed)
    t0 = time.perf_counter()
    ml = stationary_ml(frame, meta, float(frame.time_s.iloc[0]), bearing, 0.5, 10.0)
    seconds = time.perf_counter() - t0
    k_ls, d_ls = least_squares(frame, meta)
    dt = float(frame.time_s.iloc[1] - frame.time_s.iloc[0])
    return {
        "cell": cell.name,
        "seed": seed,
        "K_true": cell.stiffness,
        "D_true": cell.damping,
        "K": ml["stiffness_ml"],
        "K_se": ml["stiffness_ml_se"],
        "D": ml["damping_ml"],
        "D_se": ml["damping_ml_se"],
        "D_total": ml["damping_ml_total"],
        "status": ml["ml_status"],
        "order": ml["forcing_order"],
        "fit_p": ml["ml_fit_p"],
        "stuck": ml["ml_stuck_fraction"],
        "K_ls": k_ls,
        "D_ls": d_ls,
        "seconds": seconds,
        "n": len(frame),
        "dt": dt,
        "meta": {k: meta[k] for k in ("qbar_pa", "area_m2", "span_m", "velocity_mps", "ixx_kgm2")},
        "coulomb_nm": bearing.coulomb_torque_nm(float(np.median(frame.radial_load_n))),
        "viscous_nms": bearing.viscous_nms,
        "gap": ml["ml_binding_gap"],
    }


#: the files whose code makes a grid row (the estimator, its stage and the simulator)
SOURCES = (
    "rollpipe/models/coulomb_filter.py",
    "rollpipe/models/balance_line.py",
    "rollpipe/models/frequency_profile.py",
    "rollpipe/models/innovation_scoring.py",
    "rollpipe/models/_coulomb_kernel.py",
    "rollpipe/models/linear_ml.py",
    "rollpipe/stages/_stationary_ml.py",
    "rollpipe/sim/ftr.py",
    "rollpipe/sim/effects.py",
    "tools/validate_ml.py",
)


def source_hash() -> str:
    """A hash of :data:`SOURCES`: journal rows are reused only under the same code."""
    return _grid.source_hash(ROOT, SOURCES)


def run_grid(
    cells: list[Cell],
    seeds: int,
    jobs: int,
    progress: bool = True,
    first_seed: int = 0,
    journal: Path | None = None,
) -> list[dict]:
    """Every (cell, seed) run (:func:`tools._grid.run_grid`: journalled, resumable)."""
    tasks = [(c, s) for c in cells for s in range(first_seed, first_seed + seeds)]
    return _grid.run_grid(
        one, tasks, lambda t: (t[0].name, t[1]), source_hash(), jobs, journal, progress
    )


def cell_summary(rows: list[dict], cell: Cell) -> dict:
    r = [x for x in rows if x["cell"] == cell.name]
    ok = [x for x in r if x["status"] == "ok"]
    D = np.array([x["D"] for x in ok])
    Dse = np.array([x["D_se"] for x in ok])
    K = np.array([x["K"] for x in ok])
    Kse = np.array([x["K_se"] for x in ok])
    crb_k, crb_d = cramer_rao(
        cell,
        r[0]["meta"],
        r[0]["n"],
        r[0]["dt"],
        float(np.median([x["coulomb_nm"] for x in r])),
        r[0]["viscous_nms"],
    )
    rms_d = float(np.sqrt(np.mean((D - cell.damping) ** 2))) if ok else math.nan
    rms_k = float(np.sqrt(np.mean((K - cell.stiffness) ** 2))) if ok else math.nan
    return {
        "cell": cell,
        "n": len(r),
        "n_ok": len(ok),
        "med_d": float(np.median(D / cell.damping)) if ok else math.nan,
        "mean_d": float(np.mean(D / cell.damping)) if ok else math.nan,
        "rms_d": rms_d,
        "crb_d": crb_d,
        "cov_d": float(np.mean(np.abs(D - cell.damping) <= 1.96 * Dse)) if ok else math.nan,
        "med_k": float(np.median(K / cell.stiffness)) if ok else math.nan,
        "rms_k": rms_k,
        "crb_k": crb_k,
        "cov_k": float(np.mean(np.abs(K - cell.stiffness) <= 1.96 * Kse)) if ok else math.nan,
        "med_d_ls": float(np.median([x["D_ls"] / cell.damping for x in r])),
        "med_k_ls": float(np.median([x["K_ls"] / cell.stiffness for x in r])),
        "stuck": float(np.median([x["stuck"] for x in ok])) if ok else math.nan,
        "seconds": float(np.median([x["seconds"] for x in r])),
        "D": D,
    }


def passes(s: dict) -> tuple[bool, bool]:
    """(damping, stiffness) meet the issue's per-cell criteria."""
    d = abs(s["med_d"] - 1) <= 0.10 and s["rms_d"] <= 1.3 * s["crb_d"]
    k = abs(s["med_k"] - 1) <= 0.10 and s["rms_k"] <= 1.3 * s["crb_k"]
    return bool(d), bool(k)


def kept_sections(old: str) -> str:
    """The other tools' sections of docs/VALIDATION.md (the nonlinear grid's,
    tools/validate_fuzzy_report.py, and the loop suite's, tools/validate_loop_report.py),
    which part 1's report keeps below its own when it rewrites the file."""
    from tools import validate_fuzzy_report, validate_loop_report

    return "\n".join(
        old[old.index(m.BEGIN) : old.index(m.END) + len(m.END)] + "\n"
        for m in (validate_fuzzy_report, validate_loop_report)
        if m.BEGIN in old and m.END in old
    )


def write_report(
    rows: list[dict],
    cells: list[Cell],
    out: Path,
    figure: Path,
    cmd: str,
    outside: list[Cell] = (),
) -> str:
    """docs/VALIDATION.md, its figure and the per-run CSV; ``outside`` cells are shown
    below the grid and left out of the pooled numbers and the count of passing cells."""
    names = {c.name for c in cells}
    grid_rows = [x for x in rows if x["cell"] in names]
    sums = [cell_summary(rows, c) for c in cells]
    outside_sums = [cell_summary(rows, c) for c in outside]
    lines = [
        "# Validation: damping and stiffness on turbulence-driven runs (issue 11)",
        "",
        f"Written by `{cmd}` ({len(rows)} runs). The method and the grid are in",
        "`tools/validate_ml.py`'s docstring; the estimator in `rollpipe/models/coulomb_filter.py`",
        "(a bearing known) and `rollpipe/models/linear_ml.py` (none). Criteria per cell (issue 11): |median(D/D_true) - 1|",
        "<= 0.10 and RMS error <= 1.3 x the Cramer-Rao bound, the same for K; pooled 95 %",
        "coverage 88-98 %; the sign right on every run whose interval excludes 0.",
        "CRB: Whittle's bound of the true model at the truth (with a bearing, its",
        "self-consistent statistical linearisation: `cramer_rao`'s docstring).",
        "Not fitted: `ml_status` other than ok (not_identifiable or misfit, with the reason).",
        "",
        "| cell | runs (ok) | stuck | median D/D_true | mean D/D_true | RMS(D) | CRB(D) | RMS/CRB | cover D |"
        " median K/K_true | RMS(K)/CRB | cover K | LS median D/D_true | LS median K/K_true |"
        " D passes | K passes | s/fit |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in sums + outside_sums:
        dp, kp = passes(s)
        lines.append(
            f"| {s['cell'].name} | {s['n']} ({s['n_ok']}) | {s['stuck']:.3f} | {s['med_d']:.3f} |"
            f" {s['mean_d']:.3f} |"
            f" {s['rms_d']:.4f} | {s['crb_d']:.4f} | {s['rms_d'] / s['crb_d']:.2f} |"
            f" {s['cov_d']:.0%} | {s['med_k']:.3f} | {s['rms_k'] / s['crb_k']:.2f} |"
            f" {s['cov_k']:.0%} | {s['med_d_ls']:+.2f} | {s['med_k_ls']:.2f} |"
            f" {'yes' if dp else '**no**'} | {'yes' if kp else '**no**'} | {s['seconds']:.1f} |"
        )
        if outside_sums and s is sums[-1]:
            lines.append("| *outside the grid:* |" + " |" * 16)
    ok = [x for x in grid_rows if x["status"] == "ok"]
    cov = np.mean([abs(x["D"] - x["D_true"]) <= 1.96 * x["D_se"] for x in ok]) if ok else math.nan
    cov_k = np.mean([abs(x["K"] - x["K_true"]) <= 1.96 * x["K_se"] for x in ok]) if ok else math.nan
    excl = [x for x in ok if abs(x["D"]) > 1.96 * x["D_se"]]
    sign_excl = sum(x["D"] < 0 for x in excl)
    sign_all = sum(x["D"] < 0 for x in ok)
    ls_wrong = sum(x["D_ls"] >= 0 for x in grid_rows)
    n_pass = sum(all(passes(s)) for s in sums)
    why = _grid.not_fitted(grid_rows, lambda s: re.split(r" \(| K | within", s)[0])
    lines += [
        "",
        f"Pooled: 95 % coverage D {cov:.1%}, K {cov_k:.1%} over {len(ok)} fitted runs "
        f"({len(grid_rows) - len(ok)} not fitted: {why}); "
        f"sign of D right on {sign_excl}/{len(excl)} runs whose interval excludes 0 and on "
        f"{sign_all}/{len(ok)} of all; least squares' damping has the wrong sign (>= 0) on "
        f"{ls_wrong}/{len(grid_rows)}. Cells meeting both criteria: {n_pass}/{len(sums)}.",
        "Every run's numbers: `validation_ml_runs.csv` beside this file. What the table says:",
        "docs/IDENTIFICATION.md, 'The bearing in the filter'.",
        "",
        f"![D / D_true by cell]({figure.name})",
        "",
    ]
    text = "\n".join(lines) + "\n"
    kept = kept_sections(out.read_text() if out.exists() else "")
    tmp = out.with_suffix(".tmp")
    tmp.write_text(text.rstrip("\n") + "\n\n" + kept if kept else text)
    tmp.replace(out)
    import pandas as pd

    pd.DataFrame([{k: v for k, v in x.items() if k != "meta"} for x in rows]).sort_values(
        ["cell", "seed"]
    ).to_csv(out.with_name("validation_ml_runs.csv"), index=False)
    _figure(sums, figure)
    return text


def _figure(sums: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4.5))
    for i, s in enumerate(sums):
        ratio = s["D"] / s["cell"].damping
        ax.plot(
            np.full(ratio.size, i) + np.linspace(-0.15, 0.15, ratio.size),
            ratio,
            "o",
            ms=3,
            color="C0",
        )
        ax.plot([i - 0.3, i + 0.3], [s["med_d"]] * 2, color="C3", lw=2)
        ax.plot([i - 0.3, i + 0.3], [s["med_d_ls"]] * 2, color="0.5", lw=2, ls=":")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axhspan(0.9, 1.1, color="C2", alpha=0.15)
    ax.set_xticks(range(len(sums)), [s["cell"].name for s in sums], rotation=40, ha="right")
    ax.set_ylabel("D / D_true")
    ax.set_title(
        "Maximum likelihood (dots; triangles: off the scale; red: median) and least squares "
        "(dotted: median)",
        fontsize=9,
    )
    ax.set_ylim(-0.5, 2.5)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=80)
    ap.add_argument("--first-seed", type=int, default=200, help="seeds first-seed.. (docstring)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "VALIDATION.md")
    args = ap.parse_args(argv)
    journal = args.out.with_name("validation_ml_runs.partial.jsonl")
    rows = run_grid(
        CELLS + OUTSIDE, args.seeds, args.jobs, first_seed=args.first_seed, journal=journal
    )
    cmd = (
        f"python tools/validate_ml.py --seeds {args.seeds} --first-seed {args.first_seed} "
        f"--jobs {args.jobs}"
    )
    figure = args.out.with_name("validation_ml.png")
    print(write_report(rows, CELLS, args.out, figure, cmd, OUTSIDE))
    journal.unlink(missing_ok=True)  # the report holds every row now
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
