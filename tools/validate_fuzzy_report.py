"""docs/VALIDATION.md's section of the nonlinear grid (tools/validate_fuzzy_ml.py).

The section sits between two markers, so part 1's report (tools/validate_ml.py, which
writes the file above it) and this one can be rewritten independently; its runs go to
``validation_fuzzy_runs.csv`` and its figure to ``validation_fuzzy.png`` beside it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from tools import _grid

BEGIN = "<!-- validate_fuzzy_ml: begin (written by tools/validate_fuzzy_ml.py) -->"
END = "<!-- validate_fuzzy_ml: end -->"
MIN_FITTED = 0.8
REGRESSION_RATIO = 1.1


def _ratio_median(x, truth) -> float:
    x, truth = np.asarray(x, float), np.asarray(truth, float)
    return float(np.median(x / truth)) if x.size else math.nan


def _rms(x, truth) -> float:
    x, truth = np.asarray(x, float), np.asarray(truth, float)
    return float(np.sqrt(np.mean((x - truth) ** 2))) if x.size else math.nan


def summary(rows: list[dict], cell) -> dict:
    r = [x for x in rows if x["cell"] == cell.name]
    ok = [x for x in r if x["status"] == "ok"]
    out = {"cell": cell, "n": len(r), "n_ok": len(ok)}

    def col(rs, k):
        return np.array([x[k] for x in rs], dtype=float)

    for q in ("K", "D"):
        # rows without a target (a barrier never crossed) are left out of that quantity
        r_all, ok_all = r, ok
        r = [x for x in r_all if math.isfinite(float(x[f"{q}_true"]))]
        ok = [x for x in ok_all if math.isfinite(float(x[f"{q}_true"]))]
        out[f"n_{q}"] = len(r)
        crb = col(r, f"{q}_crb")
        crb = crb[np.isfinite(crb)]
        out[f"crb_{q}"] = float(np.sqrt(np.mean(crb**2))) if crb.size else math.nan
        out[f"ml_med_{q}"] = _ratio_median(col(ok, q), col(ok, f"{q}_true"))
        out[f"ml_rms_{q}"] = _rms(col(ok, q), col(ok, f"{q}_true"))
        out[f"ml_cov_{q}"] = (
            float(np.mean(np.abs(col(ok, q) - col(ok, f"{q}_true")) <= 1.96 * col(ok, f"{q}_se")))
            if ok
            else math.nan
        )
        for est in ("auto", "ls", "oracle"):
            rs = [x for x in r if math.isfinite(float(x.get(f"{q}_{est}", math.nan)))]
            out[f"{est}_med_{q}"] = _ratio_median(col(rs, f"{q}_{est}"), col(rs, f"{q}_true"))
            out[f"{est}_rms_{q}"] = _rms(col(rs, f"{q}_{est}"), col(rs, f"{q}_true"))
        # the default (session 12): auto with the local correction (rows from then on)
        rs = [x for x in r if math.isfinite(float(x.get(f"loc_{q}_auto", math.nan)))]
        out[f"locauto_med_{q}"] = _ratio_median(col(rs, f"loc_{q}_auto"), col(rs, f"{q}_true"))
        out[f"locauto_rms_{q}"] = _rms(col(rs, f"loc_{q}_auto"), col(rs, f"{q}_true"))
        # session 13's default, without the determinism gate (rows from session 14 on)
        rs = [x for x in r if math.isfinite(float(x.get(f"loc_{q}_wald", math.nan)))]
        out[f"locwald_med_{q}"] = _ratio_median(col(rs, f"loc_{q}_wald"), col(rs, f"{q}_true"))
        out[f"locwald_rms_{q}"] = _rms(col(rs, f"loc_{q}_wald"), col(rs, f"{q}_true"))
        r, ok = r_all, ok_all
    out["n_ml_chosen"] = sum(x["auto"] == "ml" for x in r)
    out["n_loc_chosen"] = sum(x.get("loc_auto") == "ml" for x in r)
    out["n_locwald_chosen"] = sum(
        math.isfinite(float(x.get("loc_D_wald", math.nan))) and x["loc_D_wald"] != x["D_ls"]
        for x in r
    )
    out["n_det"] = sum(bool(x.get("deterministic", False)) for x in r)
    out["has_gate"] = any("deterministic" in x for x in r)
    out["D_ratio_ml"] = col(ok, "D") / col(ok, "D_true")
    out["D_ratio_ls"] = col(r, "D_ls") / col(r, "D_true")
    # the default since session 12: auto with the local correction, every run
    loc = [x for x in r if math.isfinite(float(x.get("loc_D_auto", math.nan)))]
    out["D_ratio_default"] = col(loc, "loc_D_auto") / col(loc, "D_true")
    return out


def _pooled(ok: list[dict], prefix: str) -> tuple[dict, int]:
    """Over fitted rows, the 95 % coverage of K and D (rows with a target) and the number
    with the sign of D right, for the estimates ``{prefix}K``, ``{prefix}D`` and their
    ``_se``."""
    cov = {}
    for q in ("K", "D"):
        hit = [
            abs(x[f"{prefix}{q}"] - x[f"{q}_true"]) <= 1.96 * x[f"{prefix}{q}_se"]
            for x in ok
            if math.isfinite(float(x[f"{q}_true"]))
        ]
        cov[q] = float(np.mean(hit)) if hit else math.nan
    sign = sum(np.sign(x[f"{prefix}D"]) == np.sign(x["D_true"]) for x in ok)
    return cov, int(sign)


def local_summary(rows: list[dict], cell) -> dict:
    """The local correction (``loc_*``) against the local oracle's bound (``loc_oracle_*``
    SEs: the shape near each equilibrium free)."""
    r = [x for x in rows if x["cell"] == cell.name]
    ok = [x for x in r if x.get("loc_status") == "ok"]
    out = {"cell": cell, "n": len(r), "n_ok": len(ok)}
    for q in ("K", "D"):
        rs = [x for x in ok if math.isfinite(float(x[f"{q}_true"]))]
        est = np.array([x[f"loc_{q}"] for x in rs], dtype=float)
        se = np.array([x[f"loc_{q}_se"] for x in rs], dtype=float)
        tru = np.array([x[f"{q}_true"] for x in rs], dtype=float)
        scored = [x for x in r if math.isfinite(float(x[f"{q}_true"]))]
        bound = np.array([x.get(f"loc_oracle_{q}_se", math.nan) for x in scored], dtype=float)
        rel = bound / np.abs(np.array([x[f"{q}_true"] for x in scored], dtype=float))
        keep = np.isfinite(bound)
        out[f"crb_{q}"] = float(np.sqrt(np.mean(bound[keep] ** 2))) if keep.any() else math.nan
        # the bound relative to the truth: above ~0.3 a median ratio within 10 % is out of
        # reach on 16 seeds whatever the estimator (its sampling error ~1.25 x this / 4)
        out[f"rel_{q}"] = float(np.median(rel[keep])) if keep.any() else math.nan
        out[f"med_{q}"] = _ratio_median(est, tru)
        out[f"rms_{q}"] = _rms(est, tru)
        out[f"cov_{q}"] = float(np.mean(np.abs(est - tru) <= 1.96 * se)) if rs else math.nan
        orc = [x for x in scored if math.isfinite(float(x.get(f"loc_oracle_{q}", math.nan)))]
        out[f"oracle_med_{q}"] = _ratio_median(
            [x[f"loc_oracle_{q}"] for x in orc], [x[f"{q}_true"] for x in orc]
        )
    return out


def passes_local(s: dict) -> bool:
    """The grid's criteria for the local correction, against the local bound."""
    if s["n"] == 0 or s["n_ok"] < MIN_FITTED * s["n"]:
        return False
    return all(
        abs(s[f"med_{q}"] - 1) <= 0.10 and s[f"rms_{q}"] <= 1.3 * s[f"crb_{q}"] for q in ("K", "D")
    )


