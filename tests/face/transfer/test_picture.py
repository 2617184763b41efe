"""End-to-end on the picture: a drawn user face with known marks (coloured brows, irises, a
lip line) reenacted onto a drawn actor by the per-frame transfer and the compositing.

Each mark is found as the pixels where the result changes when the mark is drawn on the
user (the same transfer with and without it), and must land where the reenacted shape puts
it: within MARK_PX of the same mark drawn at the reenacted landmarks that this file
computes from the paper's formula. The skin either side of the seam must keep the actor's
colour within SKIN_LEVELS, and nothing farther from the seam than the feathering reaches
may change at all.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from streamreen_face.transfer.composite import composite
from streamreen_face.transfer.face import Reference, transfer_face
from streamreen_face.transfer.masks import hull_mask, seam_mask
from streamreen_face.transfer.warp import triangulate, with_ring

from ..synthetic import portrait_landmarks

SIZE = 256
MARK_PX = 1.5
"""How far (px) a mark's centre may land from where the reenacted shape puts it (measured
2026-12-17: at most 1.1 px, the right brow, whose outer end the feathering fades; the
others within 0.6 px)."""
FOUND = 30
"""A pixel belongs to a mark where drawing it changed the result by more than this (sum of
the three channels' 8-bit differences; the marks differ from the skin by 200 to 450)."""
SKIN_LEVELS = 3
"""How far (8-bit levels, any channel) the skin beside the seam may be from the actor's."""
FEATHER = 9.0
USER_SKIN, ACTOR_SKIN = (200, 150, 120), (150, 105, 80)
MARKS = {  # name: (landmarks, colour, how it is drawn)
    "right brow": (np.arange(17, 22), (0, 200, 0), "line"),
    "left brow": (np.arange(22, 27), (0, 0, 220), "line"),
    "right iris": (np.arange(36, 42), (60, 160, 230), "dot"),
    "left iris": (np.arange(42, 48), (255, 220, 0), "dot"),
    "lip line": (np.array([64, 65, 66, 67, 60]), (180, 0, 120), "line"),  # the lower inner lip
}


def draw_mark(image: np.ndarray, shape: np.ndarray, name: str, colour=None) -> np.ndarray:
    """``image`` with mark ``name`` drawn at the landmarks ``shape`` (68, 2)."""
    points, default, how = MARKS[name]
    out = image.copy()
    colour = default if colour is None else colour
    if how == "line":
        cv2.polylines(out, [np.round(shape[points] * 16).astype(np.int32)], False, colour, 3, cv2.LINE_AA, 4)
    else:
        centre = np.round(shape[points].mean(0) * 16).astype(np.int32)
        cv2.circle(out, tuple(int(v) for v in centre), 3 * 16, colour, -1, cv2.LINE_AA, 4)
    return out


def centroid(mask: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(mask)
    return np.array([xs.mean(), ys.mean()])


def fit_affine(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Least-squares (2, 3) affine taking src (N, 2) onto dst (N, 2)."""
    design = np.hstack([src, np.ones((len(src), 1))])
    return np.linalg.lstsq(design, dst, rcond=None)[0].T


def reenacted(actor: np.ndarray, user: np.ndarray, w_nr: float) -> np.ndarray:
    """Paper 6.1 for one frame and one source: w_nr x_T + (1 - w_nr) M x_S, M the affine
    aligning the user's shape to the actor's."""
    m = fit_affine(user, actor)
    return w_nr * actor + (1 - w_nr) * (user @ m[:, :2].T + m[:, 2])


FACE_RING = 1.3
"""The drawn skin reaches past the ring the warp triangulates (1.25): all it warps is skin."""


def face_image(shape: np.ndarray, skin, seed: int) -> np.ndarray:
    """A face of one skin colour (the hull of the shape's ring) on a noisy background."""
    rng = np.random.default_rng(seed)
    image = np.clip(rng.normal(90, 25, (SIZE, SIZE, 3)), 0, 255).astype(np.uint8)
    cv2.fillConvexPoly(image, cv2.convexHull(np.round(with_ring(shape, FACE_RING)).astype(np.int32)), skin)
    return image


class Scene:
    """A user (brows raised, the mouth wider and open) and an actor (the same face turned,
    grown and moved), both 256 x 256."""

    def __init__(self) -> None:
        points = portrait_landmarks().astype(np.float64)
        base = (points - points.mean(0)) * 1.2 + (SIZE / 2, SIZE / 2 + 5)
        user = base.copy()
        user[17:27, 1] -= 6
        mouth = user[48:68].mean(0)
        user[48:68] = mouth + (user[48:68] - mouth) * (1.3, 1.6)
        user[[55, 56, 57, 58, 59, 65, 66, 67], 1] += 8  # the lower lip down
        m = cv2.getRotationMatrix2D((SIZE / 2, SIZE / 2), 6, 1.05)
        m[:, 2] += (4, -3)
        self.user = user.astype(np.float32)
        self.actor = (base @ m[:, :2].T + m[:, 2]).astype(np.float32)
        ring = with_ring(self.user)
        self.reference = Reference(ring, triangulate(ring), seam_mask(self.user, (SIZE, SIZE)) * 255)
        self.user_image = face_image(self.user, USER_SKIN, 1)
        self.actor_image = face_image(self.actor, ACTOR_SKIN, 2)

    def run(self, user_image: np.ndarray, *, w_nr: float = 0.65, color_space: str = "perceptual",
            reference: Reference | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
        """(reenacted landmarks, the composite, the transfer) of one frame."""
        shape, transfer = transfer_face(self.actor_image, self.actor, self.actor, [(self.user, user_image, 1.0)],
                                        reference or self.reference, w_nr, "paper")
        return shape, composite(self.actor_image, transfer, FEATHER, color_space), transfer


@pytest.fixture(scope="module")
def scene() -> Scene:
    return Scene()


def seam_in_image(transfer: dict) -> np.ndarray:
    """The transfer's seam as an (H, W) uint8 mask over the whole frame."""
    x0, y0, x1, y1 = transfer["box"]
    full = np.zeros((SIZE, SIZE), np.uint8)
    full[y0:y1, x0:x1] = transfer["seam"]
    return full


@pytest.mark.parametrize("w_nr", [0.65, 0.5, 0.3])
def test_every_mark_lands_where_the_reenacted_shape_puts_it(scene, w_nr):
    """(Not near 0 or 1: near 1 the actor's closed mouth squeezes the user's open lower lip
    into a line, near 0 the actor's feature mask clips it, both as designed.)"""
    expected_shape = reenacted(scene.actor.astype(np.float64), scene.user.astype(np.float64), w_nr)
    shape, plain, _ = scene.run(scene.user_image, w_nr=w_nr)
    assert np.abs(shape - expected_shape).max() < 1e-3
    for name in MARKS:
        _, marked, _ = scene.run(draw_mark(scene.user_image, scene.user, name), w_nr=w_nr)
        found = np.abs(marked.astype(int) - plain.astype(int)).sum(2) > FOUND
        blank = np.zeros((SIZE, SIZE, 3), np.uint8)
        drawn = draw_mark(blank, expected_shape, name, (255, 255, 255))[..., 0] > 127
        assert 0.7 < found.sum() / drawn.sum() < 1.6, name  # the whole mark came, and only it
        offset = np.linalg.norm(centroid(found) - centroid(drawn))
        assert offset <= MARK_PX, f"{name} landed {offset:.2f} px from where the reenacted shape puts it"


def test_w_nr_moves_the_marks_as_far_as_the_reenacted_shapes_differ(scene):
    """Between the actor's own places (w_nr = 1) and the user's aligned ones (w_nr = 0) the
    lip line moves by what the two reenacted shapes say, several pixels here."""
    found, expected = {}, {}
    for w_nr in (0.0, 1.0):
        _, plain, _ = scene.run(scene.user_image, w_nr=w_nr)
        _, marked, _ = scene.run(draw_mark(scene.user_image, scene.user, "lip line"), w_nr=w_nr)
        found[w_nr] = centroid(np.abs(marked.astype(int) - plain.astype(int)).sum(2) > FOUND)
        shape = reenacted(scene.actor.astype(np.float64), scene.user.astype(np.float64), w_nr)
        expected[w_nr] = centroid(draw_mark(np.zeros((SIZE, SIZE, 3), np.uint8), shape, "lip line", (255, 255, 255))[..., 0] > 127)
    moved, should = found[0.0] - found[1.0], expected[0.0] - expected[1.0]
    assert np.linalg.norm(should) > 3
    assert np.linalg.norm(moved - should) <= MARK_PX


@pytest.mark.parametrize("color_space", ["perceptual", "rgb"])
def test_the_skin_beside_the_seam_keeps_the_actors_colour(scene, color_space):
    _, out, transfer = scene.run(scene.user_image, color_space=color_space)
    seam = seam_in_image(transfer)
    kernel = np.ones((5, 5), np.uint8)
    beside = (cv2.dilate(seam, kernel) - cv2.erode(seam, kernel)) > 0  # 2 px either side
    skin = cv2.erode(hull_mask(with_ring(scene.actor, FACE_RING), (SIZE, SIZE)), kernel) > 0
    ring = beside & skin
    assert ring.sum() > 300
    diff = np.abs(out[ring].astype(int) - np.array(ACTOR_SKIN))
    assert diff.max() <= SKIN_LEVELS, f"skin beside the seam off by up to {diff.max()} levels"


def test_nothing_beyond_the_feathering_changes(scene):
    _, out, transfer = scene.run(draw_mark(scene.user_image, scene.user, "right brow"))
    reach = 2 * int(np.ceil(3 * FEATHER)) + 3
    near = cv2.dilate(seam_in_image(transfer), np.ones((reach, reach), np.uint8)) > 0
    assert np.array_equal(out[~near], scene.actor_image[~near])
    assert (out[near] != scene.actor_image[near]).any()


def dimmed(image: np.ndarray, k: float) -> np.ndarray:
    """``image`` under k times the light: linear sRGB scaled by k."""
    c = image / 255.0
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4) * k
    return np.round(255 * np.where(linear <= 0.0031308, linear * 12.92, 1.055 * linear ** (1 / 2.4) - 0.055)).astype(np.uint8)


def test_the_perceptual_space_relights_the_user_and_rgb_does_not(scene):
    """A user lit at 60% of the actor's light: in the Chong et al. space a change of light
    is a constant the Poisson blending absorbs, so the iris comes out as under the actor's
    light; blended in RGB it keeps the user's darker contrast."""
    bare = face_image(scene.user, ACTOR_SKIN, 1)
    true = draw_mark(bare, scene.user, "right iris")
    lit_plain = scene.run(bare)[1].astype(int)
    for space, off in (("perceptual", (0, 3)), ("rgb", (15, 255))):
        lit = scene.run(true, color_space=space)[1].astype(int)
        relit = scene.run(dimmed(true, 0.6), color_space=space)[1].astype(int)
        iris = np.abs(scene.run(true)[1].astype(int) - lit_plain).sum(2) > 200  # the iris, not its rim
        assert iris.sum() > 15
        worst = np.abs(relit - lit)[iris].max()
        assert off[0] <= worst <= off[1], f"{space}: the dim user's iris is off by up to {worst} levels"


def test_the_seam_decides_what_is_carried_over(scene):
    """With a seam around the mouth only, the lip line comes and the brows do not."""
    mouth = hull_mask(scene.user[48:68], (SIZE, SIZE))
    mouth = cv2.dilate(mouth, np.ones((9, 9), np.uint8)) * 255
    reference = replace(scene.reference, seam=mouth)
    for name, comes in (("lip line", True), ("right brow", False), ("left iris", False)):
        _, plain, _ = scene.run(scene.user_image, reference=reference)
        _, marked, _ = scene.run(draw_mark(scene.user_image, scene.user, name), reference=reference)
        changed = (np.abs(marked.astype(int) - plain.astype(int)).sum(2) > FOUND).sum()
        assert (changed > 20) == comes, f"{name}: {changed} pixels changed"


def test_the_seam_stays_inside_what_was_warped(scene):
    """Every seam pixel's neighbours carry warped texture, also where the actor's feature
    mask (smaller here than the reenacted face) cuts the seam: guidance never reads the
    black outside the warp."""
    centre = scene.actor[17:68].mean(0)
    small = scene.actor.copy()
    small[17:68] = centre + (scene.actor[17:68] - centre) * 0.9
    for actor in (scene.actor, small):
        _, transfer = transfer_face(scene.actor_image, scene.actor, actor, [(scene.user, scene.user_image, 1.0)], scene.reference, 0.65, "paper")
        textured = (transfer["image"].astype(int).sum(2) > 0).astype(np.uint8)
        seam = transfer["seam"] > 0
        assert seam.sum() > 1000
        assert not (seam & (cv2.erode(textured, np.ones((3, 3), np.uint8)) == 0)).any()


def test_the_skin_seam_found_at_half_size_is_the_full_size_one(scene):
    """``seam_iod`` finds the skin seam on the box scaled down, then scales it back: the
    region, the skin likelihoods and the composite stay close to the full-size ones, and a
    ``seam_iod`` above the face's own eye distance changes nothing."""
    iod = float(np.linalg.norm(scene.actor[36:42].mean(0) - scene.actor[42:48].mean(0)))
    sources = [(scene.user, scene.user_image, 1.0)]
    _, full = transfer_face(scene.actor_image, scene.actor, scene.actor, sources, scene.reference, 0.65, "skin")
    _, half = transfer_face(scene.actor_image, scene.actor, scene.actor, sources, scene.reference, 0.65, "skin", seam_iod=iod / 2)
    _, same = transfer_face(scene.actor_image, scene.actor, scene.actor, sources, scene.reference, 0.65, "skin", seam_iod=iod * 1.5)
    a, b = full["seam"] > 0, half["seam"] > 0
    to_edge = np.where(a, cv2.distanceTransform(a.astype(np.uint8), cv2.DIST_L2, 3),
                       cv2.distanceTransform((~a).astype(np.uint8), cv2.DIST_L2, 3))
    assert a.sum() > 2000 and to_edge[a ^ b].max() <= 3.0  # within 1.5 px of the half-size box, scaled back (2.9 measured)
    assert all(np.abs(x - y).mean() < 0.03 for x, y in zip(full["skin"], half["skin"]))
    assert all(np.abs(x - y).mean() < 0.05 for x, y in zip(full["shade"], half["shade"]))  # the user's, then the actor's (0.032, 0.038)
    assert np.abs(full["shade"][0] - full["shade"][1]).mean() > 0.08  # so a swap would show (0.107)
    assert all(np.array_equal(x, y) for x, y in zip(full["skin"], same["skin"])) and np.array_equal(full["seam"], same["seam"])
    shown = [composite(scene.actor_image, t, FEATHER).astype(int) for t in (full, half)]
    assert np.abs(shown[0] - shown[1]).mean() < 1.0
