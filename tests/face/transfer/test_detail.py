"""The user's fine detail matched to the actor's picture (``composite(..., detail=)``)."""

import cv2
import numpy as np

from streamreen_face.layout import inter_ocular
import streamreen_face.transfer.composite as composite_module
from streamreen_face.transfer.composite import composite, detail_bands, matched_detail
from streamreen_face.transfer.region import feature_mask, replaced_region, shading_weights, skin_likelihood

from .test_region import box_of_face

MOLE = 60  # grey levels darker than the skin round it


def grainy(image, seed=3, level=10.0):
    """(h, w, 3) uint8: ``image`` with a camera's grain, ``level`` grey levels, a little soft."""
    noise = np.random.default_rng(seed).normal(0, level, image.shape[:2]).astype(np.float32)
    noise = cv2.GaussianBlur(noise, (0, 0), 0.7)[..., None] * 1.6
    return np.clip(image + noise, 0, 255).astype(np.uint8)


def soft(image):
    """(h, w, 3) uint8: ``image`` as a softer, compressed video gives it, in warmer light."""
    blurred = cv2.GaussianBlur(image, (0, 0), 2.5).astype(np.float32)
    return np.clip(blurred * (0.92, 0.85, 0.8), 0, 255).astype(np.uint8)


def transfer_of(user, actor, points):
    shape = actor.shape[:2]
    return {"box": (0, 0, shape[1], shape[0]), "image": user, "seam": replaced_region(actor, user, np.ones(shape, bool), points, points),
            "skin": (skin_likelihood(user, points), skin_likelihood(actor, points)),
            "shade": (shading_weights(user, points), shading_weights(actor, points)), "scale": float(inter_ocular(points))}


def skin_detail(image, zone):
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(np.float32)
    return float(np.sqrt(np.mean((grey - cv2.GaussianBlur(grey, (0, 0), 4.0))[zone] ** 2)))


def inner_skin(points, shape, transfer):
    iod = float(inter_ocular(points))
    seam = cv2.erode(transfer["seam"].astype(np.uint8), np.ones((9, 9), np.uint8)) > 0
    return seam & (feature_mask(points, shape, grow=0.15) == 0) & (np.arange(shape[0])[:, None] > points[27, 1] + 0.1 * iod)


def details(actor, user, points):
    """(the actor's fine detail, the result's as it is, the result's matched) on the inner
    skin, and the two results."""
    transfer = transfer_of(user, actor, points)
    zone = inner_skin(points, actor.shape[:2], transfer)
    as_is, matched = (composite(actor, transfer, detail=share) for share in (0.0, 1.0))
    return (skin_detail(actor, zone), skin_detail(as_is, zone), skin_detail(matched, zone)), (as_is, matched)


def test_a_soft_users_face_gets_the_grain_and_sharpness_of_a_grainy_actor():
    """A user from a soft video on a grainy actor: as it is, the face's skin has under half of
    the actor's fine detail; matched, it has more than 70% of it (the user's own detail is
    amplified at most twice, and the actor's grain makes up only the two finest bands), and
    no more than the actor's; the user's features are sharpened with it."""
    face, points = box_of_face()
    (want, before, after), (as_is, matched) = details(grainy(face), soft(face), points)
    assert before < 0.5 * want
    assert 0.7 * want < after < 1.05 * want
    eyes = feature_mask(points, face.shape[:2], grow=0.0) > 0
    edges = lambda im: np.abs(cv2.Laplacian(cv2.cvtColor(im, cv2.COLOR_RGB2GRAY).astype(np.float32), cv2.CV_32F))[eyes].mean()  # noqa: E731
    assert edges(matched) > 1.3 * edges(as_is)


def test_the_actors_mole_does_not_come_along_with_the_grain():
    """The grain is the actor's detail on the pixels both faces call skin, soft-clipped at
    twice its spread: a mole 60 grey levels dark on the actor's cheek, well inside the seam,
    changes the result there by less than a tenth of that, with a grain of 3 grey levels
    (the footage's is 1-3)."""
    face, points = box_of_face()
    actor, user = grainy(face, level=3.0), soft(face)
    iod = float(inter_ocular(points))
    x, y = np.round(points[31] + (0.3 * iod, 0.25 * iod)).astype(int)
    marked = actor.copy()
    cv2.circle(marked, (x, y), max(2, round(0.025 * iod)), tuple(int(c) - MOLE for c in actor[y, x]), -1)
    grey = lambda im: cv2.cvtColor(im, cv2.COLOR_RGB2GRAY).astype(np.float32)  # noqa: E731
    assert transfer_of(user, marked, points)["seam"][y, x]
    without, with_mole = (grey(composite(a, transfer_of(user, a, points), detail=1.0)) for a in (actor, marked))
    assert np.abs(without - with_mole)[y - 4:y + 5, x - 4:x + 5].max() < MOLE / 10


def test_a_user_sharper_than_the_actor_is_left_as_it_is():
    face, points = box_of_face()
    (want, before, after), (as_is, matched) = details(soft(face), grainy(face), points)
    assert before > 2 * want
    assert np.abs(as_is.astype(int) - matched.astype(int)).max() <= 1


def test_the_bands_add_up_to_the_picture_less_its_widest_blur():
    x = np.random.default_rng(0).normal(0, 10, (40, 50, 3)).astype(np.float32)
    bands = detail_bands(x)
    assert len(bands) == 3
    rest = cv2.GaussianBlur(x, (0, 0), 4.0, borderType=cv2.BORDER_REFLECT)
    assert np.abs(sum(bands) + rest - x).max() < 0.05  # the Gaussians compose to the widest one


def test_no_skin_to_compare_leaves_the_guide_as_it_is():
    x = np.random.default_rng(1).normal(0, 10, (20, 20, 3)).astype(np.float32)
    none = np.zeros((20, 20), np.float32)
    assert matched_detail(x, 2 * x, none, np.ones_like(none)) is x


def test_only_edges_are_amplified_not_the_users_noise(monkeypatch):
    """A soft user's skin carries its video's weak noise and one strong edge, on a grainy
    actor (the grain left out here): the edge is sharpened by half at least; the noise, no
    stronger than the skin's own spread, gains under a quarter in the 2-4 px band (1.11
    times) where an unsharp mask without the threshold raises it 1.67 times."""
    monkeypatch.setattr(composite_module, "DETAIL_GRAIN_BANDS", 0)
    rng = np.random.default_rng(5)
    h, w = 120, 160
    guide = np.full((h, w, 3), 50.0, np.float32) + cv2.GaussianBlur(rng.normal(0, 0.3, (h, w)).astype(np.float32), (0, 0), 1.5)[..., None]
    guide[:, w // 2 + 20:] += 8.0  # an edge, in the other half
    guide = cv2.GaussianBlur(guide, (0, 0), 1.0)
    fixed = 50 + cv2.GaussianBlur(rng.normal(0, 6, (h, w, 3)).astype(np.float32), (0, 0), 1.5)
    skin = np.ones((h, w), np.float32)
    skin[:, w // 2:] = 0  # the edge's half is not skin, as a feature is not
    out = matched_detail(guide, fixed, skin, np.ones_like(skin))
    band = lambda x: detail_bands(x)[2]  # noqa: E731
    flat = (slice(20, h - 20), slice(20, w // 2))
    assert band(out)[flat].std() < 1.25 * band(guide)[flat].std()
    edge = (slice(20, h - 20), slice(w // 2 + 14, w // 2 + 26))
    assert np.abs(band(out)[edge]).max() > 1.5 * np.abs(band(guide)[edge]).max()
