"""``rollpipe merge`` serial against ``--jobs 2`` on the same folder of N runs.

.venv/bin/python bench/merge_jobs.py [N] [REPEATS]

The run-ones are made once (copies of the sample runs, as bench_batch.py makes them);
each merge starts from a fresh copy of that folder at the same path. Alternating:
the plain CLI (spawned workers) with --jobs 1 and 2, then through a fork server
(``rollpipe serve``: forked workers) with --jobs 1 and 2. Checks the verdict tables
are the same bytes-for-values. Not part of ``make bench``.
"""

# ruff: noqa: E402, E702 - the BLAS environment is set before numpy loads
import multiprocessing as mp
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

os.environ.update(
    {
        "OMP_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "MPLBACKEND": "Agg",
    }
)
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
N = int(sys.argv[1]) if len(sys.argv) > 1 else 28
REPEATS = int(sys.argv[2]) if len(sys.argv) > 2 else 2
base = Path("/tmp/h16b/m")
shutil.rmtree(base, ignore_errors=True)
(base / "runs").mkdir(parents=True)
from bench_batch import make_runs

make_runs(N, base / "runs")
cfgp = ROOT / "configs" / "example.yaml"
out, pristine = base / "out", base / "pristine"


def one(f):
    from rollpipe.config import load_config
    from rollpipe.pipeline import run_one

    run_one(load_config(cfgp), f, out)


files = sorted(str(p) for p in (base / "runs").glob("*.csv"))
t = time.perf_counter()
with mp.get_context("fork").Pool(2) as pool:
    pool.map(one, files, chunksize=1)
print(f"{N} run-ones: {time.perf_counter() - t:.1f} s", flush=True)
shutil.copytree(out, pristine, symlinks=True)
RP = str(ROOT / ".venv/bin/rollpipe")
PY = str(ROOT / ".venv/bin/python")
CLIENT = [PY, "-I", "-S", str(ROOT / "rollpipe/serve_client.py"), "--via", RP]


def fresh():
    shutil.rmtree(out)
    shutil.copytree(pristine, out, symlinks=True)


def timed(cmd):
    fresh()
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t
    assert r.returncode in (0, 1, 2), r.stderr
    return dt, (out / "verdicts.parquet").read_bytes()


res = {}
for k in range(REPEATS):
    for j in (1, 2):
        dt, table = timed([RP, "merge", str(cfgp), "--out", str(out), "--jobs", str(j)])
        res.setdefault(f"cli j{j}", []).append(dt)
        res.setdefault(f"table cli j{j}", table)
    for j in (1, 2):
        fresh()
        subprocess.run(
            [RP, "serve", "--out", str(out), "--idle-timeout", "60"],
            check=True,
            capture_output=True,
        )
        subprocess.run(
            [*CLIENT, "run-one", "--help", "--out", str(out)], capture_output=True
        )  # waits until warm
        t = time.perf_counter()
        r = subprocess.run(
            [*CLIENT, "merge", str(cfgp), "--out", str(out), "--jobs", str(j)],
            capture_output=True,
            text=True,
        )
        dt = time.perf_counter() - t
        subprocess.run([*CLIENT, "stop", "--out", str(out)], capture_output=True)
        res.setdefault(f"served j{j}", []).append(dt)
        res.setdefault(f"table served j{j}", (out / "verdicts.parquet").read_bytes())
    print(
        k,
        {a: [round(x, 2) for x in b] for a, b in res.items() if not a.startswith("table")},
        flush=True,
    )
import io

import pandas as pd

tabs = [pd.read_parquet(io.BytesIO(v)) for a, v in res.items() if a.startswith("table")]
print("tables equal:", all(t.equals(tabs[0]) for t in tabs))
