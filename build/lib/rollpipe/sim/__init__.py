"""Rig simulator: synthetic free-to-roll and forced-oscillation runs with known truth.

Entry points:

- :func:`simulate_spec` expands a spec file (docs/SIMULATOR.md) into runs and writes
  each run (RUN_FORMAT.md, via :func:`rollpipe.io.runfile.write_run`) plus a
  ``<run_id>.truth.yaml`` beside it.
- :func:`simulate_run` gives one validated run spec's frame, metadata and truth.

The free-to-roll integrator the simulator uses is physics, not simulation:
:func:`rollpipe.physics.rig_integrator.simulate_ftr` (with any aerodynamic model,
e.g. an identified one) and the rig constants :mod:`rollpipe.physics.rig`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from rollpipe.errors import ConfigError
from rollpipe.io.atomic import atomic_write_text
from rollpipe.io.runfile import write_run
from rollpipe.plain import plain
from rollpipe.sim.spec import load_spec, parse_spec

__all__ = [
    "load_spec",
    "parse_spec",
    "simulate_run",
    "simulate_spec",
]

#: CSV number format of simulated runs (deterministic, compact).
FLOAT_FORMAT = "%.9g"


def simulate_run(run: Any) -> tuple[Any, dict[str, Any], dict[str, Any]]:
    """(frame, metadata, truth) of one validated run spec."""
    if run.test_type == "free_to_roll":
        from rollpipe.sim.ftr import simulate_ftr_run

        return simulate_ftr_run(run)
    from rollpipe.sim.oscillation import simulate_fo_run

    return simulate_fo_run(run)


def _check_meta(run: Any, meta: dict[str, Any], source: str) -> None:
    for key in run.meta or {}:
        if meta[key] != run.meta[key]:
            raise ConfigError(
                f"{source}: {run.run_id}: meta.{key}: set by the simulator from the spec, "
                "remove it from meta"
            )


def truth_text(truth: dict[str, Any]) -> str:
    return yaml.safe_dump(plain(truth), sort_keys=False, allow_unicode=True, width=100)


def simulate_spec(
    spec_path: str | Path,
    out_dir: str | Path,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """Simulate every run of a spec into ``out_dir``; return the data file paths.

    Each run is written as ``<run_id>.csv`` (or ``.parquet``) + ``<run_id>.yaml``
    (RUN_FORMAT.md) and ``<run_id>.truth.yaml`` (every true parameter, the verdict it
    was built to show, events and true totals), all atomically. The same spec and
    seeds give the same bytes.

    Raises
    ------
    ConfigError
        A bad spec: one line naming the spec file and the key path.
    """
    runs = load_spec(spec_path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for run in runs:
        frame, meta, truth = simulate_run(run)
        _check_meta(run, meta, str(spec_path))
        path = write_run(frame, meta, out, fmt=run.format, float_format=FLOAT_FORMAT)
        atomic_write_text(out / f"{run.run_id}.truth.yaml", truth_text(truth))
        paths.append(path)
        if progress is not None:
            what = truth.get("verdict") or run.forcing.type
            progress(f"{run.run_id}: {run.test_type}, {what} -> {path}")
    return paths