def local_lines(rows: list[dict], cells) -> list[str]:
    """The local correction's table (empty where no row has one)."""
    sums = [local_summary(rows, c) for c in cells if c.grid]
    if not any(s["n_ok"] for s in sums):
        return []
    lines = [
        "",
        "Local correction (knots at least squares' equilibria within the data and at its",
        "ends, gaps filled to 8 deg, least squares' table first projected onto the",
        "correction's form: a Hermite moment, a damping linear in the rate, since session 13;",
        "`rollpipe/models/local_correction.py`) against the local oracle's bound (the same",
        "knots on the true table: the bound where the shape near each equilibrium is free).",
        "bound/truth: the bound relative to the target's size.",
        "",
        "| cell | runs (ok) | CRB(D) | bound/truth D | med D/Dt | RMS/CRB D | cover D | CRB(K) |"
        " bound/truth K | med K/Kt | RMS/CRB K | cover K | oracle med D/Dt | oracle med K/Kt |"
        " passes |",
        "|---|" + "---|" * 14,
    ]
    for s in sums:
        lines.append(
            f"| {s['cell'].name} | {s['n']} ({s['n_ok']}) | {s['crb_D']:.4f} | {s['rel_D']:.2f} |"
            f" {s['med_D']:.3f} | {s['rms_D'] / s['crb_D']:.2f} | {s['cov_D']:.0%} |"
            f" {s['crb_K']:.5f} | {s['rel_K']:.2f} | {s['med_K']:.3f} |"
            f" {s['rms_K'] / s['crb_K']:.2f} | {s['cov_K']:.0%} | {s['oracle_med_D']:.3f} |"
            f" {s['oracle_med_K']:.3f} | {'yes' if passes_local(s) else '**no**'} |"
        )
    names = {s["cell"].name for s in sums}
    ok = [x for x in rows if x["cell"] in names and x.get("loc_status") == "ok"]
    cov, sign = _pooled(ok, "loc_")
    lines += [
        "",
        f"Local, pooled over the grid cells: 95 % coverage D {cov['D']:.1%}, K {cov['K']:.1%}"
        f" over {len(ok)} fitted runs; the sign of D right on {sign}/{len(ok)}. Cells passing:"
        f" {sum(passes_local(s) for s in sums)}/{len(sums)}.",
    ]
    # auto's test on the true tables, where "no correction" is the truth: its size
    size = []
    for key, status in (("oracle_wald_p", None), ("loc_oracle_wald_p", "loc_oracle_status")):
        ps = [
            float(x[key])
            for x in rows
            if math.isfinite(float(x.get(key, math.nan)))
            and (status is None or x.get(status) == "ok")
        ]
        if ps:
            size.append(
                f"{'uniform' if status is None else 'local'} {sum(p < 0.01 for p in ps)}/"
                f"{len(ps)} below 0.01, {sum(p < 0.05 for p in ps)}/{len(ps)} below 0.05"
            )
    if size:
        lines += [
            "",
            "auto's Wald test on the true tables (no correction is the truth there, so the",
            f"rate below a level is the test's size at it; every cell): {'; '.join(size)}.",
        ]
    full = [summary(rows, c) for c in cells if c.grid]
    if any(s["n_loc_chosen"] for s in full):
        lines += [
            "",
            "The default (auto, local: the local correction where its Wald p < 0.01 and the",
            "motion is not deterministic, else least squares), every run:",
            "",
            "| cell | runs | took ml | med D/Dt | RMS(D) | med K/Kt | RMS(K) | LS RMS(D) |"
            " LS RMS(K) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for s in full:
            lines.append(
                f"| {s['cell'].name} | {s['n']} | {s['n_loc_chosen']} |"
                f" {s['locauto_med_D']:.3f} | {s['locauto_rms_D']:.4f} |"
                f" {s['locauto_med_K']:.3f} | {s['locauto_rms_K']:.5f} |"
                f" {s['ls_rms_D']:.4f} | {s['ls_rms_K']:.5f} |"
            )
    return lines


def passes(s: dict, est: str) -> bool:
    """A grid cell's criteria (tools/validate_fuzzy_ml.py's docstring) for ``ml``/``auto``."""
    if s["n"] == 0 or s["n_ok"] < MIN_FITTED * s["n"]:
        return False
    return all(
        abs(s[f"{est}_med_{q}"] - 1) <= 0.10 and s[f"{est}_rms_{q}"] <= 1.3 * s[f"crb_{q}"]
        for q in ("K", "D")
    )


def no_regression(s: dict, est: str = "auto") -> bool:
    """RMS error of ``est`` (``auto``: uniform; ``locauto``: the default, local) at most
    :data:`REGRESSION_RATIO` x least squares', in K and in D."""
    return all(s[f"{est}_rms_{q}"] <= REGRESSION_RATIO * s[f"ls_rms_{q}"] for q in ("K", "D"))


def section(rows: list[dict], cells, cmd: str, figure: str) -> str:
    sums = [summary(rows, c) for c in cells]
    grid = [s for s in sums if s["cell"].grid]
    reg = [s for s in sums if not s["cell"].grid]
    lines = [
        BEGIN,
        "",
        "## The nonlinear model by filter error on mixed runs (issue 12)",
        "",
        f"Written by `{cmd}` ({len(rows)} runs). The grid, the targets, the bound and the",
        "criteria (decided before the runs) are in `tools/validate_fuzzy_ml.py`'s docstring.",
        "ml: fuzzy_fit's least-squares model corrected by filter error (status ok only);",
        "auto: ml where the Wald test of its correction (at most a constant) has p < 0.01 and",
        "(since session 14) the motion is not deterministic, least squares elsewhere (until",
        "session 11: ml where dK or dD exceeded 2 SE); oracle: the",
        "same correction on the true model's table (its SEs are the bound, CRB).",
        "",
        "| cell | runs (ok) | auto took ml | CRB(D) | ml med D/Dt | ml RMS/CRB D | ml cover D |"
        " CRB(K) | ml med K/Kt | ml RMS/CRB K | ml cover K | auto med D/Dt | auto RMS/CRB D |"
        " auto med K/Kt | auto RMS/CRB K | LS med D/Dt | LS med K/Kt | oracle med D/Dt |"
        " ml passes | auto passes |",
        "|---|" + "---|" * 19,
    ]
    for s in grid:
        lines.append(
            f"| {s['cell'].name} | {s['n']} ({s['n_ok']}) | {s['n_ml_chosen']} |"
            f" {s['crb_D']:.4f} | {s['ml_med_D']:.3f} | {s['ml_rms_D'] / s['crb_D']:.2f} |"
            f" {s['ml_cov_D']:.0%} | {s['crb_K']:.5f} | {s['ml_med_K']:.3f} |"
            f" {s['ml_rms_K'] / s['crb_K']:.2f} | {s['ml_cov_K']:.0%} | {s['auto_med_D']:.3f} |"
            f" {s['auto_rms_D'] / s['crb_D']:.2f} | {s['auto_med_K']:.3f} |"
            f" {s['auto_rms_K'] / s['crb_K']:.2f} | {s['ls_med_D']:+.2f} | {s['ls_med_K']:.2f} |"
            f" {s['oracle_med_D']:.3f} | {'yes' if passes(s, 'ml') else '**no**'} |"
            f" {'yes' if passes(s, 'auto') else '**no**'} |"
        )
    names = {s["cell"].name for s in grid}
    ok = [x for x in rows if x["cell"] in names and x["status"] == "ok"]
    cov, sign = _pooled(ok, "")
    excl = [x for x in ok if abs(x["D"]) > 1.96 * x["D_se"]]
    sign_excl = sum(np.sign(x["D"]) == np.sign(x["D_true"]) for x in excl)
    all_rows = [x for x in rows if x["cell"] in names]
    ls_wrong = sum(np.sign(x["D_ls"]) != np.sign(x["D_true"]) for x in all_rows)
    why = _grid.not_fitted(all_rows, lambda s: s.split(":")[0])
    lines += [
        "",
        f"Pooled over the grid cells: 95 % coverage D {cov['D']:.1%}, K {cov['K']:.1%} over "
        f"{len(ok)} fitted runs (not fitted: {why}); the sign of D right on {sign}/{len(ok)} "
        f"fitted runs and on {sign_excl}/{len(excl)} whose interval excludes 0; least "
        f"squares' sign wrong on {ls_wrong}/{len(all_rows)}. Cells passing: ml "
        f"{sum(passes(s, 'ml') for s in grid)}/{len(grid)}, auto "
        f"{sum(passes(s, 'auto') for s in grid)}/{len(grid)}.",
        "",
        "No regression (limit cycle, free decay): RMS error of auto against least squares",
        f"(criterion: at most {REGRESSION_RATIO} x); default: auto with the local correction",
        "(fuzzy_fit's default since session 12), uniform: auto with the uniform one.",
        "",
        "| cell | runs | est. | took ml | RMS(D) LS | RMS(D) auto | RMS(K) LS | RMS(K) auto |"
        " med D/Dt LS | med D/Dt auto | holds |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in reg:
        for est, label, n in (
            ("locauto", "default", s["n_loc_chosen"]),
            ("locwald", "session 13's default (no gate)", s["n_locwald_chosen"]),
            ("auto", "uniform", s["n_ml_chosen"]),
        ):
            if not math.isfinite(s[f"{est}_rms_D"]):
                continue
            lines.append(
                f"| {s['cell'].name} | {s['n']} | {label} | {n} |"
                f" {s['ls_rms_D']:.4f} | {s[f'{est}_rms_D']:.4f} | {s['ls_rms_K']:.5f} |"
                f" {s[f'{est}_rms_K']:.5f} | {s['ls_med_D']:.3f} | {s[f'{est}_med_D']:.3f} |"
                f" {'yes' if no_regression(s, est) else '**no**'} |"
            )
    if any(s["has_gate"] for s in sums):
        counts = ", ".join(f"{s['cell'].name} {s['n_det']}/{s['n']}" for s in sums)
        lines += [
            "",
            "auto's determinism gate (session 14: the roll angle's envelope steadier than 99 %",
            "of Gaussian surrogates and its cv <= 0.25; `rollpipe/models/determinism.py`),",
            f"runs called deterministic, so least squares kept: {counts}.",
        ]
    lines += local_lines(rows, cells)
    lines += ["", f"![D / D_true by cell, nonlinear grid]({figure})", "", END]
    return "\n".join(lines) + "\n"


def write(rows: list[dict], cells, out: Path, cmd: str) -> str:
    """Replace (or append) the section in ``out``; the CSV and the figure beside it."""
    import pandas as pd

    figure = out.with_name("validation_fuzzy.png")
    text = section(rows, cells, cmd, figure.name)
    _grid.replace_section(out, BEGIN, END, text)
    pd.DataFrame(rows).sort_values(["cell", "seed"]).to_csv(
        out.with_name("validation_fuzzy_runs.csv"), index=False
    )
    _figure([summary(rows, c) for c in cells], figure)
    return text


def _figure(sums: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4.5))
    for i, s in enumerate(sums):
        parts = ((s["D_ratio_default"], -0.2, "C2"), (s["D_ratio_ml"], 0.0, "C0"))
        for ratio, dx, color in (*parts, (s["D_ratio_ls"], 0.2, "0.6")):
            shown = np.clip(ratio, -1.0, 3.0)
            ax.plot(i + dx + np.linspace(-0.07, 0.07, shown.size), shown, "o", ms=3, color=color)
            if color != "0.6" and shown.size:
                ax.plot([i + dx - 0.09, i + dx + 0.09], [np.median(ratio)] * 2, color="C3", lw=2)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axhline(0.0, color="k", lw=0.5, ls=":")
    ax.axhspan(0.9, 1.1, color="C2", alpha=0.15)
    ax.set_xticks(range(len(sums)), [s["cell"].name for s in sums], rotation=30, ha="right")
    ax.set_ylabel("D / D_true (clipped to [-1, 3])")
    ax.set_title(
        "The default (green: auto, local correction), the uniform correction (blue), least"
        " squares (grey), per run; red: medians",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
