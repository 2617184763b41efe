"""The multiband compositor's pure parts with exact answers: the spread test's bound, the
two-pass weighted statistics, the gain's limits, the pyramid's depth and the inward masks
against their OpenCV construction."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from streamreen_face.transfer.multiband import inward_masks, match_statistics, pyramid_levels, weighted_stats, within_spread


def test_within_spread_includes_its_bound() -> None:
    """A value exactly ``trim`` deviations from the mean is within; one beyond is not."""
    mean, std = np.array([10.0, 0.0]), np.array([0.5, 2.0])
    values = np.float32([[11.5, 6.0], [8.5, -6.0], [11.5001, 0.0], [10.0, 6.01]])
    np.testing.assert_array_equal(within_spread(values, mean, std), [True, True, False, False])
    np.testing.assert_array_equal(within_spread(values, mean, std, trim=2.0), [False, False, False, False])


def weighted(values: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted mean and standard deviation per channel (float64)."""
    mean = (weights[:, None] * values).sum(0) / weights.sum()
    return mean, np.sqrt((weights[:, None] * (values - mean) ** 2).sum(0) / weights.sum())


def test_statistics_of_inliers_are_the_weighted_figures() -> None:
    """No pixel beyond three deviations: the weighted mean and deviation, zero weights left
    out, also for a spread far under one level."""
    rng = np.random.default_rng(14)
    values = rng.uniform(-1, 1, (20, 30, 2)).astype(np.float32) * (1.0, 0.01) + (50.0, 7.0)
    weights = rng.uniform(0, 1, (20, 30)).astype(np.float32)
    weights[:5] = 0
    values[:5] = 1000.0  # not counted
    mean, std = weighted_stats(values, weights)
    expected_mean, expected_std = weighted(values[5:].reshape(-1, 2).astype(np.float64), weights[5:].ravel().astype(np.float64))
    np.testing.assert_allclose(mean, expected_mean, rtol=1e-5)
    np.testing.assert_allclose(std, expected_std, rtol=1e-3)


@pytest.mark.parametrize("trim, brow", [(3.0, True), (1.5, False)])
def test_statistics_are_taken_again_without_the_outliers(trim: float, brow: bool) -> None:
    """Pixels beyond ``trim`` deviations of the first figures are left out of the second:
    a few far from the skin's colour (a dark brow), or with a tight trim the tails."""
    rng = np.random.default_rng(15)
    values = rng.normal(100.0, 5.0, (400, 1, 1)).astype(np.float32)
    if brow:
        values[:4] = 250.0
    weights = np.ones((400, 1), np.float32)
    first_mean, first_std = weighted(values.reshape(-1, 1).astype(np.float64), weights.ravel().astype(np.float64))
    keep = np.abs(values.reshape(-1) - first_mean[0]) <= trim * first_std[0]
    assert 4 <= (~keep).sum() < 100
    mean, std = weighted_stats(values, weights, trim)
    expected_mean, expected_std = weighted(values.reshape(-1, 1)[keep].astype(np.float64), weights.ravel()[keep].astype(np.float64))
    np.testing.assert_allclose(mean, expected_mean, rtol=1e-5)
    np.testing.assert_allclose(std, expected_std, rtol=1e-3)


def test_statistics_with_no_inlier_are_the_first_figures() -> None:
    """Two clusters and a trim too tight for either: the first pass's figures stay."""
    values = np.float32([[-1.0], [1.0]] * 50).reshape(10, 10, 1)
    mean, std = weighted_stats(values, np.ones((10, 10), np.float32), trim=0.5)
    np.testing.assert_allclose(mean, [0.0], atol=1e-6)
    np.testing.assert_allclose(std, [1.0], atol=1e-6)


@pytest.mark.parametrize("spread, gain", [(3.0, 1.25), (0.5, 0.8), (1.1, 1.1)])
def test_the_gain_is_held_to_its_limits(spread: float, gain: float) -> None:
    """The source takes the target's mean, and its spread times the ratio of spreads held
    to [0.8, 1.25]; float32 out."""
    rng = np.random.default_rng(16)
    source = rng.uniform(-1, 1, (30, 30, 1)).astype(np.float32)  # nothing beyond 3 deviations
    source = (source - source.mean()) / source.std()
    target = (source * spread + 40.0).astype(np.float32)
    ones = np.ones((30, 30), np.float32)
    moved, (mean_t, std_t) = match_statistics(source, ones, target, ones)
    assert moved.dtype == np.float32
    np.testing.assert_allclose(moved, source * gain + 40.0, atol=1e-3)
    np.testing.assert_allclose((mean_t, std_t), ([40.0], [spread]), rtol=1e-4)


@pytest.mark.parametrize("shape, reach, levels", [
    ((64, 64), 100.0, 3),   # the 8 px floor: 64 / 8 = 2 ** 3
    ((72, 300), 100.0, 3),  # the shorter side decides
    ((400, 400), 20.0, 5),  # 2 ** 5 >= 20
    ((400, 400), 1.5, 1),   # at least once
    ((16, 16), 100.0, 1),   # at least once, even under the floor
    ((600, 600), 64.0, 6),  # 2 ** 6 = 64 exactly
])
def test_the_pyramids_depth(shape: tuple[int, int], reach: float, levels: int) -> None:
    """Halved until 2 ** levels >= reach, at least once, never under 8 px a side."""
    assert pyramid_levels(shape, reach) == levels


def test_the_inward_masks_ramp_from_the_boundary() -> None:
    """Level 0: the distance inside the region (OpenCV's 3 x 3 L2 estimate) over the width,
    clipped to [0, 1]; level k: that ramp for its own width, area-averaged to the
    pyramid's size; float32; a width under a pixel is a steep ramp, not a flat one."""
    region = np.zeros((45, 62), bool)
    region[5:40, 8:55] = True
    region[20:25, 55:62] = True
    widths = [0.5, 4.0, 9.0]
    masks = inward_masks(region, widths)
    inside = cv2.distanceTransform(region.astype(np.uint8), cv2.DIST_L2, 3)
    shapes = [(45, 62), (23, 31), (12, 16)]
    for mask, width, shape in zip(masks, widths, shapes):
        assert mask.dtype == np.float32 and mask.shape == shape
        ramp = np.clip(inside / width, 0, 1).astype(np.float32)
        expected = ramp if shape == (45, 62) else cv2.resize(ramp, (shape[1], shape[0]), interpolation=cv2.INTER_AREA)
        np.testing.assert_allclose(mask, expected, atol=1e-6)
    assert masks[0][region].min() == 1.0 and masks[0][~region].max() == 0.0
