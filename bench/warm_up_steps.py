"""The fork server's warm-up steps, timed, in a fresh process (its start-up latency).

.venv/bin/python bench/warm_up_steps.py

Imports + code hash + a figure (the warm-up before issue 16), then the numba kernel
call (rollpipe.serve_warm.load_kernels), then the warm-up runs (warm_up_runs on the
sample runs with configs/example.yaml). Not part of ``make bench``.
"""

# ruff: noqa: E402, E702 - the BLAS environment is set before numpy loads
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from rollpipe.threads import ONE_THREAD  # a leaf: no numpy

os.environ.update({**ONE_THREAD, "MPLBACKEND": "Agg"})
from pathlib import Path

t0 = time.perf_counter()
import importlib

import rollpipe.serve as S
import rollpipe.serve_warm as W

for n in S.WARM_MODULES:
    importlib.import_module(n)
from rollpipe._version import code_hash

code_hash()
W.draw_a_figure()
t1 = time.perf_counter()
W.load_kernels()
t2 = time.perf_counter()
lines = W.warm_up_runs(
    Path(ROOT, "configs", "example.yaml"), sorted(Path(ROOT, "sample_runs").glob("*.csv"))
)
t3 = time.perf_counter()
print(
    f"old warm-up (imports, hash, figure) {t1 - t0:.2f} s; + numba kernel {t2 - t1:.2f} s; + warm-up runs {t3 - t2:.2f} s",
    lines,
)
