"""What the fork server (:mod:`rollpipe.serve`) pays once so that no forked child does.

A child is a copy of the server, so whatever the server has loaded or built before it
forks is free to every child. Importing the modules is not all of it: a child of a
server that had only imported them ran ~2x slower than the same run in a warm process
on the sample runs (its first numba call loads the compiled Coulomb filter from
numba's cache, ~1 s; its first figures create ticks, lay out text and look up fonts,
~1 s; modules imported inside functions). Two levels:

- :func:`warm_up` (always): the imports, the code hash, one call of the numba kernel
  on tiny arrays of the real dtypes and layouts (numba loads a dispatcher's compiled
  code at its first call with concrete types), and a figure.
- :func:`warm_up_runs` (``rollpipe serve --warm-up CONFIG RUN ...``, which the
  Makefile passes for a batch of many runs): one run of each test type among the given
  run files, through the pipeline as ``run-one`` runs it, into a temporary folder that
  is removed; the runs' own rows are then made by the children as usual. It costs what
  those runs cost (seconds, while the first clients wait), so it pays only for a batch
  of many runs.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import sys
import tempfile
import time
from pathlib import Path

#: run files read to find one of each test type (a batch of one type is not read whole)
SCAN_AT_MOST = 20


def warm_up(modules: tuple[str, ...]) -> None:
    """Import ``modules``, hash the code, load the numba kernel and draw a figure."""
    for name in modules:
        try:
            importlib.import_module(name)
        except Exception as exc:  # noqa: BLE001 - an optional one (numba) may be absent
            print(f"rollpipe serve: not preloaded: {name} ({exc})", file=sys.stderr)
    from rollpipe._version import code_hash

    code_hash()  # hashed once here, not in every child
    try:
        load_kernels()
    except Exception as exc:  # noqa: BLE001 - the children then load it themselves
        print(f"rollpipe serve: numba kernel not preloaded ({exc})", file=sys.stderr)
    with contextlib.suppress(Exception):
        draw_a_figure()  # fonts and the Agg renderer loaded once


def load_kernels() -> None:
    """Call the Coulomb filter's numba kernel once on tiny arrays of the types the
    estimator passes (float64, C-contiguous; int / float scalars), so that numba loads
    the compiled code from its cache here, not in each child."""
    import numpy as np

    from rollpipe.models._coulomb_kernel import NO_AERO, _kernel

    n, ns = 4, 2
    y = np.zeros(n)
    eye = np.eye(ns)
    h_map = np.ascontiguousarray(np.eye(2, ns))
    out_v, out_s = np.zeros((n, 2)), np.ones((n, 3))
    # the argument types of CoulombFilterML's call (coulomb_filter.py)
    _kernel()(y, y, eye, eye * 1e-3, h_map, 1.0, 1.0, np.zeros(ns), eye, 1, 0.01, 1, 0.5, 0,
              out_v, out_s, *NO_AERO)  # fmt: skip


def draw_a_figure() -> None:
    """A small figure saved as PNG: matplotlib's renderer and default font loaded."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2, 1.5))
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1])
    ax.set_title("warm-up")
    fig.savefig(io.BytesIO(), format="png", dpi=50)


def warm_up_runs(config: Path, run_files: list[Path]) -> list[str]:
    """Run the first run of each test type among the first :data:`SCAN_AT_MOST` of
    ``run_files`` through ``run-one``'s
    pipeline into a temporary folder (removed); return a line per run (its id and time).

    Nothing is written outside the temporary folder; a run that fails is only said."""
    from rollpipe.config import load_config
    from rollpipe.io.metadata import TEST_TYPES
    from rollpipe.io.runfile import discover_runs, read_run
    from rollpipe.pipeline import run_one

    cfg = load_config(config)
    refs = discover_runs([str(f) for f in run_files], source=cfg.source)
    chosen: dict[str, object] = {}
    for ref in refs[:SCAN_AT_MOST]:
        with contextlib.suppress(Exception):
            test_type = read_run(ref).meta.get("test_type")
            if test_type in TEST_TYPES and test_type not in chosen:
                chosen[test_type] = ref
        if len(chosen) == len(TEST_TYPES):
            break
    lines = []
    with tempfile.TemporaryDirectory(prefix="rollpipe-warm-") as tmp:
        for ref in chosen.values():
            t0 = time.perf_counter()
            try:
                outcome = run_one(cfg, ref.data_path, Path(tmp))
                how = outcome.status
            except Exception as exc:  # noqa: BLE001 - a warm-up only; the child will say it
                how = f"failed ({type(exc).__name__}: {exc})"
            lines.append(f"warm-up run {ref.stem}: {how}, {time.perf_counter() - t0:.2f} s")
    return lines
