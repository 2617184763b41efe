"""The shapes and dtypes the match functions document: float32 bin weights and appearance
distances, expression vectors of one face or of a batch, and running statistics started
from a prior given as plain integers."""

from __future__ import annotations

import numpy as np
import pytest

from streamreen_face.layout import expression_measures
from streamreen_face.match.distance import DistanceIndex, appearance_distance, bin_weights
from streamreen_face.match.selection import MEASURES, RunningStats, expression_vectors
from streamreen_face.srcdb.features import BINS, REGIONS


def test_bin_weights_are_float32_with_one_weight_per_descriptor_bin() -> None:
    w = bin_weights()
    tiles = sum(rows * cols for _, _, (rows, cols), _ in REGIONS)
    assert w.dtype == np.float32 and w.shape == (tiles * BINS,)
    assert float(w.sum(dtype=np.float64)) == pytest.approx(0.25 * BINS, rel=1e-6)  # region weights sum to 1, x 1/4 per bin


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_distances_are_float32_whatever_the_descriptors_dtype(dtype: type) -> None:
    rng = np.random.default_rng(1)
    w = bin_weights()
    tiles = len(w) // BINS
    a, b = (h / h.sum(1, keepdims=True) * 2 * tiles for h in (rng.uniform(0, 1, (n, len(w))) for n in (3, 70)))
    a, b = a.astype(dtype), b.astype(dtype)  # two histograms of sum 1 a tile, on average
    d = appearance_distance(a, b, w)
    assert d.dtype == np.float32 and d.shape == (3, 70)
    index = DistanceIndex(b, w)
    assert index.query(a, start=5).dtype == np.float32 and index.query(a, start=5).shape == (3, 65)
    assert np.allclose(index.query(a, start=5), d[:, 5:], atol=1e-6)


def test_expression_vectors_of_one_face_and_of_a_batch() -> None:
    rng = np.random.default_rng(2)
    points = rng.uniform(50, 150, (2, 3, 68, 2))
    measures = expression_measures(points)
    batch = expression_vectors(points)
    assert batch.shape == (2, 3, 5)
    for i, name in enumerate(MEASURES):
        assert np.allclose(batch[..., i], measures[name])
    one = expression_vectors(points[1, 2])
    assert one.shape == (5,) and np.allclose(one, batch[1, 2])


def test_running_stats_take_a_prior_of_integers() -> None:
    stats = RunningStats([0, 0, 0, 0, 0], [1, 1, 1, 1, 1], prior_frames=2)
    stats.add(np.full((2, 5), 0.5))
    assert stats.mean == pytest.approx(np.full(5, 0.25))  # (2 x 0 + 2 x 0.5) / 4
    assert stats.spread == pytest.approx(np.full(5, np.sqrt(0.5)))  # (2 x 1 + 0) / 4
