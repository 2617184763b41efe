"""The closed-form shape transfer's weights and defaults, and the two seam masks built as
their docstrings define them (OpenCV's blur, threshold, hulls and elliptic dilation)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from streamreen_face.align import apply_affine, fit_affine
from streamreen_face.layout import inter_ocular
from streamreen_face.transfer.masks import FEATURE_GROUPS, FEATURES, hull_mask, seam_mask, target_mask
from streamreen_face.transfer.shape_transfer import dissolve_weights, smoothed_target, transfer_shape

from ..synthetic import portrait_landmarks


def shapes() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A target shape and two source shapes that are not affine images of it."""
    target = portrait_landmarks().astype(np.float64)
    rng = np.random.default_rng(11)
    one = target * 0.8 + rng.normal(0, 2.0, target.shape) + (40, -10)
    two = target * 1.1 + rng.normal(0, 2.0, target.shape) - (20, 30)
    return target, one, two


def aligned(shape: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``shape`` through the global affine that best aligns it to ``target``."""
    return apply_affine(fit_affine(shape, target), shape).astype(np.float64)


def test_the_reenacted_shape_is_the_weighted_mean_of_its_two_targets() -> None:
    """x_R = (w_nr T + w_r S) / (w_nr + w_r), S the betas' mix of the aligned sources;
    w_r defaults to 1 - w_nr and w_nr to 0.65; float32 out of float64 in."""
    target, one, two = shapes()
    mixed = 0.3 * aligned(one, target) + 0.7 * aligned(two, target)
    sources = [(one, 0.3), (two, 0.7)]
    default = transfer_shape(target, sources)
    assert default.dtype == np.float32
    np.testing.assert_allclose(default, 0.65 * target + 0.35 * mixed, atol=1e-3)
    np.testing.assert_allclose(transfer_shape(target, sources, 0.2), 0.2 * target + 0.8 * mixed, atol=1e-3)
    weighted = transfer_shape(target, sources, 1.0, 3.0)
    np.testing.assert_allclose(weighted, (1.0 * target + 3.0 * mixed) / 4.0, atol=1e-3)


def test_smoothing_returns_float32() -> None:
    """The smoothed target of float64 shapes is float32, 0.1 / 0.8 / 0.1."""
    target, one, two = shapes()
    out = smoothed_target(one, target, two)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, 0.1 * one + 0.8 * target + 0.1 * two, atol=1e-3)


@pytest.mark.parametrize("t", [0, 3, 5, 9, 14])
def test_the_default_span_is_the_papers_interpolation(t: int) -> None:
    """Without a span, the weights are those of span 1."""
    assert dissolve_weights(t, [2, 5, 11]) == dissolve_weights(t, [2, 5, 11], 1)


def seam_by_definition(points: np.ndarray, shape: tuple[int, int], erode: float, level: float, keep: float) -> np.ndarray:
    """The masks module's construction: the features' hull blurred by a Gaussian of
    max(erode * iod, 0.5) px and thresholded at ``level``, with each feature's hull
    dilated by an ellipse of radius max(round(keep * iod), 1)."""
    iod = float(inter_ocular(points))
    hull = np.zeros(shape, np.uint8)
    cv2.fillConvexPoly(hull, cv2.convexHull(np.round(points[FEATURES]).astype(np.int32)), 1)
    blurred = cv2.GaussianBlur(hull.astype(np.float32), (0, 0), max(erode * iod, 0.5))
    out = (blurred >= level).astype(np.uint8)
    radius = max(int(round(keep * iod)), 1)
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    for group in FEATURE_GROUPS:
        out |= cv2.dilate(hull_mask(points[group], shape), disc)
    return out


@pytest.mark.parametrize("erode, level, keep", [(0.12, 0.6, 0.06), (0.01, 0.6, 0.001), (0.25, 0.4, 0.15)])
def test_the_seam_mask_is_its_definition(erode: float, level: float, keep: float) -> None:
    """Eroded hull and grown features, also below the blur's and the growth's floors."""
    points = portrait_landmarks()
    out = seam_mask(points, (512, 512), erode=erode, level=level, keep=keep)
    np.testing.assert_array_equal(out, seam_by_definition(points, (512, 512), erode, level, keep))


def test_the_seam_masks_defaults_are_the_written_ones() -> None:
    """erode 0.12, level 0.6, keep 0.06 inter-ocular distances."""
    points = portrait_landmarks()
    np.testing.assert_array_equal(seam_mask(points, (512, 512)), seam_mask(points, (512, 512), erode=0.12, level=0.6, keep=0.06))


@pytest.mark.parametrize("shift, grow, pad", [((0, 0), 0.08, 0), ((0, 0), 0.001, 3), ((-195, -95), 0.08, 2), ((250, 360), 0.2, 1)])
def test_the_target_mask_is_its_definition(shift: tuple[int, int], grow: float, pad: int) -> None:
    """The features' hull dilated by an ellipse of radius max(round(grow * iod), 1), over
    its bounding box grown by that radius and ``pad``, clipped to the image (here also at
    its top-left and bottom-right corners)."""
    points = (portrait_landmarks() + np.float32(shift)).astype(np.float32)
    mask, box = target_mask(points, (512, 512), grow, pad)
    g = max(int(round(grow * float(inter_ocular(points)))), 1)
    lo = np.floor(points[FEATURES].min(0)).astype(int) - g - pad
    hi = np.ceil(points[FEATURES].max(0)).astype(int) + g + pad + 1
    expected_box = (max(lo[0], 0), max(lo[1], 0), min(hi[0], 512), min(hi[1], 512))
    assert box == expected_box
    x0, y0, x1, y1 = box
    full = cv2.dilate(hull_mask(points[FEATURES], (512, 512)), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * g + 1, 2 * g + 1)))
    np.testing.assert_array_equal(mask, full[y0:y1, x0:x1])
    assert mask.any() and mask.max() == 1


def test_the_target_masks_defaults_are_the_written_ones() -> None:
    """grow 0.08 inter-ocular distances, no pad."""
    points = portrait_landmarks()
    mask, box = target_mask(points, (512, 512))
    mask_explicit, box_explicit = target_mask(points, (512, 512), 0.08, 0)
    assert box == box_explicit
    np.testing.assert_array_equal(mask, mask_explicit)


@pytest.mark.parametrize("shift", [(700, 0), (0, 700), (-700, 0), (0, -700)])
def test_a_face_outside_the_image_has_an_empty_target_mask(shift: tuple[int, int]) -> None:
    """Beyond any edge: an empty box, and an empty uint8 mask of its size."""
    points = (portrait_landmarks() + np.float32(shift)).astype(np.float32)
    mask, (x0, y0, x1, y1) = target_mask(points, (512, 512))
    assert mask.dtype == np.uint8 and mask.shape == (y1 - y0, x1 - x0) and mask.size == 0
    assert (x0 == x1) != (y0 == y1)  # empty along the axis it left by
