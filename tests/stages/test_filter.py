"""Filter stage on simulated runs: injected spikes go, clean points stay."""

from __future__ import annotations

import numpy as np
import pytest

from rollpipe.errors import ConfigError
from rollpipe.stages import filter as filter_stage
from tests.stages._chain_runs import LOW_NOISE, SAMPLE_EFFECTS, WING_ROCK, simulate, spike_rows

SPIKY = dict(SAMPLE_EFFECTS, spikes={"rate_per_s": 0.5, "amplitude_cl": 0.004})


@pytest.fixture(scope="module")
def spiky_run():
    return simulate("spiky", WING_ROCK, SPIKY, 7)


@pytest.fixture(scope="module")
def clean_run():
    return simulate("clean", WING_ROCK, LOW_NOISE, 8)


@pytest.fixture(scope="module")
def spiky_result(spiky_run):
    frame, meta, _ = spiky_run
    return filter_stage.run(frame, meta, filter_stage.FilterConfig(), {})


def test_removes_at_least_90_percent_of_injected_spikes(spiky_run, spiky_result):
    frame, _, truth = spiky_run
    rows = spike_rows(frame, truth)
    assert rows.size >= 15
    removed = ~spiky_result.frame["kept"].to_numpy()
    assert removed[rows].mean() >= 0.9, removed[rows].mean()


def test_at_most_5_percent_removed_on_a_clean_low_noise_run(clean_run):
    frame, meta, truth = clean_run
    assert truth["spike_times_s"] == []
    res = filter_stage.run(frame, meta, filter_stage.FilterConfig(), {})
    assert res.scalars["filter_removed_fraction"] <= 0.05


def test_columns_pass_log_and_r2(spiky_result):
    out, s = spiky_result.frame, spiky_result.scalars
    kept, passes = out["kept"].to_numpy(), out["removed_in_pass"].to_numpy()
    assert out["kept"].dtype == bool
    assert np.array_equal(kept, passes == 0)
    log = s["filter_passes"]
    assert [p["pass"] for p in log] == list(range(1, len(log) + 1))
    assert all(a["threshold"] > b["threshold"] for a, b in zip(log, log[1:], strict=False))
    assert log[-1]["n_kept"] == s["n_kept"] == kept.sum()
    assert set(np.unique(passes)) <= set(range(len(log) + 1))
    assert s["filter_r2_kept"] >= s["filter_r2_initial"]
    assert 0 < s["filter_r2_heldout"] <= 1


def test_cap_on_removed_fraction_and_r2_target(spiky_run):
    frame, meta, _ = spiky_run
    cfg = filter_stage.FilterConfig(max_removed_fraction=0.002, nodes={"phi_rad": 2})
    res = filter_stage.run(frame, meta, cfg, {})
    assert res.scalars["filter_removed_fraction"] <= 0.002 + 1e-12
    assert "cap" in res.scalars["filter_stop"]
    cfg = filter_stage.FilterConfig(r2_target=0.5, nodes={"phi_rad": 2})
    res = filter_stage.run(frame, meta, cfg, {})
    assert res.scalars["filter_passes"] == [] and res.scalars["n_kept"] == len(frame)


def test_percent_mode_removes_points_near_zero_prediction(spiky_run):
    frame, meta, _ = spiky_run
    cfg = filter_stage.FilterConfig(mode="percent", r2_target=0.99, nodes={"phi_rad": 2})
    res = filter_stage.run(frame, meta, cfg, {})
    out = res.frame
    small = np.abs(out["cl_balance"]) < np.quantile(np.abs(out["cl_balance"]), 0.1)
    # the paper's relative rule preferentially drops the zero crossings
    assert (~out["kept"][small]).mean() > (~out["kept"][~small]).mean()


def test_bad_thresholds_are_config_errors(spiky_run):
    frame, meta, _ = spiky_run
    with pytest.raises(ConfigError, match="thresholds"):
        filter_stage.run(frame, meta, filter_stage.FilterConfig(thresholds=(3.0, 4.0)), {})
