"""Runs in children forked one per run (as ``rollpipe serve`` did before issue 16's
prefork) against the same runs in one long-lived forked worker (a prefork worker),
CPU time (user + system) and minor page faults from ``wait4``.

.venv/bin/python bench/pair_fork_worker.py [N]

The server's full warm-up (:func:`rollpipe.serve_warm.warm_up` and a warm-up run of
each test type) is done first in this process; then the first N sample runs (default
8) run once each in a child of their own, then all in one worker child, alternating
order is not needed (both start from the same warm parent). Not part of ``make bench``.
"""

# ruff: noqa: E402 - the BLAS environment is set before numpy loads

import gc
import os
import shutil
import sys
import tempfile
from pathlib import Path

from rollpipe.threads import ONE_THREAD  # a leaf: no numpy

os.environ.update({**ONE_THREAD, "MPLBACKEND": "Agg"})
import rollpipe.serve as S
import rollpipe.serve_warm as W

ROOT = Path(__file__).resolve().parents[1]
N = int(sys.argv[1]) if len(sys.argv) > 1 else 8
CONFIG = ROOT / "configs" / "example.yaml"
RUNS = sorted((ROOT / "sample_runs").glob("*.csv"))[:N]

W.warm_up(S.WARM_MODULES)
print(W.warm_up_runs(CONFIG, RUNS), flush=True)
gc.collect()
gc.freeze()
from rollpipe.config import load_config
from rollpipe.pipeline.batch import run_one

cfg = load_config(CONFIG)


def in_child(runs: list[Path], out: Path) -> tuple[float, int]:
    pid = os.fork()
    if pid == 0:
        for r in runs:
            run_one(cfg, r, out)
        os._exit(0)
    _, _, ru = os.wait4(pid, 0)
    return ru.ru_utime + ru.ru_stime, ru.ru_minflt


with tempfile.TemporaryDirectory() as tmp:
    per = [in_child([r], Path(tmp, "per", r.stem)) for r in RUNS]
    cpu_per, flt_per = sum(c for c, _ in per), sum(f for _, f in per)
    cpu_w, flt_w = in_child(RUNS, Path(tmp, "worker"))
    shutil.rmtree(tmp, ignore_errors=True)
print(f"{len(RUNS)} runs: a child per run CPU {cpu_per:.2f} s ({flt_per} minor faults)")
print(f"        one worker for all CPU {cpu_w:.2f} s ({flt_w} minor faults)")
print(f"ratio per-run children / worker: {cpu_per / cpu_w:.3f}")
