"""Identification chain on a 12,000-sample free-to-roll run: time and peak memory.

    .venv/bin/python bench/bench_chain.py [--repeats 5]

A simulated wing-rock run (60 s at 200 Hz, the sample runs' measurement effects)
through ingest and friction once, then timed: filter, fuzzy_fit (structure search),
a fixed-structure fuzzy fit, derivatives, classify, and the whole filter -> classify chain.
Prints medians of repeats and the peak traced memory of one chain.
"""

from __future__ import annotations

import argparse
import sys
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._timing import median_time  # noqa: E402
from rollpipe.columns import PAPER_INPUTS  # noqa: E402
from rollpipe.models.fuzzy import FuzzyModel  # noqa: E402
from rollpipe.stages import classify, derivatives, fuzzy_fit  # noqa: E402
from rollpipe.stages import filter as filter_stage  # noqa: E402
from tests.stages._chain_runs import SAMPLE_EFFECTS, WING_ROCK, after, simulate  # noqa: E402


def _median_s(fn, repeats: int) -> float:
    return median_time(fn, repeats)[0]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    frame, meta, _ = simulate("bench", WING_ROCK, SAMPLE_EFFECTS, 196, duration_s=60.0)
    n = len(frame)
    r1 = filter_stage.run(frame, meta, filter_stage.FilterConfig(inputs=PAPER_INPUTS), {})
    r2 = fuzzy_fit.run(
        r1.frame, meta, fuzzy_fit.FuzzyFitConfig(inputs=PAPER_INPUTS), after(filter=r1)
    )
    names = list(fuzzy_fit.FuzzyFitConfig(inputs=PAPER_INPUTS).inputs)
    kept = r1.frame["kept"].to_numpy()
    x, y = r1.frame[names].to_numpy()[kept], r1.frame["cl_balance"].to_numpy()[kept]
    nodes = r2.scalars["fuzzy_nodes"]

    def chain() -> None:
        a = filter_stage.run(frame, meta, filter_stage.FilterConfig(inputs=PAPER_INPUTS), {})
        b = fuzzy_fit.run(
            a.frame, meta, fuzzy_fit.FuzzyFitConfig(inputs=PAPER_INPUTS), after(filter=a)
        )
        c = derivatives.run(b.frame, meta, derivatives.DerivativesConfig(), after(fuzzy_fit=b))
        classify.run(c.frame, meta, classify.ClassifyConfig(), {})

    r3 = derivatives.run(r2.frame, meta, derivatives.DerivativesConfig(), after(fuzzy_fit=r2))
    rows = {
        "filter stage (search on all points + passes + held-out R^2)": _median_s(
            lambda: filter_stage.run(
                frame, meta, filter_stage.FilterConfig(inputs=PAPER_INPUTS), {}
            ),
            args.repeats,
        ),
        "fuzzy fit, fixed structure (FuzzyModel.fit, kept points)": _median_s(
            lambda: FuzzyModel(nodes=nodes).fit(x, y, names), args.repeats
        ),
        "fuzzy_fit stage with structure search": _median_s(
            lambda: fuzzy_fit.run(
                r1.frame, meta, fuzzy_fit.FuzzyFitConfig(inputs=PAPER_INPUTS), {}
            ),
            args.repeats,
        ),
        "derivatives stage (all columns + identifiability)": _median_s(
            lambda: derivatives.run(
                r2.frame, meta, derivatives.DerivativesConfig(), after(fuzzy_fit=r2)
            ),
            args.repeats,
        ),
        "classify stage (swings, wells, events, K, paper's criterion)": _median_s(
            lambda: classify.run(r3.frame, meta, classify.ClassifyConfig(), {}), args.repeats
        ),
        "whole chain filter -> fuzzy_fit -> derivatives -> classify": _median_s(
            chain, args.repeats
        ),
    }
    tracemalloc.start()
    chain()
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    print(f"run: {n} samples, structure {r2.scalars['fuzzy_structure']}")
    for label, sec in rows.items():
        print(f"| {label} | {sec * 1000:.0f} ms |")
    print(f"| peak traced memory of one chain | {peak:.0f} MB |")


if __name__ == "__main__":
    main()
