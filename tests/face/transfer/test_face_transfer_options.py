"""The per-frame transfer's options and plumbing on the drawn faces of test_picture: its
defaults and refusal, the face box, the paper seam's warp limited to the actor's feature
mask, the cross-dissolve of two sources (and of split mouth sources), identical frames
warped back exactly, the skin seam's likelihoods and shading, and faces out of the frame."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from streamreen_face.layout import JAW, inter_ocular
from streamreen_face.transfer.face import Reference, _face_box, transfer_face
from streamreen_face.transfer.masks import target_mask
from streamreen_face.transfer.region import lifted_brows, shading_weights, skin_likelihood
from streamreen_face.transfer.warp import triangulate, with_ring

from .test_picture import SIZE, Scene


@pytest.fixture(scope="module")
def scene() -> Scene:
    return Scene()


def striped(image: np.ndarray) -> np.ndarray:
    """``image`` with black and white stripes, so that both ends of the 8-bit range occur."""
    out = image.copy()
    out[::7] = 0
    out[3::7] = 255
    return out


def test_the_face_box_holds_both_outlines_up_to_their_foreheads(scene: Scene) -> None:
    """Both jaws and both brows lifted 0.6 inter-ocular distances, grown by 2 px, clipped
    to the image (here also at its top-left and bottom-right corners)."""
    for shift in ((0, 0), (-100, -60), (90, 120)):
        actor, user = scene.actor + np.float32(shift), scene.user + np.float32(shift) * 1.1
        points = np.vstack([actor[JAW], lifted_brows(actor, 0.6), user[JAW], lifted_brows(user, 0.6)])
        lo = np.floor(points.min(0)).astype(int) - 2
        hi = np.ceil(points.max(0)).astype(int) + 3
        expected = (max(lo[0], 0), max(lo[1], 0), min(hi[0], SIZE), min(hi[1], SIZE))
        assert _face_box(actor, user, (SIZE, SIZE)) == expected
        padded = (max(lo[0] - 3, 0), max(lo[1] - 3, 0), min(hi[0] + 3, SIZE), min(hi[1] + 3, SIZE))
        assert _face_box(actor, user, (SIZE, SIZE), pad=5) == padded


def test_an_unknown_seam_is_refused_with_the_choices(scene: Scene) -> None:
    """The message names both seams and the value found."""
    with pytest.raises(ValueError, match=r"^seam must be one of skin, paper, found 'hull'$"):
        transfer_face(scene.actor_image, scene.actor, scene.actor, [(scene.user, scene.user_image, 1.0)], scene.reference, 0.65, "hull")


def test_the_defaults_are_the_skin_seam_without_the_actors_mouth(scene: Scene) -> None:
    """No seam argument: the skin seam's transfer (with skin likelihoods, shading, the lit skin, the eye
    sockets and the actor's eye distance), the rim evidence of glasses=auto with no rims kept on this face
    without glasses, and no mouth interior."""
    sources = [(scene.user, scene.user_image, 1.0)]
    shape, transfer = transfer_face(scene.actor_image, scene.actor, scene.actor, sources, scene.reference, 0.65)
    shape_skin, skin = transfer_face(scene.actor_image, scene.actor, scene.actor, sources, scene.reference, 0.65, "skin",
                                     mouth_actor=False)
    assert set(transfer) == {"box", "image", "seam", "skin", "shade", "lit", "scale", "rims", "kept", "sockets", "eye_lines"} == set(skin)
    assert transfer["kept"] is None and 0 <= transfer["rims"] < 0.45
    np.testing.assert_array_equal(shape, shape_skin)
    assert transfer["box"] == skin["box"] and transfer["scale"] == pytest.approx(float(inter_ocular(scene.actor)))
    for key in ("image", "seam"):
        np.testing.assert_array_equal(transfer[key], skin[key])
    assert transfer["seam"].dtype == np.uint8 and set(np.unique(transfer["seam"])) <= {0, 1}


def test_the_skin_seam_carries_each_pictures_skin_and_shading(scene: Scene) -> None:
    """``skin`` is the skin likelihood (lightness 3) of the warped user and of the actor over
    the box, ``shade`` their shading weights (the user's only where the warp reached); the
    user's skin is shaded, so that its lightness tolerance shows."""
    rng = np.random.default_rng(24)
    shading = cv2.GaussianBlur(rng.normal(0, 12, (SIZE, SIZE)), (0, 0), 4)[..., None]
    user_image = np.clip(scene.user_image + shading, 0, 255).astype(np.uint8)
    _, transfer = transfer_face(scene.actor_image, scene.actor, scene.actor, [(scene.user, user_image, 1.0)],
                                scene.reference, 0.65, "skin")
    x0, y0, x1, y1 = transfer["box"]
    origin = np.float32([x0, y0])
    crop, texture = scene.actor_image[y0:y1, x0:x1], transfer["image"]
    reenacted, _ = transfer_face(scene.actor_image, scene.actor, scene.actor, [(scene.user, user_image, 1.0)],
                                 scene.reference, 0.65, "paper")
    user, actor = reenacted - origin, scene.actor - origin
    np.testing.assert_allclose(transfer["skin"][0], skin_likelihood(texture, user), atol=1e-6)
    np.testing.assert_allclose(transfer["skin"][1], skin_likelihood(crop, actor), atol=1e-6)
    np.testing.assert_allclose(transfer["shade"][1], shading_weights(crop, actor), atol=1e-6)
    user_shade = shading_weights(texture, user)
    reached = transfer["shade"][0] > 0
    assert reached.mean() > 0.2
    np.testing.assert_allclose(transfer["shade"][0][reached], user_shade[reached], atol=1e-6)
    assert (transfer["shade"][0] <= user_shade + 1e-6).all()


def test_the_paper_seam_warps_only_the_actors_feature_mask(scene: Scene) -> None:
    """``seam="paper"``: the box is the actor's feature mask's (padded by a pixel), the
    warped picture is zero beyond that mask grown by one pixel and not short of it, and the
    transfer has no skin model."""
    _, transfer = transfer_face(scene.actor_image, scene.actor, scene.actor, [(scene.user, scene.user_image, 1.0)],
                                scene.reference, 0.65, "paper")
    assert set(transfer) == {"box", "image", "seam"}
    mask, box = target_mask(scene.actor, (SIZE, SIZE), pad=1)
    assert transfer["box"] == box
    reached = transfer["image"].any(-1)
    grown = cv2.dilate(mask, np.ones((3, 3), np.uint8)) > 0
    assert not (reached & ~grown).any()
    assert (reached & grown & ~(mask > 0)).sum() > 100  # the ring of one pixel is warped too
    assert transfer["seam"].dtype == np.uint8 and transfer["seam"].any()


def test_two_sources_are_cross_dissolved_by_their_betas(scene: Scene) -> None:
    """The warped picture of two sources is their pictures' betas-weighted mean, and with
    split mouth sources each source's own eyes-and-mouth blend is weighted the same way."""
    rng = np.random.default_rng(12)
    pictures = [rng.integers(0, 256, (SIZE, SIZE, 3), dtype=np.uint8) for _ in range(4)]
    args = (scene.actor_image, scene.actor, scene.actor)

    def texture(sources: list, mouth: list | None = None) -> np.ndarray:
        return transfer_face(*args, sources, scene.reference, 0.65, "paper", mouth_sources=mouth)[1]["image"].astype(float)

    one, two = texture([(scene.user, pictures[0], 1.0)]), texture([(scene.user, pictures[1], 1.0)])
    both = texture([(scene.user, pictures[0], 0.25), (scene.user, pictures[1], 0.75)])
    assert np.abs(both - (0.25 * one + 0.75 * two)).max() <= 1.5  # each rounded once
    split = [texture([(scene.user, pictures[i], 1.0)], [(scene.user, pictures[i + 2], 1.0)]) for i in (0, 1)]
    mixed = texture([(scene.user, pictures[0], 0.25), (scene.user, pictures[1], 0.75)],
                    [(scene.user, pictures[2], 0.25), (scene.user, pictures[3], 0.75)])
    assert np.abs(mixed - (0.25 * split[0] + 0.75 * split[1])).max() <= 1.5
    assert np.abs(split[0] - one).max() > 100  # the mouth's own picture shows


def test_identical_frames_warp_back_to_the_frame(scene: Scene) -> None:
    """The actor's frame onto itself, through a reference whose ring is 1.6 times the face:
    the warped picture is the frame wherever the warp reached (black and white included),
    the actor's mouth picture too, and mouth sources equal to the sources change nothing."""
    image = striped(scene.actor_image)
    ring = with_ring(scene.actor, 1.6)
    reference = Reference(ring, triangulate(ring), np.zeros((SIZE, SIZE), np.uint8), 1.6)
    sources = [(scene.actor, image, 1.0)]
    for w_nr in (0.65, 0.3):
        shape, transfer = transfer_face(image, scene.actor, scene.actor, sources, reference, w_nr, "paper", mouth_actor=True)
        x0, y0, x1, y1 = transfer["box"]
        crop = image[y0:y1, x0:x1]
        reached = transfer["image"].any(-1)
        assert reached.mean() > 0.5
        np.testing.assert_array_equal(transfer["image"][reached], crop[reached])
        alpha, mouth = transfer["interior"]
        assert (alpha > 0.5).sum() > 20
        np.testing.assert_array_equal(mouth[alpha > 0], crop[alpha > 0])
        same, _ = transfer_face(image, scene.actor, scene.actor, sources, reference, w_nr, "paper", mouth_sources=sources)
        assert same.dtype == np.float32
        np.testing.assert_allclose(same, shape, atol=1e-4)


@pytest.mark.parametrize("seam", ["skin", "paper"])
@pytest.mark.parametrize("shift", [(0, 600), (0, -600), (600, 0), (-600, 0)])
def test_a_face_wholly_outside_the_frame_leaves_nothing_to_warp(scene: Scene, seam: str, shift: tuple[int, int]) -> None:
    """Landmarks that left the frame on any side give None, as documented, not an error."""
    actor = scene.actor + np.float32(shift)
    assert transfer_face(scene.actor_image, actor, actor, [(scene.user, scene.user_image, 1.0)], scene.reference, 0.65, seam) is None


def test_the_half_size_seam_keeps_each_pictures_own_shading(scene: Scene) -> None:
    """Found at half size, the user's shading weights stay the user's: where the user is not
    skin (a green patch on the cheek, the features) and the actor is, they stay near 0; and
    a scale that rounds the box to its own size is the full-size transfer exactly."""
    user_image = scene.user_image.copy()
    cx, cy = np.round(scene.user[[2, 3, 4, 31]].mean(0)).astype(int)
    cv2.circle(user_image, (int(cx), int(cy)), 10, (60, 200, 60), -1)
    sources = [(scene.user, user_image, 1.0)]
    iod = float(inter_ocular(scene.actor))

    def run(seam_iod: float) -> dict:
        return transfer_face(scene.actor_image, scene.actor, scene.actor, sources, scene.reference, 0.65, "skin",
                             seam_iod=seam_iod)[1]

    full, half, rounded = run(0.0), run(iod / 2), run(iod * 0.999)
    (full_user, full_actor), (half_user, half_actor) = full["shade"], half["shade"]
    users_own = (full_user < 0.2) & (full_actor > 0.8)
    assert users_own.sum() > 1000
    assert half_user[users_own].mean() < 0.15 and half_actor[users_own].mean() > 0.7  # 0.025, 0.87
    np.testing.assert_array_equal(rounded["seam"], full["seam"])
    for key in ("skin", "shade"):
        for ours, theirs in zip(rounded[key], full[key]):
            np.testing.assert_array_equal(ours, theirs)


@pytest.mark.parametrize("seam", ["skin", "paper"])
def test_a_face_cut_by_the_frames_edge_keeps_its_seam_off_the_edge(scene: Scene, seam: str) -> None:
    """The actor half out of the frame on the left: every seam pixel has its eight
    neighbours warped (the guidance reads them), so none lies on the frame's edge."""
    actor = scene.actor + np.float32([-100, 0])
    image = np.roll(scene.actor_image, -100, axis=1)
    _, transfer = transfer_face(image, actor, actor, [(scene.user, scene.user_image, 1.0)], scene.reference, 0.65, seam)
    assert transfer["box"][0] == 0
    inside = transfer["seam"] > 0
    reached = transfer["image"].any(-1).astype(np.uint8)
    assert inside.sum() > 3000 and not inside[:, 0].any()
    assert not (inside & ~(cv2.erode(reached, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0)).any()


def test_mouth_sources_equal_to_the_sources_change_no_landmark(scene: Scene) -> None:
    """The mouth's shape is transferred with the same ``w_nr`` as the rest: with the same
    selections for both regions the reenacted shape is the one without mouth sources."""
    sources = [(scene.user, scene.user_image, 1.0)]
    for w_nr in (0.3, 0.9):
        alone, _ = transfer_face(scene.actor_image, scene.actor, scene.actor, sources, scene.reference, w_nr, "paper")
        split, _ = transfer_face(scene.actor_image, scene.actor, scene.actor, sources, scene.reference, w_nr, "paper",
                                 mouth_sources=sources)
        np.testing.assert_allclose(split, alone, atol=1e-4)


def test_align_flow_mixes_the_sources_as_a_morph_held_at_the_lips(scene: Scene, monkeypatch) -> None:
    """align="flow" hands the warped pictures, their betas, the lips' hold and the reenacted
    eye distance to transfer/morph.py; two identical pictures come out as the plain mix.
    Another value is refused with the choices."""
    from streamreen_face.transfer import face as face_module

    seen = []
    real = face_module.morphed_mix

    def spy(pictures, betas, inside, hold, iod):
        seen.append((len(pictures), betas, float(hold.max()), float(hold.min()), iod))
        return real(pictures, betas, inside, hold, iod)

    monkeypatch.setattr(face_module, "morphed_mix", spy)
    sources = [(scene.user, scene.user_image, 0.25), (scene.user, scene.user_image, 0.75)]
    args = (scene.actor_image, scene.actor, scene.actor, sources, scene.reference, 0.65, "paper")
    morph = transfer_face(*args, align="flow")[1]["image"].astype(int)
    plain = transfer_face(*args)[1]["image"].astype(int)
    assert len(seen) == 1
    count, betas, top, bottom, iod = seen[0]
    assert count == 2 and betas == [0.25, 0.75] and top == pytest.approx(1.0) and bottom == 0.0 and iod > 0
    assert np.abs(morph - plain).max() <= 1
    with pytest.raises(ValueError, match=r"^align must be one of flow, landmarks, found 'mesh'$"):
        transfer_face(*args, align="mesh")
