"""The user's irises turned to where the actor's look (transfer/irises.py)."""

import cv2
import numpy as np
import pytest

from streamreen_face.layout import LEFT_EYE, RIGHT_EYE
from streamreen_face.match.gaze import iris_positions
from streamreen_face.transfer.irises import MAX_SHIFT, follow_gaze, iris_shifts, turned_irises

from ..synthetic import portrait, portrait_landmarks
from .test_region import box_of_face


def along(image, points):
    """(2,) the irises' positions along the eyes (eye widths)."""
    return iris_positions(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), points)[[0, 2]]


def as_picture(texture):
    return np.clip(texture + 0.5, 0, 255).astype(np.uint8)


def test_shifts_are_the_difference_clipped_and_fade_as_an_eye_shuts():
    user = np.float32([0.0, 0.01, np.nan, 0.0])
    actor = np.float32([-0.5, 0.2, 0.1, 0.0])
    assert iris_shifts(user, actor) == pytest.approx([-MAX_SHIFT, 0.0])  # an eye without a position is left alone
    assert iris_shifts(np.zeros(4), np.float32([0.1, 0, 0.05, 0]), (0.5, 1.0)) == pytest.approx([0.05, 0.0])


@pytest.mark.parametrize("shift", [-0.12, 0.08])
def test_the_irises_move_along_the_eyes_and_nothing_outside_the_lids_moves(shift):
    image, points = box_of_face()
    before = along(image, points)
    turned = as_picture(turned_irises(image.astype(np.float32), points, np.float32([shift, shift])))
    assert along(turned, points) - before == pytest.approx([shift, shift], abs=0.04)
    lids = np.zeros(image.shape[:2], np.uint8)
    for eye in (RIGHT_EYE, LEFT_EYE):
        cv2.fillConvexPoly(lids, np.round(points[eye]).astype(np.int32), 1)
    outside = cv2.dilate(lids, np.ones((5, 5), np.uint8)) == 0
    assert np.array_equal(turned[outside], image[outside])
    corners = np.round(points[[36, 39, 42, 45]]).astype(int)
    assert np.abs(turned[corners[:, 1], corners[:, 0]].astype(int) - image[corners[:, 1], corners[:, 0]]).max() <= 2


def test_a_user_looking_aside_is_turned_to_the_actors_gaze():
    image, points = box_of_face()
    user = turned_irises(image.astype(np.float32), points, np.float32([0.1, 0.1]))  # the user looks aside
    out, shifts = follow_gaze(user, points, image, points)
    assert shifts == pytest.approx([-0.1, -0.1], abs=0.04)
    assert np.abs(along(as_picture(out), points) - along(image, points)).max() < 0.04


def test_no_shift_leaves_the_texture_as_it_is():
    image, points = portrait().astype(np.float32), portrait_landmarks()
    assert turned_irises(image, points, np.zeros(2, np.float32)) is image
