"""fuzzy_fit stage: target choice, fixed structure, saved and reloaded model."""

from __future__ import annotations

import numpy as np
import pytest

from rollpipe.errors import ConfigError
from rollpipe.models.fuzzy import FuzzyModel
from rollpipe.stages import fuzzy_fit
from rollpipe.stages.handoffs import FittedFuzzy
from tests.stages._chain_runs import LOW_NOISE, WING_ROCK, simulate


@pytest.fixture(scope="module")
def run_frame():
    frame, meta, _ = simulate("ff", WING_ROCK, LOW_NOISE, 31, duration_s=20.0)
    return frame, meta


def test_fixed_structure_and_cl_corr_target(run_frame, tmp_path):
    frame, meta = run_frame
    cfg = fuzzy_fit.FuzzyFitConfig(target="cl_corr", nodes={"phi_rad": 3})
    res = fuzzy_fit.run(frame, meta, cfg, {})
    s = res.scalars
    assert s["fuzzy_target"] == "cl_corr" and s["fuzzy_structure"]["phi_rad"] == 3
    assert s["fit_r2"] > 0.95 and np.isfinite(s["fit_r2_heldout"])
    model = res.models["model"]
    model.save(tmp_path / "m.npz")
    again = FuzzyModel.load(tmp_path / "m.npz")
    np.testing.assert_allclose(again.predict(frame[model.feature_names_]), res.frame["cl_model"])
    rebuilt = FittedFuzzy.from_outputs(s, {}).model_for(res.frame)
    np.testing.assert_allclose(rebuilt.predict(frame[model.feature_names_]), res.frame["cl_model"])


def test_unknown_input_in_nodes_is_a_config_error(run_frame):
    frame, meta = run_frame
    with pytest.raises(ConfigError, match="nodes.phi"):
        fuzzy_fit.run(frame, meta, fuzzy_fit.FuzzyFitConfig(nodes={"phi": 3}), {})
