"""The lower lip's outer edge found by colour (transfer/lip_edges.py), on a drawn lip whose
landmarks sit inside it, as dlib's sit inside a full lower lip."""

import cv2
import numpy as np
import pytest

from streamreen_face.layout import inter_ocular
from streamreen_face.transfer.lip_edges import MAX_OUT, MIN_CONTRAST, PARTNERS, lower_lip_edges

from ..synthetic import portrait_landmarks

SKIN = (200, 150, 130)
LIP = (180, 90, 100)


def outward(points: np.ndarray, k: int) -> np.ndarray:
    """(2,) unit vector from landmark ``k``'s inner-lip partner through it."""
    v = points[k] - points[list(PARTNERS[k])].mean(0)
    return v / np.linalg.norm(v)


def drawn_lip(points: np.ndarray, depth: float, size: tuple[int, int] = (512, 512)) -> tuple[np.ndarray, np.ndarray]:
    """A flat skin picture whose lower lip, filled in LIP, reaches ``depth`` px past the
    outer lower-lip landmarks; and the (5, 2) points of its true edge below 55-59."""
    edge = np.array([points[k] + depth * outward(points, k) for k in PARTNERS], np.float32)
    picture = np.full(size + (3,), SKIN, np.uint8)
    lip = np.vstack([points[[54]], edge, points[[48]], points[[60, 67, 66, 65, 64]][::-1]])
    cv2.fillPoly(picture, [np.round(lip * 4).astype(np.int32)], LIP, lineType=cv2.LINE_AA, shift=2)
    return picture, edge


@pytest.mark.parametrize("depth", [0.0, 0.05, 0.15])
def test_the_outer_lower_lip_lands_on_the_lips_edge(depth):
    """``depth``: how far the drawn lip reaches past the landmarks, in inter-ocular distances."""
    points = portrait_landmarks().astype(np.float32)
    picture, edge = drawn_lip(points, depth * float(inter_ocular(points)))
    found = lower_lip_edges(picture, points)
    error = np.linalg.norm(found[list(PARTNERS)] - edge, axis=1)
    assert error.max() < 1.5, f"{error.round(2)} px from the drawn edge"
    others = np.setdiff1d(np.arange(68), list(PARTNERS))
    assert np.array_equal(found[others], points[others])


def test_a_lip_barely_redder_than_the_chin_moves_nothing():
    """Under MIN_CONTRAST of a* between lip and chin, an edge found would be noise."""
    points = portrait_landmarks().astype(np.float32)
    picture, _ = drawn_lip(points, 0.1 * float(inter_ocular(points)))
    faint = np.where((picture == SKIN).all(-1, keepdims=True), picture, np.uint8((200, 142, 134)))  # a* 5 above the skin
    a = cv2.cvtColor(faint, cv2.COLOR_RGB2LAB)[..., 1].astype(float)
    assert 0 < a.max() - a.min() < MIN_CONTRAST
    assert np.array_equal(lower_lip_edges(faint, points), points)


def test_a_lip_beyond_reach_is_not_followed_further():
    """A lip edge beyond MAX_OUT inter-ocular distances (a beard's red, a shadow) is not
    chased: the landmarks stay where dlib put them."""
    points = portrait_landmarks().astype(np.float32)
    picture, _ = drawn_lip(points, (MAX_OUT + 0.05) * float(inter_ocular(points)))
    found = lower_lip_edges(picture, points)
    assert np.abs(found - points).max() == 0
