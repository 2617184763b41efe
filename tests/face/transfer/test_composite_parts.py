"""The compositing's parts on small synthetic boxes: the RGB solution's clipping at black
and white, the fade-in ``weight``, the feathered alpha against OpenCV's separable Gaussian,
the wide Gaussian on a flat box, the normalized convolution's fill-in, the skin transfer's
default shading, its fills of non-skin on the seam's ring and its shading exchange, and
the multiband blend without user skin or without a skin model."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from streamreen_face.transfer.composite import _feathered, composite
from streamreen_face.transfer.lowpass import gaussian_blur, smooth_within

from ..synthetic import portrait_seam
from .test_multiband import transfer_of
from .test_region import box_of_face


def square_transfer(target_level: int, source_level: int, dot_level: int) -> tuple[np.ndarray, dict]:
    """A flat 60 x 60 grey frame and a transfer whose seam is a 20 px square with a flat
    source holding one 3 px dot of its own level in the middle."""
    image = np.full((60, 60, 3), target_level, np.uint8)
    source = np.full((30, 30, 3), source_level, np.uint8)
    source[14:17, 14:17] = dot_level
    seam = np.zeros((30, 30), np.uint8)
    seam[5:25, 5:25] = 1
    return image, {"box": (15, 15, 45, 45), "image": source, "seam": seam}


@pytest.mark.parametrize("target_level, source_level, dot_level, expected", [(10, 200, 0, 0), (245, 50, 255, 255)])
def test_in_rgb_a_solution_beyond_the_range_clips_instead_of_wrapping(target_level: int, source_level: int,
                                                                      dot_level: int, expected: int) -> None:
    """The source's gradients, carried onto a dark (a bright) target, ask for a dot far
    below 0 (above 255): it comes out black (white), and the flat seam at the target's level."""
    image, transfer = square_transfer(target_level, source_level, dot_level)
    out = composite(image, transfer, 0.0, "rgb")
    assert (out[29:32, 29:32] == expected).all()
    assert np.abs(out[22:26, 22:26].astype(int) - target_level).max() <= 1


def test_weight_fades_the_face_in() -> None:
    """Weight 0 leaves the frame as it was, weight 0.5 is half-way to the full composite."""
    image, transfer = square_transfer(60, 180, 120)
    full = composite(image, transfer, 3.0, "rgb").astype(int)
    assert np.array_equal(composite(image, transfer, 3.0, "rgb", weight=0.0), image)
    half = composite(image, transfer, 3.0, "rgb", weight=0.5).astype(int)
    assert np.abs(half - (full + image.astype(int)) / 2).max() <= 1.0
    assert np.abs(full - image.astype(int)).max() > 50


def separable_blur(seam: np.ndarray, feather: float) -> np.ndarray:
    """The seam blurred by a Gaussian of ``feather`` px cut at 3 sigma, zero beyond the box."""
    kernel = cv2.getGaussianKernel(2 * int(np.ceil(3 * feather)) + 1, feather)
    return cv2.sepFilter2D(seam.astype(np.float32), cv2.CV_32F, kernel, kernel, borderType=cv2.BORDER_CONSTANT)


@pytest.mark.parametrize("feather", [0.8, 2.5, 9.0])
def test_the_feathered_alpha_is_the_cut_gaussian(feather: float) -> None:
    """Outward: the seam blurred by the 3-sigma Gaussian; inward: 2 blur - 1 clipped to
    [0, 1] inside the seam and zero outside it; no feather: the seam itself."""
    seam = np.zeros((70, 80), bool)
    seam[15:55, 10:60] = True
    seam[30:40, 60:75] = True
    blurred = separable_blur(seam, feather)
    np.testing.assert_allclose(_feathered(seam, feather, inward=False), blurred, atol=1e-6)
    inward = _feathered(seam, feather, inward=True)
    assert inward.min() >= 0 and inward.max() <= 1
    np.testing.assert_allclose(inward, np.clip(2 * blurred - 1, 0, 1) * seam, atol=1e-6)
    np.testing.assert_array_equal(_feathered(seam, 0.0, inward=True), seam.astype(np.float32))


def test_smoothing_within_fills_far_pixels_from_the_trusted_ones() -> None:
    """Values trusted only in a small patch: the normalized convolution of a constant is
    that constant wherever the near or the four times wider Gaussian reaches, whatever the
    untrusted pixels hold."""
    rng = np.random.default_rng(13)
    values = rng.uniform(0, 255, (80, 90, 3)).astype(np.float32)
    weights = np.zeros((80, 90), np.float32)
    weights[10:16, 12:20] = 1
    values[10:16, 12:20] = (40, 90, 160)
    out = smooth_within(values, weights, 3.0)
    reached = gaussian_blur(weights, 12.0) > 1e-3
    assert reached.mean() > 0.25  # the wide Gaussian reaches far beyond the patch (0.7% of the box)
    np.testing.assert_allclose(out[reached], np.broadcast_to(np.float32([40, 90, 160]), out[reached].shape), atol=0.05)


