"""The replaced region's parts with exact answers (transfer/region.py): the seam's cost on
pictures that differ by a ramp, the feature and dark-feature masks against their hulls and
discs, the skin model of a face painted one colour, the shading weights, the share of
directions a patch surrounds, rays to a mask's edge, and the parameters' defaults."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from streamreen_face.layout import INNER_LIPS, LEFT_BROW, LEFT_EYE, OUTER_LIPS, RIGHT_BROW, RIGHT_EYE, inter_ocular
from streamreen_face.transfer.region import (BROWS, FEATURE_GROUPS, NOSTRILS, _dark_features, _ray_extent, _surrounds, core_mask,
                                             feature_mask, foreign, outline_mask, polygon_mask, replaced_region, seam_cost,
                                             shading_weights, shrunk, skin_likelihood, skin_likelihoods, up_direction)

from ..synthetic import portrait, portrait_landmarks


def face_crop() -> tuple[np.ndarray, np.ndarray]:
    """The portrait cut to a box around its face, and the landmarks in that box."""
    points = portrait_landmarks()
    return portrait()[40:220, 150:300].copy(), (points - np.float32([150, 40])).astype(np.float32)


def grey(values: np.ndarray) -> np.ndarray:
    """(h, w) levels as an (h, w, 3) uint8 RGB picture of that grey."""
    return np.repeat(np.clip(np.round(values), 0, 255).astype(np.uint8)[..., None], 3, 2)


def test_the_seam_cost_is_the_non_skin_plus_a_quarter_of_the_differences_slope() -> None:
    """Two pictures that differ by a plane of slope (2, -1) grey levels per pixel, skin
    likelihoods of their own: 2 (1 - skin) for each picture plus sqrt(5) / 4 inside the box
    (the blur leaves a plane as it is), whatever each picture's own slope."""
    ys, xs = np.mgrid[0:40, 0:40].astype(np.float64)
    warped, target = grey(40 + 3 * xs + ys), grey(60 + xs + 2 * ys)
    rng = np.random.default_rng(19)
    skin_user, skin_actor = rng.uniform(0, 1, (2, 40, 40)).astype(np.float32)
    cost = seam_cost(target, warped, (skin_user, skin_actor))
    assert cost.shape == (40, 40)
    expected = 2 * (1 - skin_user) + 2 * (1 - skin_actor) + np.sqrt(5) / 4
    np.testing.assert_allclose(cost[8:-8, 8:-8], expected[8:-8, 8:-8], atol=1e-4)
    flat = seam_cost(target, target, (skin_user, skin_actor))
    np.testing.assert_allclose(flat, 2 * (1 - skin_user) + 2 * (1 - skin_actor), atol=1e-5)


def test_the_seam_cost_blurs_the_difference_by_one_and_a_half_pixels() -> None:
    """On a picture with detail: the gradient of the grey difference blurred by a Gaussian
    of 1.5 px, as OpenCV's Sobel over 8, over 4."""
    rng = np.random.default_rng(20)
    warped, target = rng.integers(0, 256, (2, 30, 36, 3), dtype=np.uint8)
    ones = np.ones((30, 36), np.float32)
    diff = cv2.GaussianBlur(cv2.cvtColor(warped, cv2.COLOR_RGB2GRAY).astype(np.float32)
                            - cv2.cvtColor(target, cv2.COLOR_RGB2GRAY).astype(np.float32), (0, 0), 1.5)
    gx, gy = cv2.Sobel(diff, cv2.CV_32F, 1, 0, ksize=3) / 8, cv2.Sobel(diff, cv2.CV_32F, 0, 1, ksize=3) / 8
    np.testing.assert_allclose(seam_cost(target, warped, (ones, ones)), np.hypot(gx, gy) / 4, atol=1e-4)


