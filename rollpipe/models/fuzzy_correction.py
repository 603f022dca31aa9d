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
from rollpipe.models.local_correction import LocalCorrection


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


class LocallyCorrectedFuzzy(FuzzyModel):
    """A fuzzy model plus a local correction in ``(phi_rad, p_hat)``
    (:class:`rollpipe.models.local_correction.LocalCorrection`): ``predict`` and
    ``gradient`` include it, so derivatives, classify and the loop read it as any model.
    A correction that ``replaces`` (least squares' table projected onto its form, then
    corrected) is the whole model: the fuzzy model's own output and gradient are not
    used, the other inputs' partials are zero. Made by :func:`plus_local`, never fitted."""

    local_correction_: LocalCorrection

    def _carriers(self) -> tuple[int, int]:
        names = list(self.feature_names_)
        return names.index("phi_rad"), names.index("p_hat")

    def predict(self, X):
        arr = self._prepare(X, "predict")
        i, j = self._carriers()
        value = self.local_correction_.value(arr[:, i], arr[:, j])
        if self.local_correction_.replaces:
            return value
        return self._predict_active(arr[:, self.active_]) + value

    def gradient(self, X, method: str = "analytic", rel_step: float = 0.05):
        arr = self._prepare(X, "gradient")
        if self.local_correction_.replaces:
            out = np.zeros((arr.shape[0], len(self.feature_names_)))
        else:
            out = super().gradient(X, method, rel_step)
        i, j = self._carriers()
        g_phi, g_p = self.local_correction_.gradient(arr[:, i], arr[:, j])
        out[:, i] += g_phi
        out[:, j] += g_p
        return out


def plus_local(model: FuzzyModel, correction: LocalCorrection) -> LocallyCorrectedFuzzy:
    """A copy of ``model`` whose output adds ``correction(phi_rad, p_hat)``; both inputs
    must be model inputs."""
    names = list(model.feature_names_)
    missing = [k for k in ("phi_rad", "p_hat") if k not in names]
    if missing:
        raise ValueError(
            f"plus_local: input '{missing[0]}' is not an input of the model "
            f"(inputs: {', '.join(names)})"
        )
    out = copy.deepcopy(model)
    out.__class__ = LocallyCorrectedFuzzy
    out.local_correction_ = correction
    out.cv_pred_ = None
    return out
