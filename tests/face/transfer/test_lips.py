"""The reenacted lips follow the actor's gap, and a closing mouth shows no teeth (transfer/lips.py)."""

import cv2
import numpy as np
import pytest

from streamreen_face.layout import INNER_LIPS, inter_ocular
from streamreen_face.transfer.face import transfer_face
from streamreen_face.transfer.lips import (CLOSED_AT, LIP_PAIRS, OPEN_AT, OUTER_OF, closure, crease_factor,
                                           follow_actor, lip_gap, onto_lips, teeth_shown)
from streamreen_face.transfer.masks import hull_mask

from ..synthetic import portrait, portrait_landmarks
from .test_mouth import _reference


def _with_gap(points: np.ndarray, iods: float) -> np.ndarray:
    """The portrait's landmarks with the inner lips ``iods`` inter-ocular distances apart
    (their midpoints where they are)."""
    lm = np.asarray(points, np.float32).copy()
    mid = (lm[LIP_PAIRS[:, 0]] + lm[LIP_PAIRS[:, 1]]) / 2
    half = iods * float(inter_ocular(lm)) / 2
    lm[LIP_PAIRS[:, 0]], lm[LIP_PAIRS[:, 1]] = mid - (0, half), mid + (0, half)
    return lm


def _dropped_jaw(points: np.ndarray, gap: float, thickness: float = 4.0) -> np.ndarray:
    """(68, 2) landmarks whose lips are each ``thickness`` px thick (the inner lips that far
    inside the outer ones), with the lower lip and the chin (jaw 5-11) then ``gap`` px
    lower: a mouth opened as a jaw opens it."""
    lm = np.asarray(points, np.float32).copy()
    for inner, outer in OUTER_OF.items():
        lm[inner] = lm[outer] + {60: (thickness, 0.0), 64: (-thickness, 0.0)}.get(inner, (0.0, thickness if inner < 64 else -thickness))
    lm[np.r_[5:12, 55:60, 65:68], 1] += gap
    return lm


def test_closure_runs_from_open_to_shut_without_a_step():
    lm = portrait_landmarks()
    gaps = np.linspace(0.0, 0.1, 201)
    c = np.array([closure(_with_gap(lm, g)) for g in gaps])
    assert np.all(c[gaps <= CLOSED_AT] == pytest.approx(1.0)) and np.all(c[gaps >= OPEN_AT] < 1e-9)
    assert np.all(np.diff(c) <= 1e-9)  # never reopens as the gap shrinks
    assert np.abs(np.diff(c)).max() < 0.03  # a 0.0005 iod change moves it by little: no snap


@pytest.mark.parametrize("actor_gap", [0.0, 0.01, 0.045, 0.08, 0.2])
def test_the_reenacted_lips_take_the_actors_gap_about_their_own_midpoints(actor_gap):
    user = _with_gap(portrait_landmarks(), 0.3) + (3.0, -2.0)  # wide open, elsewhere
    actor = _with_gap(portrait_landmarks(), actor_gap)
    out = follow_actor(user, actor)
    np.testing.assert_allclose((out[LIP_PAIRS[:, 0]] + out[LIP_PAIRS[:, 1]]) / 2,
                               (user[LIP_PAIRS[:, 0]] + user[LIP_PAIRS[:, 1]]) / 2, atol=1e-4)
    wanted = actor_gap * float(inter_ocular(actor)) * (1 - closure(actor))
    assert lip_gap(out) == pytest.approx(max(wanted, 1e-3), abs=1e-3)
    others = np.setdiff1d(np.arange(68), LIP_PAIRS.ravel())
    np.testing.assert_array_equal(out[others], user[others])
    assert lip_gap(out) > 0  # lips that meet keep a sliver, so every triangle has an inverse


def test_a_closing_sources_inner_lips_are_pulled_onto_its_lips():
    source = _with_gap(portrait_landmarks(), 0.3)
    assert np.array_equal(onto_lips(source, lip_gap(source)), source)  # not closing: untouched
    assert np.array_equal(onto_lips(source, 2 * lip_gap(source)), source)  # opening: untouched
    shut = onto_lips(source, 0.0, pull=0.25)
    for inner, outer in OUTER_OF.items():
        np.testing.assert_allclose(shut[inner], source[inner] + 0.25 * (source[outer] - source[inner]), atol=1e-4)
    half = onto_lips(source, lip_gap(source) / 2, pull=0.25)
    for inner, outer in OUTER_OF.items():
        np.testing.assert_allclose(half[inner], source[inner] + 0.125 * (source[outer] - source[inner]), atol=1e-4)
    keep = [i for i in range(68) if i not in OUTER_OF]
    np.testing.assert_array_equal(shut[keep], source[keep])


