"""A fuzzy model plus an affine term: how a low-dimensional correction enters the model.

The filter-error fit of issue 12 (:mod:`rollpipe.models.fuzzy_filter`) corrects the
equation-error model by ``c0 + sum_k s_k x_k`` (a stiffness and a damping, and the trim
they move). A Takagi-Sugeno model's rule weights sum to one, so adding an affine term to
*every* rule's consequent adds it to the output exactly, everywhere: the corrected model
is again a :class:`~rollpipe.models.fuzzy.FuzzyModel`, and the derivatives, classify and
the discrepancy loop read it as they read any other.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping

import numpy as np

from rollpipe.models.fuzzy import FuzzyModel


def plus_affine(
    model: FuzzyModel, slopes: Mapping[str, float], intercept: float = 0.0
) -> FuzzyModel:
    """A copy of ``model`` whose output is ``model(x) + intercept + sum slopes[k] x_k``
    [output units; slopes per input unit]. Every named input must be an active input of
    the model (a dropped, constant input has no consequent to carry its slope)."""
    active = list(model.active_features_)
    out = copy.deepcopy(model)
    coef = np.array(out.coef_, dtype=float)
    shift = float(intercept)
    for name, slope in slopes.items():
        if name not in active:
            raise ValueError(
                f"plus_affine: input '{name}' is not an active input of the model "
                f"(active: {', '.join(active) or 'none'})"
            )
        k = active.index(name)
        shift += float(slope) * float(out.x_mean_[k])
        coef[:, 1 + k] += float(slope) * float(out.x_scale_[k]) / out.y_scale_
    coef[:, 0] += shift / out.y_scale_
    out.coef_ = coef
    out.cv_pred_ = None  # held-out predictions of the model before the correction
    return out
