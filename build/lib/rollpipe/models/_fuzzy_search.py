"""Structure of :class:`~rollpipe.models.fuzzy.FuzzyModel`: fixed node specs, greedy search."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rollpipe.errors import RollpipeError, did_you_mean
from rollpipe.models._membership import place_nodes


def resolve_nodes(
    spec: Any,
    names: Sequence[str],
    active_names: Sequence[str],
    xa: NDArray[np.float64],
    placement: str,
) -> list[NDArray[np.float64]]:
    """Node positions per active input from a fixed ``nodes`` spec (int, dict or list).

    Counts are placed by ``placement``; explicit positions must be strictly
    increasing. Unlisted inputs get one node; entries for dropped inputs are ignored.
    """
    if isinstance(spec, int | np.integer):
        per = {name: int(spec) for name in names}
    elif isinstance(spec, Mapping):
        for key in spec:
            if key not in names:
                raise RollpipeError(
                    f"FuzzyModel.nodes: unknown feature {key!r}" + did_you_mean(key, names)
                )
        per = dict(spec)
    else:
        if len(spec) != len(names):
            raise RollpipeError(f"FuzzyModel.nodes: expected {len(names)} entries, got {len(spec)}")
        per = dict(zip(names, spec, strict=True))
    out = []
    for a, name in enumerate(active_names):
        value = per.get(name, 1)
        if np.ndim(value) == 0:
            count = int(value)
            if count < 1:
                raise RollpipeError(f"FuzzyModel.nodes[{name!r}]: expected >= 1, got {count}")
            out.append(place_nodes(xa[:, a], count, placement))
        else:
            arr = np.asarray(value, dtype=float).ravel()
            if arr.size < 1 or not np.all(np.isfinite(arr)) or np.any(np.diff(arr) <= 0):
                raise RollpipeError(
                    f"FuzzyModel.nodes[{name!r}]: expected strictly increasing finite "
                    f"positions, got {arr.tolist()}"
                )
            out.append(arr)
    return out


def greedy_search(
    xa: NDArray[np.float64],
    names: Sequence[str],
    score: Callable[[list[NDArray[np.float64]]], float],
    placement: str,
    min_gain: float,
    max_nodes: int,
    max_rules: int,
) -> tuple[list[NDArray[np.float64]], list[dict[str, Any]]]:
    """Choose node counts per input by held-out RMS over time blocks.

    Start from one node per input (a global affine model). Each step scores every
    move "one more node on input j" (and "two more" while j is linear-only) by
    ``score`` and takes the best, until the best lowers the held-out RMS by less than
    ``min_gain`` (relative), or no move fits ``max_nodes`` / ``max_rules``.

    Parameters
    ----------
    xa : ndarray, shape (n, n_active)
        Active inputs [input units] (node ranges and placement).
    names : sequence of str
        Their names (the log's keys).
    score : callable
        Node positions per active input -> k-fold held-out RMS over the time blocks
        (standardised output units).
    placement : {"uniform", "quantile"}
        Node placement for the counts tried.
    min_gain : float
        Smallest relative held-out RMS gain that accepts a move.
    max_nodes, max_rules : int
        Most nodes per input, most rules (product of the node counts).

    Returns
    -------
    nodes : list of ndarray
        Node positions per active input for the chosen structure.
    log : list of dict
        Step 0: ``structure``, ``cv_rms``; then per step ``candidates`` (move label ->
        held-out RMS in standardised output units), ``best``, ``gain``, ``accepted``
        and, when accepted, the new ``structure``.
    """
    counts = [1] * xa.shape[1]

    def nodes_for(c: list[int]) -> list[NDArray[np.float64]]:
        return [place_nodes(xa[:, a], m, placement) for a, m in enumerate(c)]

    def named(c: list[int]) -> dict[str, int]:
        return dict(zip(names, (int(m) for m in c), strict=True))

    current = score(nodes_for(counts))
    log: list[dict[str, Any]] = [{"step": 0, "structure": named(counts), "cv_rms": current}]
    step = 0
    while True:
        step += 1
        trial: dict[str, float] = {}
        moves: dict[str, tuple[int, int]] = {}
        for a in range(len(counts)):
            # a linear-only input also tries +2: one extra node adds only even
            # (quadratic-like) shapes, so an odd nonlinearity such as tanh shows no
            # gain until the input has three nodes
            for add in (1, 2) if counts[a] == 1 else (1,):
                cand = counts.copy()
                cand[a] += add
                if cand[a] > max_nodes or int(np.prod(cand)) > max_rules:
                    break
                label = f"{names[a]}+{add}"
                trial[label] = score(nodes_for(cand))
                moves[label] = (a, add)
        if not trial:
            break
        best = min(trial, key=trial.__getitem__)
        gain = (current - trial[best]) / current if current > 0 else 0.0
        accepted = gain >= min_gain
        log.append(
            {"step": step, "candidates": trial, "best": best, "gain": gain, "accepted": accepted}
        )
        if not accepted:
            break
        a, add = moves[best]
        counts[a] += add
        current = trial[best]
        log[-1]["structure"] = named(counts)
    return nodes_for(counts), log
