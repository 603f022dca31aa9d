"""A batch of N runs on 2 cores: ``--jobs 1``, ``--jobs 2`` and ``make -j 2 batch``.

.venv/bin/python bench/bench_batch.py [--n 100] [--config configs/example.yaml]

The runs are copies of the sample runs (``sample_runs/*``) under new ids (each set of
copies its own frequency series). Each way starts from an empty output folder. The
``--jobs 1`` batch runs in this process with timers around reading a run, drawing and
saving figures, and the end of the batch (groups, verdict table, report), so it also
gives the per-run split: read, stages (the stages and their artifact writes: the rest
of each run's time), figures, report (the end of the batch divided by N). ``make -j 2
batch`` goes through the Makefile's fork server (``rollpipe serve``, started by make:
one Python start-up and import for the whole batch, a forked child and a ~20 ms
stdlib client per run); its processes get one BLAS thread each, as ``--jobs`` workers
do. ``--make-serve 0`` gives ``make -j 2 batch SERVE=0`` instead: a ``rollpipe run-one``
process per run, the cost of one process per run as an array job pays it.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rollpipe.pipeline.batch as batch  # noqa: E402
import rollpipe.pipeline.loop as loop  # noqa: E402
import rollpipe.pipeline.runs as runs  # noqa: E402
from rollpipe.config import load_config  # noqa: E402
from rollpipe.io.runfile import discover_runs  # noqa: E402
from rollpipe.pipeline import process_run, run_pipeline  # noqa: E402


def make_runs(n: int, dest: Path) -> list[str]:
    """``n`` copies of the sample runs under new ids (and new series ids) in ``dest``."""
    refs = [r for r in discover_runs([str(ROOT / "sample_runs" / "*")]) if r.data_path]
    ids = []
    for k in range(n):
        ref, copy = refs[k % len(refs)], k // len(refs)
        run_id = f"b{k:03d}_{ref.stem}"
        meta = yaml.safe_load(ref.sidecar_path.read_text())
        meta["run_id"] = run_id
        if meta.get("series_id"):
            meta["series_id"] = f"{meta['series_id']}_c{copy}"
        shutil.copyfile(ref.data_path, dest / f"{run_id}{ref.data_path.suffix}")
        (dest / f"{run_id}.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
        ids.append(run_id)
    return ids


class Timers:
    """Wall time [s] spent in a few functions of the pipeline, summed; figures drawn
    while a run is processed count as that run's, the group figures as the batch end's."""

    def __init__(self) -> None:
        self.total = {"read": 0.0, "run": 0.0, "figures": 0.0, "end": 0.0}
        self.in_run = False

    def wrap(self, what: str, fn):  # noqa: ANN001, ANN201
        def timed(*args, **kwargs):  # noqa: ANN202
            if what == "figures" and not self.in_run:
                return fn(*args, **kwargs)  # a group's figures: inside the batch end
            t0 = time.perf_counter()
            self.in_run = self.in_run or what == "run"
            try:
                return fn(*args, **kwargs)
            finally:
                self.in_run = self.in_run and what != "run"
                self.total[what] += time.perf_counter() - t0

        return timed


def timed_serial(cfg, out: Path) -> tuple[float, Timers]:  # noqa: ANN001
    """``--jobs 1`` in this process with the timers in place (restored after)."""
    timers = Timers()
    saved = (runs.read_run, loop.draw_figures, batch.finish_batch)
    runs.read_run = timers.wrap("read", runs.read_run)
    loop.draw_figures = timers.wrap("figures", loop.draw_figures)
    batch.finish_batch = timers.wrap("end", batch.finish_batch)
    try:
        t0 = time.perf_counter()
        run_pipeline(cfg, out_dir=out, jobs=1, worker=timers.wrap("run", process_run))
        return time.perf_counter() - t0, timers
    finally:
        runs.read_run, loop.draw_figures, batch.finish_batch = saved


def child_env() -> dict[str, str]:
    env = dict(os.environ)
    env.update({n: "1" for n in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")})
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return env


def copied_campaign(tmp: Path, n: int, config_src: Path) -> tuple[Path, list[str], Path]:
    """``n`` sample-run copies in ``tmp/runs`` and ``config_src`` pointed at them (its
    other settings as they are): (runs folder, run ids, config path)."""
    run_dir = tmp / "runs"
    run_dir.mkdir()
    ids = make_runs(n, run_dir)
    text = yaml.safe_load(config_src.read_text()) or {}
    text["runs"] = [str(run_dir / "*")]
    config = tmp / "config.yaml"
    config.write_text(yaml.safe_dump(text, sort_keys=False))
    return run_dir, ids, config


def served_times(out: Path) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """The wall and CPU times [s] of the requests the make batch's fork server served
    (its log)."""
    times: dict[str, list[float]] = {"run-one": [], "merge": []}
    cpu: dict[str, list[float]] = {"run-one": [], "merge": []}
    log = out / ".rollpipe-serve.log"
    for line in log.read_text().splitlines() if log.exists() else []:
        parts = line.split()
        if parts[:1] == ["served"] and parts[1] in times and parts[-1] == "s":
            times[parts[1]].append(float(parts[-2]))
            cpu[parts[1]].append(float(parts[-5].rstrip(",")))
    return times, cpu


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100, help="number of runs")
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "example.yaml")
    ap.add_argument("--make-serve", choices=("0", "1"), default="1", help="make's SERVE=")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        run_dir, ids, config = copied_campaign(tmp, args.n, args.config)
        cfg = load_config(config)

        cpu0 = time.process_time()
        serial, timers = timed_serial(cfg, tmp / "out1")
        serial_cpu = time.process_time() - cpu0
        t0 = time.perf_counter()
        run_pipeline(cfg, out_dir=tmp / "out2", jobs=2)
        parallel = time.perf_counter() - t0
        make = [
            "make", "-C", str(ROOT), "-j", "2", "batch", f"RUNS={run_dir}",
            f"OUT={tmp / 'out3'}", f"CONFIG={config}", f"ROLLPIPE={sys.executable} -m rollpipe",
            f"SERVE={args.make_serve}",
        ]  # fmt: skip
        t0 = time.perf_counter()
        done = subprocess.run(make, env=child_env(), capture_output=True, text=True)
        made = time.perf_counter() - t0
        if done.returncode not in (0, 1, 2) or not (tmp / "out3" / "verdicts.parquet").exists():
            sys.exit(f"make batch failed ({done.returncode}): {done.stderr.strip()[-500:]}")
        served, served_cpu = served_times(tmp / "out3")

    n, t = len(ids), timers.total
    stages = t["run"] - t["read"] - t["figures"]
    print(f"{n} runs ({args.config.name}), one repeat each, {os.cpu_count()} cores:")
    print(f"  --jobs 1          : {serial:8.2f} s   (CPU {1000 * serial_cpu / n:.1f} ms per run)")
    print(
        f"  --jobs 2          : {parallel:8.2f} s   ratio {serial / parallel:5.2f}x (target >= 1.8)"
    )
    print(f"  make -j 2 batch   : {made:8.2f} s   ratio {serial / made:5.2f}x (target >= 1.8)")
    if served["run-one"]:
        one, merge, cpu = served["run-one"], served["merge"], served_cpu["run-one"]
        print(
            f"    fork server: {len(one)} run-one served, mean {1000 * sum(one) / len(one):.1f} ms"
            f" (CPU {1000 * sum(cpu) / len(cpu):.1f} ms) in a worker or forked child;"
            f" merge {sum(merge):.2f} s"
        )
    else:
        print("    fork server: none served (SERVE=0, or every client fell back to run-one)")
    print("  per run (--jobs 1), mean:")
    for what, value in (
        ("read", t["read"]),
        ("stages (incl. artifact writes)", stages),
        ("figures", t["figures"]),
        ("report (groups, verdicts, report.md; batch end / N)", t["end"]),
    ):
        print(f"    {what:52s}: {1000 * value / n:8.1f} ms")


if __name__ == "__main__":
    main()