def test_the_skin_transfers_default_shading_is_half_an_eye_distance() -> None:
    """Compositing a skin-seam transfer without a shading argument is shading 0.5."""
    image, points = box_of_face()
    transfer = transfer_of(cv2.GaussianBlur(image, (0, 0), 3) // 2 + 50, image, points)
    default = composite(image, transfer)
    assert np.array_equal(default, composite(image, transfer, shading=0.5))
    assert not np.array_equal(default, composite(image, transfer, shading=1.5))


def test_a_multiband_blend_without_user_skin_skips_the_colour_transfer() -> None:
    """No user pixel is skin: no colour statistics can be taken, and the blend of a face
    onto itself still keeps most of the picture (none of it undefined)."""
    image, points = box_of_face()
    transfer = transfer_of(image.copy(), image, points)
    transfer["skin"] = (np.zeros_like(transfer["skin"][0]), transfer["skin"][1])
    out = composite(image, transfer, blend="multiband")
    error = np.abs(out.astype(int) - image.astype(int)).max(2)
    assert (error <= 1).mean() > 0.85 and np.percentile(error, 99) <= 60


def skin_transfer(user: np.ndarray, skin_user: np.ndarray, skin_actor: np.ndarray, shade_user: np.ndarray,
                  shade_actor: np.ndarray) -> dict:
    """A skin-seam transfer over the box (10, 10, 90, 90) of a 100 x 100 frame: the seam a
    disc of radius 25 in the box's middle, an eye distance of 20 px."""
    seam = np.zeros((80, 80), np.uint8)
    cv2.circle(seam, (40, 40), 25, 1, -1)
    return {"box": (10, 10, 90, 90), "image": user, "seam": seam, "skin": (skin_user, skin_actor),
            "shade": (shade_user, shade_actor), "scale": 20.0}


ACTOR_SKIN, USER_SKIN, DARK = (150, 110, 90), (170, 120, 100), (40, 30, 30)


def test_the_actors_non_skin_on_the_seams_ring_does_not_enter_the_face() -> None:
    """A dark stripe of the actor's, not skin, crossing the seam: the boundary values are
    filled from the skin around it, so inside the seam the user's face is the skin's level
    (not the stripe's membrane)."""
    image = np.full((100, 100, 3), ACTOR_SKIN, np.uint8)
    image[:, 58:63] = DARK
    skin_actor = np.ones((80, 80), np.float32)
    skin_actor[:, 48:53] = 0
    ones = np.ones((80, 80), np.float32)
    transfer = skin_transfer(np.full((80, 80, 3), ACTOR_SKIN, np.uint8), ones, skin_actor, ones, skin_actor)
    out = composite(image, transfer, 1.0, "rgb")
    deep = np.zeros((100, 100), np.uint8)
    cv2.circle(deep, (50, 50), 20, 1, -1)
    assert np.abs(out[deep > 0].astype(int) - ACTOR_SKIN).max() <= 2
    assert (out[:5, 58:63] == DARK).all()  # outside the seam the stripe stays


def test_the_users_dark_feature_does_not_shade_the_skin_around_it() -> None:
    """The user's skin lighter than the actor's, with a dark patch that is not skin: the
    coarse shading exchanged for the actor's (flat) is taken over the user's skin only, so
    the skin around the patch comes out at the actor's level, with no halo."""
    image = np.full((100, 100, 3), ACTOR_SKIN, np.uint8)
    user = np.full((80, 80, 3), USER_SKIN, np.uint8)
    user[36:44, 36:44] = DARK
    skin_user = np.ones((80, 80), np.float32)
    skin_user[36:44, 36:44] = 0
    ones = np.ones((80, 80), np.float32)
    out = composite(image, skin_transfer(user, skin_user, ones, skin_user, ones), 1.0, "rgb").astype(int)
    around = np.zeros((100, 100), bool)
    around[36:64, 36:64] = True
    around[45:55, 45:55] = False  # the patch (box 36:44 is frame 46:54) and a pixel of its edge
    assert np.abs(out[around] - ACTOR_SKIN).max() <= 2
    assert (out[48:52, 48:52] < 60).all()  # the patch itself comes along, shifted to the actor's level


@pytest.mark.parametrize("shape, sigma", [((40, 300), 20.0), ((300, 30), 15.0)])
def test_a_wide_gaussian_on_a_flat_box_is_opencvs_to_a_hundredth(shape: tuple[int, int], sigma: float) -> None:
    """A box 7 to 10 times longer than high, scaled down to its floor of 8 px on the short
    side: each axis keeps its own width (the short one scaled by its own factor)."""
    rng = np.random.default_rng(22)
    x = cv2.GaussianBlur(rng.uniform(0, 1, shape + (3,)).astype(np.float32), (0, 0), 2)
    x = x + np.linspace(0, 1, shape[1], dtype=np.float32)[None, :, None] * np.linspace(1, 0, shape[0], dtype=np.float32)[:, None, None]
    exact = cv2.GaussianBlur(x, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)
    assert np.abs(gaussian_blur(x, sigma) - exact).max() < 0.01 * float(x.max() - x.min())


def test_without_a_skin_model_the_multiband_blend_takes_100_px_between_the_eyes() -> None:
    """A transfer with no skin model and no eye distance blends as one that says 100 px,
    and one that says 40 px blends otherwise (its bands cross over more narrowly)."""
    image, box, seam = portrait_seam()
    x0, y0, x1, y1 = box
    other = cv2.GaussianBlur(image, (0, 0), 4)[y0:y1, x0:x1] // 2 + 60
    plain = {"box": box, "image": other, "seam": seam}
    default = composite(image, plain, blend="multiband")
    assert np.array_equal(default, composite(image, {**plain, "scale": 100.0}, blend="multiband"))
    assert not np.array_equal(default, composite(image, {**plain, "scale": 40.0}, blend="multiband"))
