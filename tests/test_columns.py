"""Named column sets of rollpipe.columns agree with the code that produces them."""

from __future__ import annotations

import numpy as np

from rollpipe.columns import COLUMNS, PAPER_INPUTS, RIG_STATE_COLUMNS, STATE_INPUTS
from rollpipe.models.replay import rig_inputs


def test_rig_state_columns_are_what_the_rig_state_fixes():
    phi, p = np.linspace(-0.5, 0.5, 5), np.linspace(-1.0, 1.0, 5)
    states = rig_inputs(phi, p, np.deg2rad(8.0), 0.5, 40.0)
    assert set(states) == set(RIG_STATE_COLUMNS)
    # the default model inputs are all rig states; the paper's add two that are not
    assert set(STATE_INPUTS) <= set(RIG_STATE_COLUMNS)
    assert set(PAPER_INPUTS) - set(RIG_STATE_COLUMNS) == {"k_local", "mach"}
    assert all(c in COLUMNS for c in (*PAPER_INPUTS, *RIG_STATE_COLUMNS))
