"""The actor's glasses kept on top of the new face: thin rims drawn around the portrait's
eyes are found, told from a face without glasses, and survive the composite whole."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from streamreen_face.layout import LEFT_EYE, RIGHT_EYE, inter_ocular
from streamreen_face.transfer.composite import composite
from streamreen_face.transfer.face import transfer_face
from streamreen_face.transfer.glasses import WEARS_GLASSES, rim_coverage, rim_evidence, rim_lines, rim_mask, rim_paths
from streamreen_face.transfer.region import _dark_feature_masks, outline_mask, skin_likelihood

from .test_picture import SIZE, Scene
from .test_region import box_of_face

METAL = (150, 150, 156)  # a thin, light metal rim: greyer and darker than the skin around it


def with_rims(image: np.ndarray, points: np.ndarray, colour=METAL, thickness: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """``image`` with round rims (0.42 by 0.3 inter-ocular distances about each eye's
    centre, as a lens 0.84 of the eyes' distance wide) and a bridge drawn in, and the drawn
    pixels (h, w) bool."""
    iod = float(inter_ocular(points))
    drawn = np.zeros(image.shape[:2], np.uint8)
    centres = [points[eye].mean(0) for eye in (RIGHT_EYE, LEFT_EYE)]
    axes = (int(round(0.42 * iod)), int(round(0.3 * iod)))
    for c in centres:
        cv2.ellipse(drawn, tuple(int(v) for v in np.round(c)), axes, 0, 0, 360, 1, thickness)
    inner = [c + np.array([(0.42 if k == 0 else -0.42) * iod, -0.1 * iod]) for k, c in enumerate(centres)]
    cv2.line(drawn, tuple(int(v) for v in np.round(inner[0])), tuple(int(v) for v in np.round(inner[1])), 1, thickness)
    out = image.copy()
    out[drawn > 0] = colour
    return out, drawn > 0


def lines_of(image: np.ndarray, points: np.ndarray) -> np.ndarray:
    return rim_lines(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), skin_likelihood(image, points), points)


def coverage(image: np.ndarray, points: np.ndarray) -> float:
    lines = lines_of(image, points)
    return rim_coverage(rim_paths(lines, points))


@pytest.mark.parametrize("colour", [METAL, (60, 60, 60)], ids=["light metal", "dark grey"])
def test_rims_ring_both_eyes_and_a_bare_face_does_not_reach_the_threshold(colour):
    """The brows, left out of the lines, hide the directions straight above each eye."""
    image, points = box_of_face()
    glasses, _ = with_rims(image, points, colour)
    worn, bare = coverage(glasses, points), coverage(image, points)
    assert worn >= 0.55, f"the drawn rims cover {worn:.2f} of the directions around the eyes"
    assert bare <= WEARS_GLASSES - 0.1, f"the bare face's lines cover {bare:.2f}"


def test_a_rim_round_one_eye_only_is_not_glasses():
    """The smaller of the two eyes' coverages counts: a dark ring round one eye is not a pair."""
    image, points = box_of_face()
    glasses, drawn = with_rims(image, points)
    left = points[LEFT_EYE].mean(0)[0]
    half = image.copy()
    xs = np.arange(image.shape[1])[None, :]
    keep = drawn & (xs < left - 0.3 * inter_ocular(points))  # the right eye's rim, less the bridge
    half[keep] = METAL
    assert coverage(half, points) < WEARS_GLASSES


def test_the_rim_mask_holds_the_drawn_rims_and_little_else():
    image, points = box_of_face()
    glasses, drawn = with_rims(image, points)
    lines = lines_of(glasses, points)
    mask = rim_mask(lines, points, rim_paths(lines, points))
    (features,) = _dark_feature_masks(points, image.shape[:2], (0.08, 0.1, 0.1))
    visible = drawn & (features == 0)  # rims over the eyes and the brows' lifted hulls are replaced
    assert mask[visible].mean() >= 0.9, f"{mask[visible].mean():.2f} of the rims' pixels are kept"
    # within the face: the ring also reaches hair at the temples, which stays anyway; the
    # lines of the eyes' corners beside the rim's course are taken with it (14% here)
    face = outline_mask(points, image.shape[:2]) > 0
    near = cv2.dilate(drawn.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0
    assert (mask & face & ~near).sum() <= 0.2 * (mask & face).sum(), "the mask keeps lines far from the rims"


def test_the_evidence_is_a_running_average_over_the_track():
    assert rim_evidence(0.7, None) == 0.7
    assert rim_evidence(0.0, 0.7) == pytest.approx(0.63)
    assert rim_evidence(1.0, 0.5) == pytest.approx(0.55)


@pytest.fixture(scope="module")
def scene() -> Scene:
    return Scene()


def actor_with_glasses(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    glasses, drawn = with_rims(scene.actor_image, scene.actor)
    return glasses, drawn


@pytest.mark.parametrize("mode", ["auto", "keep"])
def test_the_actors_rims_stay_on_top_of_the_new_face(scene: Scene, mode: str):
    """Where the rims lie inside the replaced region, away from the brows and eyes (whose
    own pixels are replaced), the composite shows them as the actor has them (within 12 levels: the one-pixel edge of the cut), and the user's face replaces
    the rest; with ``ignore`` they are replaced with the face."""
    actor, drawn = actor_with_glasses(scene)
    sources = [(scene.user, scene.user_image, 1.0)]
    results = {}
    for m in (mode, "ignore"):
        _, transfer = transfer_face(actor, scene.actor, scene.actor, sources, scene.reference, 0.65, "skin", glasses=m)
        results[m] = (composite(actor, transfer), transfer)
    out, transfer = results[mode]
    x0, y0, x1, y1 = transfer["box"]
    seam_ignored = np.zeros((SIZE, SIZE), bool)
    seam_ignored[y0:y1, x0:x1] = results["ignore"][1]["seam"] > 0
    (features,) = _dark_feature_masks(scene.actor, (SIZE, SIZE), (0.08, 0.1, 0.1))
    inside = drawn & cv2.erode(seam_ignored.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool) & (features == 0)
    assert inside.sum() > 100, "the drawn rims lie inside the replaced region"
    assert transfer["kept"] is not None and transfer["rims"] >= WEARS_GLASSES
    kept = np.abs(out.astype(int) - actor.astype(int)).max(2)[inside]
    assert np.median(kept) <= 4 and np.mean(kept <= 12) >= 0.9, "the rims are not the actor's"
    replaced = np.abs(results["ignore"][0].astype(int) - actor.astype(int)).max(2)[inside]
    assert np.mean(replaced > 12) >= 0.5, "with glasses=ignore the rims are replaced"
    assert results["ignore"][1]["kept"] is None and results["ignore"][1]["rims"] is None


def test_auto_keeps_nothing_on_a_face_without_glasses(scene: Scene):
    sources = [(scene.user, scene.user_image, 1.0)]
    _, transfer = transfer_face(scene.actor_image, scene.actor, scene.actor, sources, scene.reference, 0.65, "skin")
    assert transfer["kept"] is None and transfer["rims"] < WEARS_GLASSES


def test_an_unknown_glasses_mode_is_refused(scene: Scene):
    with pytest.raises(ValueError, match=r"^glasses must be one of auto, keep, ignore, found 'off'$"):
        transfer_face(scene.actor_image, scene.actor, scene.actor, [(scene.user, scene.user_image, 1.0)], scene.reference, 0.65,
                      glasses="off")
