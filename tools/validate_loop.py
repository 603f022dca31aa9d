"""The discrepancy loop's decision suite (issue 13): `make validate-loop`.

Does the loop name a hidden rig effect right, with its parameter, on limit-cycle and on
turbulence-driven runs, and does it stay silent on clean runs? Every run is simulated by
rollpipe's simulator from the bundled sample runs' specification
(configs/synth/sample_runs.yaml) with the rig made ideal (no bearing friction, the stated
inertia, balance and encoder in step) and then one effect added, and goes through the
whole free-to-roll chain of configs/example.yaml (ingest to discrepancy, the defaults),
as a user runs it (:func:`rollpipe.api.analyze`).

Effects (issue 13's ranges, two strengths each), on two run types, ``wing rock``
(``ftr_wingrock_a4p85``: a limit cycle) and ``stable`` (``ftr_stable_a6``: released
from 10 deg, then turbulence-driven):

- ``bearing_friction``: Coulomb ``mu r`` 1e-4 and 6e-4 m (``bearing_mu`` 0.0025 and 0.015
  on the 0.04 m radius, no viscous term); parameter ``friction_coulomb_m``;
- ``inertia_error``: true / stated inertia 0.75 and 1.3 (the metadata's inertia
  ``1 / ratio`` times the truth); parameter ``ixx_ratio``;
- ``time_skew``: the balance 5 and 30 ms behind the encoder; parameter ``skew_s``.

Clean runs (the ideal rig, nothing hidden): wing rock, stable, the single wing drop
(``ftr_wingdrop_a7p85`` at turbulence 7e-4, as the fuzzy grid) and roll-off (its
aerodynamics released from 16 deg, 45 s).

Issue 13's criteria, per effect and run type (both strengths pooled): the cause named
right on >= 90 % and its parameter within 25 % of the truth (on the runs named right);
clean runs: a cause other than ``none`` on at most 5 %. A wrong name is the worst outcome
and is counted apart from ``none`` and the other labels.

Simulator seeds 40000 + seed. Usage::

    python tools/validate_loop.py [--seeds 5] [--first-seed 0] [--jobs 2]
"""

from __future__ import annotations

import argparse
import copy
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import yaml  # noqa: E402

from tools import _grid  # noqa: E402

SAMPLE_RUNS = ROOT / "configs" / "synth" / "sample_runs.yaml"
CONFIG = ROOT / "configs" / "example.yaml"
IDEAL = {"bearing_mu": 0.0, "viscous_nms": 0.0}
RADIUS_M = 0.04  # the sample rig's bearing radius
#: the loop's parameter of each effect, and how the truth's value is read
PARAMETER = {
    "bearing_friction": "friction_coulomb_m",
    "inertia_error": "ixx_ratio",
    "time_skew": "skew_s",
}


@dataclass(frozen=True)
class Case:
    run_type: str  #: wing rock | stable | wing drop | roll-off
    effect: str  #: bearing_friction | inertia_error | time_skew | none
    value: float = math.nan  #: the effect's parameter (PARAMETER's units)
    over: dict = field(default_factory=dict, hash=False, compare=False)

    @property
    def name(self) -> str:
        return self.run_type if self.effect == "none" else f"{self.run_type}, {self.effect}"


BASES = {
    "wing rock": ("ftr_wingrock_a4p85", {}),
    "stable": ("ftr_stable_a6", {}),
    "wing drop": ("ftr_wingdrop_a7p85", {"effects": {"turbulence": {"rms_cl": 7e-4}}}),
    "roll-off": ("ftr_wingdrop_a7p85", {"initial": {"phi_deg": 16.0}, "duration_s": 45.0}),
}


def _effect_over(effect: str, value: float) -> dict:
    if effect == "bearing_friction":
        return {"rig": {"bearing_mu": value / RADIUS_M}}
    if effect == "inertia_error":
        return {"effects": {"inertia_error": {"fraction": 1.0 / value - 1.0}}}
    if effect == "time_skew":
        return {"effects": {"time_skew": {"balance_delay_s": value}}}
    return {}


def cases() -> list[Case]:
    out = []
    for run_type in ("wing rock", "stable"):
        for effect, values in (
            ("bearing_friction", (1e-4, 6e-4)),
            ("inertia_error", (0.75, 1.3)),
            ("time_skew", (0.005, 0.030)),
        ):
            out += [Case(run_type, effect, v, _effect_over(effect, v)) for v in values]
    out += [Case(t, "none") for t in BASES]
    return out


