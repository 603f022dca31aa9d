"""Shared fixtures: small valid runs written to temporary folders."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rollpipe.io.runfile import write_run

FTR_META = {
    "test_type": "free_to_roll",
    "model": "generic fighter 1/10",
    "mach": 0.8,
    "qbar_pa": 30000.0,
    "velocity_mps": 265.0,
    "span_m": 0.6,
    "area_m2": 0.12,
    "ixx_kgm2": 0.05,
    "theta_deg": 8.0,
    "weight_n": 150.0,
    "counterweight_n": 50.0,
}

FO_META = {
    "test_type": "forced_oscillation",
    "mach": 0.2,
    "velocity_mps": 60.0,
    "span_m": 0.5,
    "motion": "roll",
    "motion_variable": "beta_deg",
    "response": "cl",
    "forcing": "sine",
    "frequency_hz": 1.0,
    "amplitude_deg": 5.0,
    "alpha_deg": 20.0,
}


def ftr_frame(duration_s: float = 5.0, rate_hz: float = 100.0, freq_hz: float = 2.0, seed: int = 0):
    """A small free-to-roll time history in docs/RUN_FORMAT.md units."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    phi = 15.0 * np.sin(2 * np.pi * freq_hz * t)
    cl = -0.02 * np.sin(2 * np.pi * freq_hz * t) + 1e-4 * rng.standard_normal(t.size)
    return pd.DataFrame({"time_s": t, "phi_deg": phi, "cl": cl})


def write_ftr(directory: Path, run_id: str, frame: pd.DataFrame | None = None, **meta) -> Path:
    """Write a valid free-to-roll run; ``meta`` overrides the default metadata."""
    frame = ftr_frame() if frame is None else frame
    return write_run(frame, {"run_id": run_id, **FTR_META, **meta}, directory)


def write_fo(directory: Path, run_id: str, **meta) -> Path:
    t = np.arange(0.0, 10.0, 0.01)
    beta = 5.0 * np.sin(2 * np.pi * t)
    frame = pd.DataFrame({"time_s": t, "beta_deg": beta, "cl": -0.002 * beta})
    return write_run(frame, {"run_id": run_id, **FO_META, **meta}, directory)


@pytest.fixture
def run_dir(tmp_path: Path) -> Path:
    d = tmp_path / "runs"
    d.mkdir()
    return d


@pytest.fixture
def config_file(tmp_path: Path):
    """Factory: write a config YAML naming ``runs/*`` and ``out`` in tmp_path."""

    def make(text: str = "") -> Path:
        path = tmp_path / "config.yaml"
        path.write_text("runs: [runs/*]\nout: out\nreport:\n  plots: false\n" + text)
        return path

    return make