def test_the_crease_is_the_actors_dark_line_along_the_upper_inner_lip():
    lm = portrait_landmarks()
    picture = np.full((512, 512, 3), 150, np.uint8)
    line = np.round(lm[[60, 61, 62, 63, 64]]).astype(np.int32)
    cv2.polylines(picture, [line], False, (60, 60, 60), 1)
    picture[10:14, 10:200] = 40  # a dark line far from the lips is not a crease
    reach = np.ones((512, 512), bool)
    assert crease_factor(picture, reach, lm, 0.0) is None
    full, half = crease_factor(picture, reach, lm, 1.0), crease_factor(picture, reach, lm, 0.5)
    on = tuple(np.round(lm[62]).astype(int)[::-1])
    assert full[on] < 0.7 and half[on] == pytest.approx(1 - (1 - full[on]) / 2, abs=1e-5)
    assert full.max() <= 1.0 and np.all(full[5:20, 5:205] == 1.0)
    assert np.all(full[np.round(lm[8]).astype(int)[1], :] == 1.0)  # nothing at the chin
    lips_only = np.zeros((512, 512), bool)
    lips_only[int(lm[62, 1]) - 6 : int(lm[62, 1]) + 7, :] = True
    edge = crease_factor(picture, lips_only, lm, 1.0)
    assert edge[on] == pytest.approx(full[on], abs=0.05)  # what the warp did not reach is not dark surroundings
    assert np.all(edge[~lips_only] == 1.0)


def test_a_closing_mouth_shows_none_of_the_sources_teeth():
    """The user's only frame has its mouth open over teeth (painted bright green, a colour the
    portrait has nowhere); the actor's is shut. With lips=actor the reenacted lips meet and
    no tooth reaches the picture; with lips=paper the shape transfer keeps a third of the
    gap open and the teeth show."""
    image = portrait()
    user_lm = _dropped_jaw(portrait_landmarks(), 10.0)
    user = image.copy()
    teeth = cv2.erode(cv2.fillPoly(np.zeros(image.shape[:2], np.uint8), [np.round(user_lm[INNER_LIPS]).astype(np.int32)], 1), np.ones((3, 3), np.uint8)) > 0
    user[teeth] = (220, 255, 220)  # bright, as teeth are, and a pixel inside the inner lip line
    assert teeth_shown(user, user_lm) == 1.0
    actor = _with_gap(_dropped_jaw(portrait_landmarks(), 0.0), 0.0)  # lips 4 px thick, shut
    reference = _reference(user_lm, image.shape[:2])
    bright = {}
    for lips in ("actor", "paper"):
        reenacted, transfer = transfer_face(image, actor, actor, [(user_lm, user, 1.0)], reference, 0.65, "paper", lips=lips)
        x0, y0, x1, y1 = transfer["box"]
        mouth = hull_mask(reenacted[48:60] - (x0, y0), (y1 - y0, x1 - x0)) > 0
        pixels = transfer["image"][mouth].astype(int)
        bright[lips] = int((pixels[:, 1] - pixels[:, [0, 2]].max(1) > 20).sum())
        if lips == "actor":
            assert lip_gap(reenacted) < 1.0  # the lips meet
    assert bright["actor"] == 0
    assert bright["paper"] > 20


def test_teeth_are_told_from_a_dark_opening_and_from_lips_that_meet():
    lm = _dropped_jaw(portrait_landmarks(), 10.0)
    picture = np.full((512, 512, 3), 120, np.uint8)  # lips and skin alike
    opening = cv2.fillPoly(np.zeros((512, 512), np.uint8), [np.round(lm[INNER_LIPS]).astype(np.int32)], 1) > 0
    for shade, expected in ((30, 0.0), (120, 0.0), (240, 1.0)):
        picture[opening] = shade
        assert teeth_shown(picture, lm) == pytest.approx(expected, abs=1e-6), shade
    assert teeth_shown(picture, _with_gap(lm, 0.0)) == 0.0  # lips that meet enclose nothing
    assert teeth_shown(picture[:5, :5], lm) == 0.0  # a mouth outside the picture


def test_shut_lips_keep_a_dark_opening_as_their_crease_but_close_over_teeth():
    user = _with_gap(portrait_landmarks(), 0.1)
    actor = _with_gap(portrait_landmarks(), 0.0)
    assert lip_gap(follow_actor(user, actor, teeth=0.0)) == pytest.approx(lip_gap(user), abs=1e-3)
    assert lip_gap(follow_actor(user, actor, teeth=1.0)) < 2e-3
    assert lip_gap(follow_actor(user, actor, teeth=0.5)) == pytest.approx(lip_gap(user) / 2, abs=1e-3)
    wide = _with_gap(portrait_landmarks(), 0.2)
    for teeth in (0.0, 1.0):  # an open actor's gap whatever the source shows
        assert lip_gap(follow_actor(user, wide, teeth)) == pytest.approx(lip_gap(wide), abs=1e-3)