def _merge(run: dict, over: dict) -> None:
    """``over`` into ``run``, dicts merged recursively (the sample spec's sections)."""
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(run.get(key), dict):
            run[key] = dict(run[key])
            _merge(run[key], value)
        else:
            run[key] = copy.deepcopy(value)


def spec_of(case: Case, seed: int) -> dict:
    """The run specification: the sample runs' defaults, the base run, the ideal rig,
    the run type's and the effect's replacements, the suite's seed."""
    data = yaml.safe_load(SAMPLE_RUNS.read_text())
    base, over = BASES[case.run_type]
    (raw,) = [r for r in data["runs"] if r["run_id"] == base]
    run = copy.deepcopy(raw)
    _merge(run, {"rig": dict(IDEAL)})
    _merge(run, copy.deepcopy(over))
    _merge(run, copy.deepcopy(case.over))
    kind = case.run_type.replace(" ", "").replace("-", "")
    run.update(run_id=f"loop_{kind}_{case.effect}_{seed}", seed=40_000 + seed)
    return {**{k: v for k, v in data.items() if k != "runs"}, "runs": [run]}


def one(task: tuple[Case, int]) -> dict:
    from rollpipe.api import analyze, load_config
    from rollpipe.sim import parse_spec, simulate_run

    case, seed = task
    (run,) = parse_spec(spec_of(case, seed), "validate_loop")
    frame, meta, truth = simulate_run(run)
    t0 = time.perf_counter()
    res = analyze(frame, meta, load_config(CONFIG))
    v = res.verdict
    fz = res.scalars.get("fuzzy_fit", {})
    disc = res.scalars.get("discrepancy", {})
    cands = disc.get("candidates") or []
    ident_t = disc.get("identity_t") or {}
    row = {
        "case": case.name,
        "run_type": case.run_type,
        "effect": case.effect,
        "truth_value": case.value,
        "seed": seed,
        "status": v.get("status"),
        "verdict": v.get("verdict"),
        "cause": v.get("cause"),
        "cause_parameter": v.get("cause_parameter"),
        "cause_value": v.get("cause_value"),
        "cause_stderr": v.get("cause_stderr"),
        "gain_pct": v.get("gain_pct"),
        "estimator": fz.get("fuzzy_estimator"),
        "candidates": ", ".join(
            f"{c['cause']} {c['gain_pct']:.2f}+-{c['gain_se_pct']:.2f}"
            + (f" ({c['gain_nats']:.0f} nats)" if "gain_nats" in c else "")
            for c in cands
        ),
        "loop_score": disc.get("loop_score"),
        "adequacy_p": (disc.get("loop_adequacy") or {}).get("p"),
        "identity_t": ", ".join(f"{k} {v:.1f}" for k, v in ident_t.items()),
        "relative_se": next((c.get("relative_se") for c in cands if "relative_se" in c), None),
        "seconds": time.perf_counter() - t0,
        "error": v.get("error"),
    }
    return row


def outcome(row: dict) -> str:
    """``right`` (the effect named), ``wrong`` (another cause named), ``none``, or the
    label given (``confounded``, ``not_identifiable``, ``unexplained``, an error)."""
    cause = row.get("cause")
    if row.get("status") != "ok" or cause is None or cause != cause:
        return "error"
    if cause == "none":
        return "none"
    if cause == row["effect"]:
        return "right"
    if cause in PARAMETER:
        return "wrong"
    return str(cause)


def within(row: dict, tol: float = 0.25) -> bool:
    v, t = row.get("cause_value"), row.get("truth_value")
    try:
        return outcome(row) == "right" and abs(float(v) / float(t) - 1.0) <= tol
    except (TypeError, ValueError, ZeroDivisionError):
        return False


SOURCES = ("tools/validate_loop.py",)


def main(argv: list[str] | None = None) -> int:
    from tools import validate_loop_report as report

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "VALIDATION.md")
    args = ap.parse_args(argv)
    journal = args.out.with_name("validation_loop_runs.partial.jsonl")
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    # every file of the package and the config make a row (the loop reads the whole chain)
    sources = [str(p.relative_to(ROOT)) for p in sorted((ROOT / "rollpipe").rglob("*.py"))]
    stamp = _grid.source_hash(ROOT, [*sources, "configs/example.yaml", *SOURCES])
    rows = _grid.run_grid(
        one,
        [(c, s) for c in cases() for s in seeds],
        lambda task: (task[0].name, task[0].value, task[1]),
        stamp,
        args.jobs,
        journal,
    )
    cmd = (
        f"python tools/validate_loop.py --seeds {args.seeds} --first-seed {args.first_seed}"
        f" --jobs {args.jobs}"
    )
    print(report.write(rows, args.out, cmd))
    journal.unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
