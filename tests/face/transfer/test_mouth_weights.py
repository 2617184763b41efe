"""The mouth weight's exact figures (transfer/mouth.py): the eye-to-mouth axis, the band at
any scale, the hard step of a squeezed face, the smoothstep between, and the interior mask
against its OpenCV construction."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from streamreen_face.layout import INNER_LIPS, LEFT_EYE, OUTER_LIPS, RIGHT_EYE, inter_ocular
from streamreen_face.transfer.mouth import axis_position, band, landmark_mouth_weights, mouth_interior, mouth_weight_map

from ..synthetic import portrait_landmarks
from .test_mouth import _open_mouth

EYES = np.concatenate([RIGHT_EYE, LEFT_EYE])


def smoothstep(s: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """3 x^2 - 2 x^3 of x = (s - lo) / (hi - lo) clipped to [0, 1]."""
    x = np.clip((s - lo) / (hi - lo), 0, 1)
    return 3 * x**2 - 2 * x**3


@pytest.mark.parametrize("scale", [1.0, 0.01])
def test_the_axis_runs_from_the_eyes_to_the_mouth_at_any_scale(scale: float) -> None:
    """s is 0 at the eye centres' midpoint and 1 at the outer lips' centre, for a face of
    any size (also one whose eyes and mouth lie under a pixel apart)."""
    points = portrait_landmarks().astype(np.float64) * scale + 3.0
    e, m = points[EYES].mean(0), points[OUTER_LIPS].mean(0)
    np.testing.assert_allclose(axis_position(points, np.stack([e, m, 2 * m - e])), [0.0, 1.0, 2.0], atol=1e-9)
    lo, hi = band(points)
    base_lo, base_hi = band(portrait_landmarks())
    assert lo == pytest.approx(base_lo, abs=1e-5) and hi == pytest.approx(base_hi, abs=1e-5)
    assert 0 < lo < hi < 1


def test_the_band_is_the_features_extent_with_a_margin() -> None:
    """lo is the lowest eye landmark's s plus KEEP inter-ocular distances, hi the highest
    outer-lip landmark's s less as much."""
    points = portrait_landmarks().astype(np.float64)
    s = axis_position(points, points)
    margin = 0.06 * float(inter_ocular(points)) / np.linalg.norm(points[OUTER_LIPS].mean(0) - points[EYES].mean(0))
    assert band(points) == pytest.approx((s[EYES].max() + margin, s[OUTER_LIPS].min() - margin), abs=1e-9)


def test_a_squeezed_face_steps_half_way_between_its_eyes_and_lips() -> None:
    """A face flattened so that no band fits: lo = hi, half-way between the lowest eye
    landmark and the highest outer-lip one, and the weights are a step there (float32)."""
    points = portrait_landmarks().astype(np.float64)
    points[:, 1] = points[:, 1] * 0.05
    s = axis_position(points, points)
    lo, hi = band(points)
    assert lo == hi == pytest.approx((s[EYES].max() + s[OUTER_LIPS].min()) / 2, abs=1e-9)
    weights = landmark_mouth_weights(points)
    assert weights.dtype == np.float32
    np.testing.assert_array_equal(weights, (s >= lo).astype(np.float32))
    assert set(np.unique(weights)) == {0.0, 1.0}


def test_the_weight_is_the_smoothstep_across_the_band() -> None:
    """At the landmarks and at every pixel of a box: float32 smoothstep of s over the band."""
    points = portrait_landmarks()
    lo, hi = band(points)
    weights = landmark_mouth_weights(points)
    assert weights.dtype == np.float32
    np.testing.assert_allclose(weights, smoothstep(axis_position(points, points), lo, hi), atol=1e-6)
    box = (150, 60, 300, 200)
    weight_map = mouth_weight_map(points, box)
    assert weight_map.dtype == np.float32 and weight_map.shape == (140, 150)
    ys, xs = np.mgrid[60:200, 150:300]
    expected = smoothstep(axis_position(points, np.stack([xs, ys], -1)), lo, hi)
    np.testing.assert_allclose(weight_map, expected, atol=1e-6)
    assert ((expected > 0.3) & (expected < 0.7)).sum() > 200  # the band's middle is in the box


@pytest.mark.parametrize("feather", [0.012, 0.05, 0.001])
def test_the_interior_is_the_eroded_inner_lips_feathered(feather: float) -> None:
    """The inner lips filled (1/16 px corners), eroded by a 3 x 3 square, blurred by a
    Gaussian of ``feather`` inter-ocular distances (at least half a pixel)."""
    points = _open_mouth(portrait_landmarks(), 10)
    box = (180, 120, 290, 200)
    x0, y0, x1, y1 = box
    mask = np.zeros((y1 - y0, x1 - x0), np.float32)
    corners = np.round((points[INNER_LIPS].astype(np.float64) - (x0, y0)) * 16).astype(np.int32)
    cv2.fillPoly(mask, [corners], 1.0, cv2.LINE_8, 4)
    mask = cv2.erode(mask, np.ones((3, 3), np.uint8))
    sigma = max(feather * float(inter_ocular(points)), 0.5)
    expected = cv2.GaussianBlur(mask, (0, 0), sigma)
    np.testing.assert_allclose(mouth_interior(points, box, feather), expected, atol=1e-6)
    assert expected.max() > 0.9