def hull(points: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(h, w) uint8: the convex hull of the points filled with 1."""
    mask = np.zeros(shape, np.uint8)
    cv2.fillConvexPoly(mask, cv2.convexHull(np.round(points).astype(np.int32)), 1)
    return mask


def disc_grown(mask: np.ndarray, radius: float) -> np.ndarray:
    """Every pixel within max(round(radius), 1) px of ``mask`` (OpenCV's L2 distance)."""
    far = cv2.distanceTransform((mask == 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5)
    return (far <= max(round(radius), 1)).astype(np.uint8)


@pytest.mark.parametrize("grow, brow_lift", [(0.12, 0.0), (0.2, 0.3), (0.05, 0.6)])
def test_the_feature_mask_is_each_features_hull_grown(grow: float, brow_lift: float) -> None:
    """Brows, eyes, nose and lips as their own hulls (each brow with its landmarks lifted
    ``brow_lift`` inter-ocular distances up the face), grown by ``grow`` of them."""
    _, points = face_crop()
    shape = (180, 150)
    iod = float(inter_ocular(points))
    up = brow_lift * iod * up_direction(points)
    union = np.zeros(shape, np.uint8)
    for group in FEATURE_GROUPS:
        pts = np.vstack([points[group], points[group] + up]) if group[0] in BROWS else points[group]
        union |= hull(pts, shape)
    np.testing.assert_array_equal(feature_mask(points, shape, grow, brow_lift), disc_grown(union, grow * iod))


def test_the_feature_masks_defaults_are_the_written_ones() -> None:
    """grow 0.12 inter-ocular distances, the brows where the landmarks put them."""
    _, points = face_crop()
    np.testing.assert_array_equal(feature_mask(points, (180, 150)), feature_mask(points, (180, 150), 0.12, 0.0))


@pytest.mark.parametrize("eyes, brows, lips", [(0.08, 0.1, 0.1), (0.3, 0.2, 0.2)])
def test_the_dark_features_are_each_grown_by_its_own_share(eyes: float, brows: float, lips: float) -> None:
    """Brows (lifted 0.3 inter-ocular distances) grown by ``brows``, eyes by ``eyes``,
    nostrils by half of that, lips by ``lips``."""
    _, points = face_crop()
    shape = (180, 150)
    iod = float(inter_ocular(points))
    up = 0.3 * iod * up_direction(points)
    expected = np.zeros(shape, np.uint8)
    for group, grow in ((RIGHT_BROW, brows), (LEFT_BROW, brows), (RIGHT_EYE, eyes), (LEFT_EYE, eyes), (NOSTRILS, eyes / 2),
                        (np.concatenate([OUTER_LIPS, INNER_LIPS]), lips)):
        pts = np.vstack([points[group], points[group] + up]) if group[0] in BROWS else points[group]
        expected |= disc_grown(hull(pts, shape), grow * iod)
    np.testing.assert_array_equal(_dark_features(points, shape, eyes, brows, lips), expected)


def painted_face(background: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A picture whose skin sample (outline to 0.35 above the brows, shrunk 0.08, minus the
    features grown 0.12) is one colour, ringed by other colours (eyes, lips, hair): the
    picture, its landmarks, and the skin colour in OpenCV's 8-bit Lab."""
    _, points = face_crop()
    shape = (180, 150)
    sample = outline_mask(points, shape, forehead=0.35, shrink=0.08) & (1 - feature_mask(points, shape))
    picture = np.zeros(shape + (3,), np.uint8)
    picture[:] = background
    picture[feature_mask(points, shape) > 0] = (60, 30, 40)
    picture[sample > 0] = (200, 150, 120)
    skin_lab = cv2.cvtColor(np.uint8([[[200, 150, 120]]]), cv2.COLOR_RGB2LAB)[0, 0].astype(np.float64)
    return picture, points, skin_lab


@pytest.mark.parametrize("lightness", [3.0, 0.5, 0.0])
def test_a_face_of_one_skin_colour_is_modelled_at_the_spreads_floor(lightness: float) -> None:
    """The sample has no spread, so the model's spread is its floor (4, 2, 2) Lab units:
    each pixel's likelihood is exp(-d2 / 18), d2 its squared distance from the skin colour
    in those units, lightness ``lightness`` times as tolerant (0: chroma alone); float32."""
    picture, points, skin_lab = painted_face((30, 90, 200))
    out = skin_likelihoods(picture, points, (lightness,))[0]
    assert out.dtype == np.float32 and out.shape == (180, 150)
    lab = cv2.cvtColor(picture, cv2.COLOR_RGB2LAB).astype(np.float64)
    d2 = ((lab[..., 1] - skin_lab[1]) / 2) ** 2 + ((lab[..., 2] - skin_lab[2]) / 2) ** 2
    if lightness > 0:
        d2 = d2 + ((lab[..., 0] - skin_lab[0]) / (4 * lightness)) ** 2
    np.testing.assert_allclose(out, np.exp(-d2 / 18), atol=1e-6)


def test_a_background_filling_most_of_the_box_does_not_enter_the_model() -> None:
    """Only the face's own skin is sampled: a background of one colour over most of the
    box, near the skin's colour, still reads as less likely skin than the skin itself."""
    picture, points, _ = painted_face((205, 150, 112))
    out = skin_likelihood(picture, points)
    sample = outline_mask(points, (180, 150), forehead=0.35, shrink=0.08) & (1 - feature_mask(points, (180, 150)))
    assert (sample == 0).mean() > 0.5
    assert out[sample > 0].min() == pytest.approx(1.0) and out[0, 0] < 0.95


def test_too_small_a_face_is_all_skin() -> None:
    """Under 50 sample pixels no model is made: every pixel is skin (1.0, float32)."""
    _, points = face_crop()
    tiny = (points * 0.08).astype(np.float32)
    picture = np.random.default_rng(21).integers(0, 256, (20, 16, 3), dtype=np.uint8)
    for out in skin_likelihoods(picture, tiny, (3.0, 0.0)):
        assert out.dtype == np.float32 and out.shape == (20, 16)
        assert (out == 1).all()


def test_the_shading_weights_are_chroma_skin_outside_the_features() -> None:
    """The chroma-only likelihood, zero on every feature's hull grown by 0.04."""
    image, points = face_crop()
    shape = image.shape[:2]
    expected = skin_likelihood(image, points, lightness=0) * (1 - feature_mask(points, shape, grow=0.04))
    np.testing.assert_allclose(shading_weights(image, points), expected, atol=1e-6)
    chroma = np.full(shape, 0.5, np.float32)
    np.testing.assert_allclose(shading_weights(image, points, chroma), 0.5 * (1 - feature_mask(points, shape, grow=0.04)))


def test_the_defaults_are_the_written_ones() -> None:
    """skin_likelihood's lightness 3, core_mask's grow 0.1 and brow lift 0.2."""
    image, points = face_crop()
    np.testing.assert_array_equal(skin_likelihood(image, points), skin_likelihood(image, points, lightness=3.0))
    user = points + np.float32([3, -4])
    np.testing.assert_array_equal(core_mask(points, user, (180, 150)), core_mask(points, user, (180, 150), grow=0.1, brow_lift=0.2))


def ring(shape: tuple[int, int], centre: tuple[float, float], radius: float, where: np.ndarray | None = None) -> np.ndarray:
    """(h, w) bool: the pixels between ``radius`` - 1 and ``radius`` + 1 px from ``centre``."""
    ys, xs = np.mgrid[0 : shape[0], 0 : shape[1]]
    d = np.hypot(xs - centre[0], ys - centre[1])
    out = (d >= radius - 1) & (d <= radius + 1)
    return out if where is None else out & where


def test_a_patch_surrounds_the_share_of_directions_it_covers() -> None:
    """Around a centre with x != y: a whole ring between the radii covers every direction,
    the upper half of it half of them, a dot one of 24, a ring beyond the outer radius and
    one inside the inner radius none; the radii themselves count as between."""
    shape, centre = (70, 90), (40.0, 30.0)
    ys, xs = np.mgrid[0:70, 0:90]
    labels = np.zeros(shape, np.int32)
    labels[ring(shape, centre, 15)] = 1
    labels[ring(shape, centre, 25, ys < centre[1] - 0.5)] = 2
    labels[(xs == 40 + 20) & (ys == 30)] = 3  # a single pixel exactly at the outer radius, due right
    labels[ring(shape, centre, 28.5) & ~(labels > 0)] = 4
    labels[ring(shape, centre, 5)] = 5
    labels[(xs == 40) & (ys == 30 + 10)] = 6  # exactly at the inner radius, straight down
    share = _surrounds(labels, 7, np.array(centre), 10.0, 20.0)
    np.testing.assert_allclose(share, [0, 1, 0, 1 / 24, 0, 0, 1 / 24])
    share = _surrounds(labels, 7, np.array(centre), 10.0, 26.0)
    np.testing.assert_allclose(share[[1, 2, 4, 5]], [1.0, 0.5, 0.0, 0.0])


def test_rays_stop_at_the_last_pixel_before_leaving_the_mask() -> None:
    """Along the four axes from an integer centre: the distance to the rectangle's last
    pixel, up to a hole where the ray first leaves it; 0 for a centre outside; a mask that
    reaches the picture's edge ends there; a ray that stays inside all the way gives the
    last radius, whatever the other rays do."""
    mask = np.zeros((60, 80), np.uint8)
    mask[25:45, 23:43] = 1  # from the centre (30, 30): 12 right, 14 down, 7 left, 5 up
    mask[30, 38] = 0  # a hole on the way right, at 8
    directions = np.float32([[1, 0], [0, 1], [-1, 0], [0, -1]])
    np.testing.assert_array_equal(_ray_extent(mask, np.float32([30, 30]), directions, 40.0), [7, 14, 7, 5])
    np.testing.assert_array_equal(_ray_extent(mask, np.float32([5, 5]), directions, 40.0), [0, 0, 0, 0])
    edge = np.zeros((60, 80), np.uint8)
    edge[20:60, 50:80] = 1
    np.testing.assert_array_equal(_ray_extent(edge, np.float32([60, 40]), directions, 40.0), [19, 19, 10, 20])
    np.testing.assert_array_equal(_ray_extent(np.ones((60, 80), np.uint8), np.float32([30, 30]), directions, 6.0), [5, 5, 5, 5])
    np.testing.assert_array_equal(_ray_extent(np.ones((60, 80), np.uint8), np.float32([30, 30]), directions, 35.0), [34, 29, 30, 30])


def test_a_strand_far_from_the_features_is_foreign_and_a_speck_or_a_wing_is_not() -> None:
    """Patches of low skin likelihood on a face: a strand on the cheek, larger than 0.12^2
    squared eye distances and outside the features held loose, is foreign (and grown by a
    pixel); a speck under that area, a wing attached to an eye, and a patch exactly at the
    level are not."""
    _, points = face_crop()
    skin = np.ones((180, 150), np.float32)
    skin[120:140, 10:16] = 0.1  # the strand: 120 px, the area floor 27
    skin[150:154, 120:124] = 0.0  # a speck: 16 px
    skin[58:62, 5:40] = 0.0  # a wing out of the right eye's corner, mostly beyond the loose features
    skin[20:30, 60:90] = 0.3  # at the level: not under it
    strand = np.zeros((180, 150), np.uint8)
    strand[120:140, 10:16] = 1
    expected = cv2.dilate(strand, np.ones((3, 3), np.uint8)) > 0
    np.testing.assert_array_equal(foreign(skin, points), expected)
    np.testing.assert_array_equal(foreign(skin, points, level=0.3, least=0.12), expected)
    assert foreign(skin, points, least=0.3).sum() == 0  # 120 px is under 0.3^2 squared eye distances
    assert foreign(skin, points, level=0.31)[25, 75]  # above the level, the forehead patch is foreign too
    alone = np.ones((180, 150), np.float32)
    alone[120:140, 10:16] = 0.1
    np.testing.assert_array_equal(foreign(alone, points), expected)  # the only patch


def test_no_candidate_is_nothing_foreign() -> None:
    """Skin everywhere: an all-False (h, w) bool mask."""
    _, points = face_crop()
    out = foreign(np.ones((180, 150), np.float32), points)
    assert out.dtype == bool and out.shape == (180, 150) and not out.any()


def test_the_regions_boundary_runs_through_skin_inside_what_was_warped() -> None:
    """Flat, identical pictures whose skin likelihood is zero in a band across the core's
    edge: the boundary leaves the features only as far as the band, so the region takes
    most of the band within the faces' outline and nothing 10 px or more beyond the core;
    and it never leaves ``valid``."""
    _, points = face_crop()
    shape = (180, 150)
    core, limit = core_mask(points, points, shape), outline_mask(points, shape) > 0
    beyond = cv2.distanceTransform((core == 0).astype(np.uint8), cv2.DIST_L2, 5)
    within = cv2.distanceTransform(core, cv2.DIST_L2, 5)
    band = ((beyond > 0) & (beyond <= 5)) | ((core > 0) & (within <= 3))
    skin = np.ones(shape, np.float32)
    skin[band] = 0
    flat = np.full(shape + (3,), (150, 110, 90), np.uint8)
    everywhere = np.ones(shape, bool)
    region = replaced_region(flat, flat, everywhere, points, points, skin=(skin, skin)) > 0
    assert region[band & limit & (core == 0)].mean() > 0.75  # 0.82
    far = (beyond > 10) & limit
    assert far.sum() > 300 and not region[far].any()
    assert not region[~limit].any()  # within both faces' outlines
    valid = everywhere.copy()
    valid[:, 90:] = False
    assert not (replaced_region(flat, flat, valid, points, points, skin=(skin, skin)) > 0)[~valid].any()


def test_the_skin_models_spread_is_the_scaled_median_absolute_deviation() -> None:
    """Skin of three greys, 30/40/30 in a fine pattern: the model's lightness is the middle
    grey's (the median) with a spread of 1.4826 times the median absolute deviation, the
    smaller of the two steps; grey has no chroma."""
    picture, points, _ = painted_face((30, 90, 200))
    sample = outline_mask(points, (180, 150), forehead=0.35, shrink=0.08) & (1 - feature_mask(points, (180, 150)))
    ys, xs = np.nonzero(sample)
    greys = np.array([100, 130, 160], np.uint8)[np.digitize((ys * 150 + xs) % 10, [3, 7])]
    picture[ys, xs] = greys[:, None]
    lightness = cv2.cvtColor(np.repeat(np.uint8([100, 130, 160])[None, :, None], 3, 2), cv2.COLOR_RGB2LAB)[0, :, 0].astype(np.float64)
    spread = 1.4826 * min(lightness[1] - lightness[0], lightness[2] - lightness[1])
    assert spread > 4  # above the floor
    lab = cv2.cvtColor(picture, cv2.COLOR_RGB2LAB).astype(np.float64)
    d2 = ((lab[..., 0] - lightness[1]) / (3.0 * spread)) ** 2 + ((lab[..., 1] - 128) / 2) ** 2 + ((lab[..., 2] - 128) / 2) ** 2
    np.testing.assert_allclose(skin_likelihood(picture, points), np.exp(-d2 / 18), atol=1e-6)


@pytest.mark.parametrize("scale", [1.0, 0.01])
def test_up_is_the_unit_vector_from_the_chin_to_the_nose_bridge(scale: float) -> None:
    """From landmark 8 towards 27, of length 1 (float32), for a face of any size."""
    points = np.random.default_rng(25).uniform(0, 100, (68, 2)) * scale
    up = up_direction(points)
    assert up.dtype == np.float32
    expected = (points[27] - points[8]) / np.linalg.norm(points[27] - points[8])
    np.testing.assert_allclose(up, expected, atol=1e-6)


def test_a_polygon_mask_is_zero_and_one() -> None:
    """The hull filled with 1 on 0."""
    mask = polygon_mask(np.float32([[5, 5], [30, 8], [18, 25], [10, 20]]), (40, 40))
    assert mask.dtype == np.uint8 and set(np.unique(mask)) == {0, 1} and mask.sum() > 200


def test_the_outline_is_the_face_shrunk_by_its_margin() -> None:
    """Jaw to forehead, shrunk by ``shrink`` eye distances (about 8.7 px here): nothing
    within 7 px of the outline's edge stays, everything 10 px inside it does."""
    _, points = face_crop()
    shape = (180, 150)
    iod = float(inter_ocular(points))
    out = outline_mask(points, shape, forehead=0.45, shrink=0.2)
    whole = outline_mask(points, shape, forehead=0.45, shrink=0.0)
    depth = cv2.distanceTransform(np.pad(whole, 1), cv2.DIST_L2, cv2.DIST_MASK_5)[1:-1, 1:-1]
    assert 0.2 * iod == pytest.approx(8.68, abs=0.01)
    assert not out[(whole > 0) & (depth <= 7)].any() and out[depth >= 10].all()
    assert set(np.unique(shrunk(np.ones((20, 30), np.uint8), 3))) == {1}  # the picture's border does not erode
