"""The N-run batch on a 2-worker Dask ``LocalCluster`` against ``--jobs 2``, in one run.

.venv/bin/python bench/bench_dask.py [--n 100] [--repeat 1] [--config configs/example.yaml]

The runs are those of ``bench_batch.py`` (``make_runs``: copies of the sample runs under
new ids, each set of copies its own frequency series). Each way starts from an empty
output folder: ``--jobs 2`` (the local process pool) and ``--executor dask --jobs 2``
(a ``LocalCluster`` of two one-thread worker processes, started and shut down inside
the timed batch, the group stages on the cluster too). The ratio is dask / local wall
time; the scheduling overhead per run is the extra wall time of the dask batch over
the local one, divided by N, beside what one cluster start-up costs and the round trip
of an empty call (N no-op calls through each executor, divided by N). With
``--repeat R`` the two ways alternate (local, dask, dask, local, ...) and each way's
best time is taken, so a change in the machine's load does not favour one of them.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.bench_batch import copied_campaign  # noqa: E402
from rollpipe.config import load_config  # noqa: E402
from rollpipe.pipeline import run_pipeline  # noqa: E402
from rollpipe.pipeline.dask_pool import DaskExecutor  # noqa: E402
from rollpipe.pipeline.pool import LocalPool  # noqa: E402


def noop(item: int) -> int:
    """An empty call: what an executor costs per call, without any work."""
    return item


def round_trip(executor, n: int) -> float:  # noqa: ANN001
    """Seconds per call of ``n`` no-op calls through ``executor`` (started already)."""
    done: list[int] = []
    t0 = time.perf_counter()
    executor.map(noop, list(range(n)), lambda _, r: done.append(r), lambda _, why: None)
    elapsed = time.perf_counter() - t0
    assert len(done) == n
    return elapsed / n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100, help="number of runs")
    ap.add_argument("--repeat", type=int, default=1, help="batches per way, alternating")
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "example.yaml")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        run_dir, ids, config = copied_campaign(tmp, args.n, args.config)
        cfg = load_config(config)

        times: dict[str, list[float]] = {"local": [], "dask": []}
        rows: dict[str, list] = {}
        for k in range(2 * args.repeat):
            way = ("local", "dask")[(k + k // 2) % 2]  # local, dask, dask, local, ...
            out = tmp / f"out_{way}_{k}"
            t0 = time.perf_counter()
            report = run_pipeline(cfg, out_dir=out, jobs=2, executor=way)
            times[way].append(time.perf_counter() - t0)
            rows[way] = [o.row for o in report.outcomes]
        t_local, t_dask = min(times["local"]), min(times["dask"])
        same = rows["local"] == rows["dask"]

        t0 = time.perf_counter()
        cluster = DaskExecutor(jobs=2)
        t_start = time.perf_counter() - t0
        try:
            rt_dask = round_trip(cluster, args.n)
        finally:
            cluster.close()
        rt_local = round_trip(LocalPool(2), args.n)  # includes spawning its two workers

    n = len(ids)
    print(f"{n} runs ({args.config.name}), {args.repeat} repeat(s) each, {os.cpu_count()} cores:")
    for way, ts in times.items():
        print(f"  {way:5s} batches: " + ", ".join(f"{t:.2f}" for t in ts) + " s")
    print(f"  --jobs 2 (local pool)           : {t_local:8.2f} s")
    print(
        f"  --executor dask --jobs 2        : {t_dask:8.2f} s   dask / local {t_dask / t_local:5.2f}"
        f"   (verdict rows identical: {same})"
    )
    print(f"  scheduling overhead per run     : {1000 * (t_dask - t_local) / n:8.1f} ms")
    print(f"  LocalCluster start-up (2 workers): {t_start:8.2f} s")
    print(
        f"  empty call, per call ({n} calls): dask {1000 * rt_dask:6.2f} ms, "
        f"local pool {1000 * rt_local:6.2f} ms (with its start-up)"
    )


if __name__ == "__main__":
    main()
