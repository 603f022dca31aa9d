"""The loop's damping check: the identified model's damping against classify's.

A deterministic replay cannot arbitrate the damping of a turbulence-driven run; the
stationary record's likelihood can (docs/LOOP.md). Moved out of
:mod:`rollpipe.models.loop` in session 18 (that module had reached its 500 lines).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class DampingReference:
    """What classify measured of a stationary stable run's damping (damping_total [-]):
    the white-forcing resonance of the spectrum (the bearing's damping included, biased
    low) and the maximum likelihood's (the bearing excluded, with its SE; None where its
    status was not ok)."""

    spectral: float | None = None
    ml: float | None = None
    ml_se: float | None = None


def spectral_check(loop: Any, model: Any, ref: DampingReference | None) -> dict[str, Any]:
    """The model's damping against classify's (stationary stable runs).

    A deterministic replay cannot arbitrate the damping of a turbulence-driven run (it
    cannot reproduce the forcing and favours an under-damped model, docs/LOOP.md); the
    stationary record's likelihood can. The reference is the maximum likelihood's
    aerodynamic damping where classify fitted it (agreement: within 2 of its SEs), else
    the spectrum's resonance (the bearing's damping in it, white forcing assumed: the same
    sign and within a factor 2).

    Returns
    -------
    dict
        Empty without a reference; else ``model``, ``spectrum``, ``iv`` (damping_total [-]
        of the model, of the spectrum, of the IV refit), ``reference`` (``maximum
        likelihood`` or ``spectrum``), ``ml``, ``ml_se``, ``agree`` and the evidence
        ``text``.
    """
    ref = ref or DampingReference()
    ml_ok = ref.ml is not None and ref.ml_se is not None and math.isfinite(ref.ml)
    ml_ok = ml_ok and math.isfinite(ref.ml_se) and ref.ml_se > 0
    spec = ref.spectral
    if spec is None and not ml_ok:
        return {}
    mine = loop.damping_median(model)
    iv_d = loop.damping_median(loop.iv_model)
    if ml_ok:
        agree = abs(mine - ref.ml) <= 2.0 * ref.ml_se
        text = (
            f"likelihood check: model damping_total {mine:+.3f} "
            + ("agrees with" if agree else "disagrees with")
            + f" the stationary maximum likelihood's {ref.ml:+.3f} +- {ref.ml_se:.3f}"
            " (aerodynamic, the bearing excluded; within 2 SE)"
        )
    else:
        agree = mine < 0 and 0.5 < mine / spec < 2.0
        text = (
            f"spectral check: model damping_total {mine:+.3f} "
            + ("agrees with" if agree else "disagrees with")
            + f" the spectrum's {spec:+.3f} (which includes the bearing's damping)"
        )
    if not agree:
        text += (
            f" (equation-error turbulence bias; instrumental variables give {iv_d:+.3f}: "
            "fuzzy_fit estimator iv or ml)"
        )
    return {
        "model": mine,
        "spectrum": float(spec) if spec is not None else None,
        "iv": iv_d,
        "reference": "maximum likelihood" if ml_ok else "spectrum",
        "ml": float(ref.ml) if ml_ok else None,
        "ml_se": float(ref.ml_se) if ml_ok else None,
        "agree": bool(agree),
        "text": text,
    }
