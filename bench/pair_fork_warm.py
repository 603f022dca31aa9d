"""A run in a child forked from the fork server's warm-up against the same run in a
warm process, CPU time (user + system), paired run by run over the sample runs.

.venv/bin/python bench/pair_fork_warm.py MODE [N]

MODE: ``base`` (the warm-up before issue 16's fix: imports, code hash, one figure),
``numba`` (rollpipe.serve_warm.warm_up: also the numba kernel) or ``run`` (also
warm_up_runs: a real run of each test type). For each of the first N sample runs: a
child forked from this process runs it (its CPU time from wait4), then another forked
child runs it twice and the second run's CPU time is the warm one. Not part of
``make bench`` (each mode takes minutes).
"""

# ruff: noqa: E402, E702 - the BLAS environment is set before numpy loads

import gc
import os
import shutil
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from rollpipe.threads import ONE_THREAD  # a leaf: no numpy

os.environ.update({**ONE_THREAD, "MPLBACKEND": "Agg"})
mode = sys.argv[1]
N = int(sys.argv[2]) if len(sys.argv) > 2 else 99
import importlib

import rollpipe.serve as S

t0 = time.perf_counter()
if mode != "base":
    import rollpipe.serve_warm as W

    W.warm_up(S.WARM_MODULES)
    if mode == "run":
        from pathlib import Path

        print(
            W.warm_up_runs(
                Path(ROOT, "configs/example.yaml"),
                sorted(Path(ROOT, "sample_runs").glob("*.csv")),
            )
        )
else:
    for n in S.WARM_MODULES:
        importlib.import_module(n)
    from rollpipe._version import code_hash

    code_hash()
    import rollpipe.serve_warm as W0

    W0.draw_a_figure()
print("warm-up", mode, round(time.perf_counter() - t0, 2), "s", flush=True)
gc.collect()
gc.freeze()
from rollpipe.config import load_config
from rollpipe.pipeline.batch import run_one

cfg = load_config(ROOT + "/configs/example.yaml")
runs = sorted(p for p in os.listdir(ROOT + "/sample_runs") if p.endswith(".csv"))[:N]
base = f"/tmp/h16b/{mode}"
shutil.rmtree(base, ignore_errors=True)


def forked(r, out):
    pid = os.fork()
    if pid == 0:
        run_one(cfg, ROOT + "/sample_runs/" + r, out)
        os._exit(0)
    _, _, ru = os.wait4(pid, 0)
    return ru.ru_utime + ru.ru_stime


tf = ti = 0
for r in runs:
    a = forked(r, base + "/f")
    pid = os.fork()
    if pid == 0:
        run_one(cfg, ROOT + "/sample_runs/" + r, base + "/w")
        t = time.process_time()
        run_one(cfg, ROOT + "/sample_runs/" + r, base + "/i")
        c = time.process_time() - t
        open(base + "/t", "w").write(str(c))
        os._exit(0)
    os.waitpid(pid, 0)
    c = float(open(base + "/t").read())
    tf += a
    ti += c
    print(f"{r[:28]:28s} fork {a:.2f} warm {c:.2f}", flush=True)
print(mode, "total fork", round(tf, 2), "warm", round(ti, 2), "ratio", round(tf / ti, 3))
