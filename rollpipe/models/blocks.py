"""Contiguous time blocks: k-fold cross-validation, held-out splits, block bootstrap.

Residuals of wind-tunnel time histories are strongly autocorrelated (lag-1
autocorrelation above 0.9), so random-row splits leak: a held-out sample's
neighbours, almost identical to it, are in the training set and the held-out error
comes out far too optimistic. Every split here keeps whole contiguous blocks of
samples together. Rows are assumed to be in time order (within a run).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray


def block_labels(n: int, n_blocks: int) -> NDArray[np.intp]:
    """Label each of ``n`` time-ordered samples with one of ``n_blocks`` contiguous blocks.

    Blocks have equal size to within one sample; block ``b`` holds the samples
    ``floor(b n / n_blocks) .. floor((b+1) n / n_blocks) - 1``.

    Parameters
    ----------
    n : int
        Number of samples.
    n_blocks : int
        Number of blocks, ``1 <= n_blocks <= n``.

    Returns
    -------
    ndarray of int, shape (n,)
        Block label 0..n_blocks-1, non-decreasing.
    """
    if not 1 <= n_blocks <= n:
        raise ValueError(f"n_blocks must be in [1, n={n}], got {n_blocks}")
    return (np.arange(n, dtype=np.intp) * n_blocks) // n


def fold_labels(n: int, n_blocks: int, blocks: ArrayLike | None = None) -> NDArray[np.intp]:
    """Held-out fold of each of ``n`` time-ordered samples, ``0..k-1``.

    Parameters
    ----------
    n : int
        Number of samples.
    n_blocks : int
        Contiguous blocks (:func:`block_labels`) when ``blocks`` is not given; below
        2, every sample is in fold 0 (no held-out folds).
    blocks : array_like, shape (n,), optional
        Explicit block of each sample (e.g. the run id in a campaign fit); each
        distinct value is one fold, numbered in sorted order.

    Returns
    -------
    ndarray of int, shape (n,)
    """
    if blocks is not None:
        labels = np.unique(np.asarray(blocks).ravel(), return_inverse=True)[1]
        if labels.size != n:
            raise ValueError(f"blocks has {labels.size} labels, X has {n} rows")
        return labels.astype(np.intp)
    if n_blocks >= 2:
        return block_labels(n, n_blocks)
    return np.zeros(n, dtype=np.intp)


def contiguous_blocks(n: int, n_blocks: int) -> list[NDArray[np.intp]]:
    """Row indices of ``n_blocks`` contiguous blocks of ``n`` time-ordered samples.

    The first ``n % n_blocks`` blocks hold ``n // n_blocks + 1`` samples, the others
    ``n // n_blocks``: the partition of ``np.array_split(np.arange(n), n_blocks)``
    (the held-out time blocks of the forced-oscillation fits). It is not the
    partition of :func:`block_labels`, which spreads the longer blocks evenly
    (``n = 10``, 4 blocks: sizes 3, 3, 2, 2 here, 3, 2, 3, 2 there).

    Parameters
    ----------
    n : int
        Number of samples, ``>= 0``.
    n_blocks : int
        Number of blocks, ``>= 1``; with ``n_blocks > n`` the last blocks are empty.

    Returns
    -------
    list of ndarray of int
        One array of consecutive row indices per block, in time order; together
        they are ``0 .. n-1``.
    """
    if n_blocks < 1:
        raise ValueError(f"n_blocks must be >= 1, got {n_blocks}")
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    size, extra = divmod(int(n), int(n_blocks))
    stops = np.cumsum([size + 1] * extra + [size] * (n_blocks - extra))
    idx = np.arange(n, dtype=np.intp)
    return [idx[stop - (size + (b < extra)) : stop] for b, stop in enumerate(stops)]


def block_kfold(
    n: int | None = None,
    n_splits: int = 5,
    gap: int = 0,
    labels: ArrayLike | None = None,
) -> Iterator[tuple[NDArray[np.intp], NDArray[np.intp]]]:
    """K-fold cross-validation over contiguous time blocks.

    Parameters
    ----------
    n : int, optional
        Number of time-ordered samples (ignored when ``labels`` is given).
    n_splits : int
        Number of folds = number of contiguous blocks (ignored with ``labels``).
    gap : int
        Samples on each side of a test block left out of the training set, to cut
        the leakage through autocorrelation across the block boundary. Applies only
        to contiguous blocks, not to ``labels``.
    labels : array_like, optional
        Explicit block label per sample (e.g. the run id in a campaign fit); each
        distinct label is one fold.

    Yields
    ------
    train, test : ndarray of int
        Row indices of the training and test samples of each fold.
    """
    if labels is not None:
        lab = np.asarray(labels)
        for value in np.unique(lab):
            test = np.flatnonzero(lab == value)
            train = np.flatnonzero(lab != value)
            yield train, test
        return
    if n is None:
        raise ValueError("block_kfold needs n or labels")
    if gap < 0:
        raise ValueError(f"gap must be >= 0, got {gap}")
    lab = block_labels(n, n_splits)
    idx = np.arange(n, dtype=np.intp)
    for b in range(n_splits):
        test = idx[lab == b]
        lo, hi = test[0] - gap, test[-1] + gap
        train = idx[(idx < lo) | (idx > hi)]
        yield train, test


def holdout_split(
    n: int, test_fraction: float = 0.2, position: str = "end"
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """One contiguous held-out block.

    Parameters
    ----------
    n : int
        Number of time-ordered samples.
    test_fraction : float
        Fraction of samples held out, in (0, 1).
    position : {"end", "start", "middle"}
        Where the held-out block sits in time.

    Returns
    -------
    train, test : ndarray of int
    """
    if not 0.0 < test_fraction < 1.0:
        raise ValueError(f"test_fraction must be in (0, 1), got {test_fraction}")
    n_test = max(1, round(test_fraction * n))
    starts = {"end": n - n_test, "start": 0, "middle": (n - n_test) // 2}
    if position not in starts:
        raise ValueError(f"position must be one of {tuple(starts)}, got {position!r}")
    start = starts[position]
    idx = np.arange(n, dtype=np.intp)
    test = idx[start : start + n_test]
    train = np.concatenate([idx[:start], idx[start + n_test :]])
    return train, test


def moving_block_bootstrap(n: int, block_length: int, rng: np.random.Generator) -> NDArray[np.intp]:
    """Row indices of one moving-block bootstrap resample of ``n`` time-ordered samples.

    Blocks of ``block_length`` consecutive rows start at uniformly drawn positions
    and are concatenated until ``n`` rows are drawn (Kuensch 1989). Choose a block
    length of several correlation times of the residual.
    """
    if not 1 <= block_length <= n:
        raise ValueError(f"block_length must be in [1, n={n}], got {block_length}")
    n_draw = -(-n // block_length)
    starts = rng.integers(0, n - block_length + 1, size=n_draw)
    idx = (starts[:, None] + np.arange(block_length)[None, :]).ravel()
    return idx[:n]


def block_spread(per_block: Sequence[float], values: Sequence[float]) -> tuple[float, float]:
    """``(SE of the mean block gain, jackknife SE of the parameter)`` over the blocks:
    the block gains' spread over their number's root (inf below two), and
    ``sqrt((m - 1) / m sum (v - mean)^2)`` of the per-block parameters (NaN below two)."""
    g = np.asarray(per_block, dtype=float)
    se = float(np.std(g, ddof=1) / math.sqrt(g.size)) if g.size > 1 else math.inf
    v = np.asarray(values, dtype=float)
    jack = (
        float(np.sqrt((v.size - 1) / v.size * np.sum((v - v.mean()) ** 2)))
        if v.size > 1
        else math.nan
    )
    return se, jack


def critical_t(n_blocks: int, alpha: float) -> float:
    """One-sided critical value of a mean over ``n_blocks`` block gains at level
    ``alpha``: Student's t with ``n_blocks - 1`` degrees of freedom (inf below two)."""
    from scipy import stats

    return float(stats.t.ppf(1.0 - alpha, n_blocks - 1)) if n_blocks >= 2 else math.inf
