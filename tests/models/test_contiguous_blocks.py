"""Contiguous time blocks of the forced-oscillation fits (models/blocks.contiguous_blocks)."""

from __future__ import annotations

import numpy as np
import pytest

from rollpipe.models.blocks import block_labels, contiguous_blocks


@pytest.mark.parametrize("n", [0, 1, 3, 10, 11, 97, 1000, 4001])
@pytest.mark.parametrize("n_blocks", [1, 2, 3, 4, 5, 7, 12])
def test_contiguous_blocks_is_the_array_split_partition(n, n_blocks):
    got = contiguous_blocks(n, n_blocks)
    want = np.array_split(np.arange(n), n_blocks)
    assert len(got) == len(want) == n_blocks
    for g, w in zip(got, want, strict=True):
        assert g.dtype == np.intp
        np.testing.assert_array_equal(g, w)


def test_contiguous_blocks_differ_from_block_labels():
    # block_labels spreads the longer blocks evenly, contiguous_blocks puts them first
    sizes = [b.size for b in contiguous_blocks(10, 4)]
    assert sizes == [3, 3, 2, 2]
    assert np.bincount(block_labels(10, 4)).tolist() == [3, 2, 3, 2]
    with pytest.raises(ValueError):
        contiguous_blocks(5, 0)
