"""Cost of drawing a run's report figures: the current tree against a base commit.

taskset -c 1 .venv/bin/python bench/bench_figures.py [--base 3b5a300] [--repeats 3] [--profile]

Both trees draw every run-level figure of the same artifacts (the demo,
``configs/example.yaml`` over ``sample_runs/``, processed once with the current code and
plots off) with their own figure functions (``rollpipe.plots.run_figures``) at their
own default dpi, and save the PNGs (``rollpipe.io.figures.save_figures``): what the
stage loop does after each stage. The base tree is ``git archive BASE rollpipe``,
imported through ``PYTHONPATH`` in a subprocess; the trees alternate, ``--repeats``
times each, and the medians are compared in one run (the machine is noisy). Reading the
artifacts is not timed. Both the wall time and the process's CPU time are reported: on a
machine shared with other work the wall time also counts the waits for the core, the
CPU time only what drawing costs. A tree that reuses its figures across runs
(``rollpipe.plots._draw.reused``) starts the timed part with none built: the warm-up
draw (imports) is dropped from the pool. ``--profile`` prints cProfile's top functions
of each tree.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def worker(out_dir: Path, png_dir: Path, profile: bool) -> None:
    """Draw and save every run-level figure under ``out_dir``; print JSON timings."""
    import cProfile
    import io
    import pstats

    import rollpipe
    from rollpipe.config import ReportConfig
    from rollpipe.io.artifacts import read_artifact
    from rollpipe.io.figures import save_figures
    from rollpipe.plots import RUN_FIGURES, run_figures

    dpi = ReportConfig().dpi
    work = []
    for run_dir in sorted(p for p in out_dir.iterdir() if p.is_dir()):
        for path in sorted(run_dir.glob("[0-9][0-9]_*.parquet")):
            stage = path.stem[3:]
            if stage in RUN_FIGURES:
                frame, info = read_artifact(path)
                work.append((run_dir.name, stage, frame, info))
    run_figures("ingest", work[0][2], work[0][3]["scalars"], work[0][3]["run"])  # warm imports
    try:  # a tree that reuses figures: the timed part builds each one itself
        from rollpipe.plots import _draw

        _draw._POOL.__dict__.clear()
    except (ImportError, AttributeError):
        pass
    prof = cProfile.Profile() if profile else None
    per_run: dict[str, float] = {}
    cpu_run: dict[str, float] = {}
    n_files = 0
    for run_id, stage, frame, info in work:
        if prof:
            prof.enable()
        t0, c0 = time.perf_counter(), time.process_time()
        figs = run_figures(stage, frame, info.get("scalars", {}), info.get("run", {}))
        n_files += len(save_figures(figs, png_dir, f"{run_id}_{stage}", dpi))
        per_run[run_id] = per_run.get(run_id, 0.0) + time.perf_counter() - t0
        cpu_run[run_id] = cpu_run.get(run_id, 0.0) + time.process_time() - c0
        if prof:
            prof.disable()
    size = sum(p.stat().st_size for p in png_dir.glob("*.png"))
    result = {
        "tree": str(Path(rollpipe.__file__).parent),
        "dpi": dpi,
        "per_run": per_run,
        "cpu_run": cpu_run,
        "files": n_files,
        "bytes": size,
    }
    if prof:
        text = io.StringIO()
        pstats.Stats(prof, stream=text).sort_stats("cumulative").print_stats(30)
        result["profile"] = text.getvalue()
    print(json.dumps(result))


def _demo_outputs(tmp: Path) -> Path:
    """The demo's artifacts, made with the current tree (plots off: not timed here)."""
    sys.path.insert(0, str(ROOT))
    from dataclasses import replace

    from rollpipe.config import load_config
    from rollpipe.pipeline import run_pipeline

    cfg = load_config(ROOT / "configs" / "example.yaml")
    cfg = replace(cfg, report=replace(cfg.report, plots=False))
    out = tmp / "demo"
    run_pipeline(cfg, out_dir=out)
    return out


def _base_tree(base: str, tmp: Path) -> Path:
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", base, "rollpipe"], check=True, capture_output=True
    ).stdout
    tree = tmp / "base"
    tree.mkdir()
    with tarfile.open(fileobj=__import__("io").BytesIO(archive)) as tar:
        tar.extractall(tree, filter="data")
    return tree


def _draw(tree: Path, out: Path, tmp: Path, profile: bool) -> dict:
    png = Path(tempfile.mkdtemp(dir=tmp))
    env = {**os.environ, "PYTHONPATH": str(tree), "MPLBACKEND": "Agg"}
    cmd = [sys.executable, __file__, "--worker", str(out), str(png)]
    if profile:
        cmd.append("--profile")
    proc = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True, cwd=tmp)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", default="3b5a300", help="commit to compare with")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--worker", nargs=2, metavar=("OUT", "PNG_DIR"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(Path(args.worker[0]), Path(args.worker[1]), args.profile)
        return
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        out = _demo_outputs(tmp)
        trees = {"base " + args.base: _base_tree(args.base, tmp), "current": ROOT}
        results: dict[str, list[dict]] = {k: [] for k in trees}
        for _ in range(args.repeats):
            for label, tree in trees.items():
                results[label].append(_draw(tree, out, tmp, False))
        if args.profile:
            for label, tree in trees.items():
                print(f"== cProfile, {label}\n{_draw(tree, out, tmp, True)['profile']}")
    n_runs = len(results["current"][0]["per_run"])
    print(
        f"run-level figures of the demo (configs/example.yaml, {n_runs} runs), median of {args.repeats}:"
    )
    base_label = "base " + args.base
    for key, what in (("per_run", "wall time"), ("cpu_run", "CPU time")):
        _table(results, key, what, base_label)


def _table(results: dict[str, list[dict]], key: str, what: str, base_label: str) -> None:
    """The totals, the slowest run and the per-run ratios of one timer."""
    print(f"-- {what}")
    print(f"{'tree':>14} {'dpi':>4} {'files':>6} {'MB':>6} {'total s':>8}  slowest run")
    totals = {}
    for label, reps in results.items():
        totals[label] = statistics.median(sum(r[key].values()) for r in reps)
        runs = reps[0][key]
        slow = max(runs, key=lambda r: statistics.median(x[key][r] for x in reps))
        t_slow = statistics.median(x[key][slow] for x in reps)
        print(
            f"{label:>14} {reps[0]['dpi']:>4} {reps[0]['files']:>6} "
            f"{reps[0]['bytes'] / 1e6:>6.2f} {totals[label]:>8.2f}  {slow} {t_slow:.2f} s"
        )
    base, current = totals[base_label], totals["current"]
    print(f"current / base ({what}): {current / base:.2f} (target <= 0.40)")
    print("per run [s]:")
    for run_id in results["current"][0][key]:
        b = statistics.median(x[key][run_id] for x in results[base_label])
        c = statistics.median(x[key][run_id] for x in results["current"])
        print(f"  {run_id:<22} base {b:6.2f}  current {c:6.2f}  ratio {c / b:5.2f}")


if __name__ == "__main__":
    main()
