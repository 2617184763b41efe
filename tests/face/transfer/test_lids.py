"""The reenacted eyes shut where the actor's shut, with the actor's lash line (transfer/lids.py)."""

import cv2
import numpy as np
import pytest

from streamreen_face.layout import LEFT_EYE, RIGHT_EYE, inter_ocular
from streamreen_face.transfer.face import transfer_face
from streamreen_face.transfer.lids import LID_PAIRS, OPEN_AT, SHUT_AT, UPPER_LIDS, eye_closures, lash_factor, shut_lids

from ..synthetic import portrait, portrait_landmarks
from .test_mouth import _reference


def _with_lid_gap(points: np.ndarray, right: float, left: float) -> np.ndarray:
    """The portrait's landmarks with each eye's lids ``right`` / ``left`` inter-ocular
    distances apart about their midpoints."""
    lm = np.asarray(points, np.float32).copy()
    iod = float(inter_ocular(lm))
    for pairs, gap in zip(LID_PAIRS, (right, left)):
        for up, low in pairs:
            mid = (lm[up] + lm[low]) / 2
            lm[up], lm[low] = mid - (0, gap * iod / 2), mid + (0, gap * iod / 2)
    return lm


def _lid_gap(points: np.ndarray, eye: int) -> float:
    return float(np.mean([np.linalg.norm(points[u] - points[low]) for u, low in LID_PAIRS[eye]]))


def test_each_eye_closes_on_its_own_without_a_step():
    lm = portrait_landmarks()
    gaps = np.linspace(0.0, 0.12, 241)
    right = np.array([eye_closures(_with_lid_gap(lm, g, 0.1))[0] for g in gaps])
    assert np.all(right[gaps <= SHUT_AT] > 1 - 1e-9) and np.all(right[gaps >= OPEN_AT] < 1e-9)
    assert np.all(np.diff(right) <= 1e-9) and np.abs(np.diff(right)).max() < 0.03
    assert eye_closures(_with_lid_gap(lm, 0.0, 0.1)) == pytest.approx((1.0, 0.0))  # a wink
    assert eye_closures(_with_lid_gap(lm, 0.1, 0.0)) == pytest.approx((0.0, 1.0))


@pytest.mark.parametrize("closures", [(0.0, 0.0), (1.0, 0.0), (0.5, 1.0)])
def test_the_lids_close_about_their_own_midpoints(closures):
    user = _with_lid_gap(portrait_landmarks(), 0.12, 0.1)
    out = shut_lids(user, closures)
    for eye, c in enumerate(closures):
        assert _lid_gap(out, eye) == pytest.approx(max(_lid_gap(user, eye) * (1 - c), 1e-3), abs=1e-3)
        for up, low in LID_PAIRS[eye]:
            np.testing.assert_allclose((out[up] + out[low]) / 2, (user[up] + user[low]) / 2, atol=1e-4)
    lids = [i for pairs in LID_PAIRS for pair in pairs for i in pair]
    others = np.setdiff1d(np.arange(68), lids)
    np.testing.assert_array_equal(out[others], user[others])


def test_the_lash_line_is_the_actors_dark_line_along_each_shut_upper_lid():
    lm = portrait_landmarks()
    picture = np.full((512, 512, 3), 150, np.uint8)
    for lid in UPPER_LIDS:
        cv2.polylines(picture, [np.round(lm[list(lid)]).astype(np.int32)], False, (50, 50, 50), 1)
    reach = np.ones((512, 512), bool)
    assert lash_factor(picture, reach, lm, (0.0, 0.0)) is None
    wink = lash_factor(picture, reach, lm, (1.0, 0.0))
    on_right, on_left = (tuple(np.round(lm[i]).astype(int)[::-1]) for i in (38, 44))
    assert wink[on_right] < 0.7 and wink[on_left] == 1.0  # only the shut eye gets it
    assert wink.max() <= 1.0 and np.all(wink[np.round(lm[57]).astype(int)[1], :] == 1.0)  # not at the mouth


def test_a_shut_actor_shows_none_of_an_open_users_eyes():
    """The user's only frame has open eyes (irises painted blue, a colour the portrait has
    nowhere); the actor's are shut. With eyelids=actor no iris reaches the picture; with
    eyelids=paper the shape transfer keeps a third of the opening and the irises show."""
    image = portrait()
    user_lm = _with_lid_gap(portrait_landmarks(), 0.14, 0.14)
    user = image.copy()
    for eye in (RIGHT_EYE, LEFT_EYE):
        opening = cv2.fillPoly(np.zeros(image.shape[:2], np.uint8), [np.round(user_lm[eye]).astype(np.int32)], 1)
        user[cv2.erode(opening, np.ones((3, 3), np.uint8)) > 0] = (40, 60, 255)
    actor = _with_lid_gap(portrait_landmarks(), 0.0, 0.0)
    reference = _reference(user_lm, image.shape[:2])
    blue = {}
    for eyelids in ("actor", "paper"):
        reenacted, transfer = transfer_face(image, actor, actor, [(user_lm, user, 1.0)], reference, 0.65, "paper", eyelids=eyelids)
        pixels = transfer["image"].reshape(-1, 3).astype(int)
        blue[eyelids] = int((pixels[:, 2] - pixels[:, :2].max(1) > 60).sum())
    assert blue["actor"] == 0
    assert blue["paper"] > 20
