"""The lazy distance matrix of the clustering (:class:`Distances`): every block read in any
order equals the dense matrix, a block read again computes nothing, rows are computed
CHUNK at a time; and the window clusterer's positions and repeated commits."""

from __future__ import annotations

import numpy as np
import pytest

from streamreen_face.match.clustering import Distances, WindowClusterer, temporal_clusters


def absolute(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) |a - b| of 1-D descriptors."""
    return np.abs(a[:, None, 0] - b[None, :, 0])


class Recording:
    """A distance that records the (rows, columns) of every call, descriptors being their index."""

    def __init__(self) -> None:
        self.calls: list[tuple[list[int], list[int]]] = []

    def __call__(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        self.calls.append(([int(v) for v in a[:, 0]], [int(v) for v in b[:, 0]]))
        return absolute(a, b)


def lazy_of(values: np.ndarray, distance=absolute) -> Distances:
    lazy = Distances(distance)
    for v in values:
        lazy.append(np.array([v]))
    return lazy


def dense(values: np.ndarray) -> np.ndarray:
    return np.abs(values[:, None] - values[None, :])


def test_a_block_behind_rows_already_known_is_completed():
    """Rows 16 .. 31 known to the end, the rows before and after them not: block(0, 40) fills both."""
    x = np.arange(40, dtype=np.float64)
    lazy = lazy_of(x)
    assert np.array_equal(lazy.block(16, 18), dense(x)[16:18, 16:18])
    assert np.array_equal(lazy.block(0, 40), dense(x))


@pytest.mark.parametrize("seed", range(4))
def test_blocks_read_in_any_order_equal_the_dense_matrix(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 10, 90).round(3)
    lazy, full = lazy_of(x), dense(x)
    for _ in range(40):
        a = int(rng.integers(0, 89))
        b = int(rng.integers(a + 1, 91))
        block = lazy.block(a, b)
        assert block.shape == (b - a, b - a) and block.dtype == np.float64
        assert np.allclose(block, full[a:b, a:b], atol=1e-5), (a, b)


@pytest.mark.parametrize("seed", range(4))
def test_a_block_read_again_computes_nothing(seed: int) -> None:
    rng = np.random.default_rng(seed)
    distance = Recording()
    lazy = lazy_of(np.arange(70, dtype=np.float64), distance)
    reads = [(16, 18), (0, 32), (0, 32), (30, 70), (5, 50)] + [
        (a, a + int(rng.integers(2, 40))) for a in rng.integers(0, 30, 20)]
    for a, b in reads:
        lazy.block(a, b)
        before = len(distance.calls)
        again = lazy.block(a, b)
        assert len(distance.calls) == before, (a, b)  # kept
        assert np.array_equal(again, dense(np.arange(70.0))[a:b, a:b])


def test_a_block_known_before_more_frames_came_is_not_computed_again() -> None:
    """As in a live window: the whole sequence read, frames appended, the same block read."""
    distance = Recording()
    lazy = lazy_of(np.arange(32, dtype=np.float64), distance)
    for n in (32, 33, 40, 60):
        while len(lazy) < n:
            lazy.append(np.array([float(len(lazy))]))
        lazy.block(0, 32)
        before = len(distance.calls)
        assert np.array_equal(lazy.block(0, 32), dense(np.arange(32.0)))
        assert np.array_equal(lazy.block(5, 31), dense(np.arange(5.0, 31.0)))
        assert len(distance.calls) == before, n
    assert len(distance.calls) == 2  # rows 0 .. 15 and 16 .. 30, once


def test_rows_are_computed_chunk_at_a_time_and_no_distance_twice():
    distance = Recording()
    n = 40
    lazy = lazy_of(np.arange(n, dtype=np.float64), distance)
    lazy.block(0, 2)  # one row needed: a whole chunk of rows is computed, to at least CHUNK columns
    assert len(distance.calls) == 1
    rows, columns = distance.calls[0]
    assert rows == list(range(Distances.CHUNK)) and len(columns) >= Distances.CHUNK
    lazy.block(0, n)  # the rest, one chunk of rows at a time
    assert all(len(r) <= Distances.CHUNK for r, _ in distance.calls)
    computed = [(i, j) for r, c in distance.calls for i in r for j in c if j > i]
    assert len(computed) == len(set(computed)) == n * (n - 1) // 2  # every pair once


def test_a_block_wider_than_a_chunk_computes_the_rows_it_reads() -> None:
    """block(0, 40) reads rows 0 .. 38 (row 39 has no column inside it): those, in chunks."""
    distance = Recording()
    lazy = lazy_of(np.arange(60, dtype=np.float64), distance)
    lazy.block(0, 40)
    assert [r for r, _ in distance.calls] == [list(range(0, 16)), list(range(16, 32)), list(range(32, 39))]


def test_a_tie_between_the_merged_and_the_larger_variance_does_not_merge():
    """"Below the larger of the two variances" is strict: {0, 1} and {2, 3} merged have
    variance 1, exactly that of {2, 3}, so they stay apart."""
    d = np.zeros((4, 4))
    for (i, j), v in {(0, 1): 1, (2, 3): 2, (0, 2): 2, (0, 3): 2, (1, 2): 3, (1, 3): 2}.items():
        d[i, j] = d[j, i] = v
    assert d.var() == d[2:, 2:].var() == 1.0
    assert temporal_clusters(d) == [(0, 1), (2, 3)]
    d[1, 3] = d[3, 1] = 1.5  # a little closer: the merged variance falls below 1
    assert d.var() < 1.0 and temporal_clusters(d) == [(0, 3)]


def test_the_first_frame_pushed_without_a_position_is_at_position_0():
    clusterer = WindowClusterer(3, absolute)
    assert clusterer.push(np.array([0.0])) == []
    assert clusterer.push(np.array([9.0]), 2) == [(0, 1)]  # positions 0 .. 2 fill a window of 3: one cluster fills it


def test_a_wide_gap_commits_in_several_rounds_and_keeps_every_round():
    """Frames at positions 0, 1, 2 and 10 in a window of 4: the cut leaves (2, 3), which still
    spans 9 positions and is committed too, in the same push."""
    clusterer = WindowClusterer(4, absolute)
    assert [clusterer.push(np.array([v]), p) for v, p in ((0.0, 0), (0.1, 1), (5.0, 2))] == [[], [], []]
    committed = clusterer.push(np.array([5.1]), 10)
    assert committed == [(0, 1), (2, 3)]
    assert clusterer.flush() == []
