"""Fitted models as small scikit-learn style estimators (``fit`` -> self, state ending in ``_``)."""

from __future__ import annotations

from rollpipe.errors import NotFittedError
from rollpipe.models.blocks import block_kfold, block_labels, holdout_split, moving_block_bootstrap
from rollpipe.models.fuzzy import FuzzyModel

__all__ = [
    "FuzzyModel",
    "NotFittedError",
    "block_kfold",
    "block_labels",
    "holdout_split",
    "moving_block_bootstrap",
]
