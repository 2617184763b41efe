"""The replaced region and the skin-bounded composite, on the portrait with marks drawn in."""

import itertools

import cv2
import numpy as np
import pytest

from streamreen_face.layout import LEFT_EYE, RIGHT_EYE, inter_ocular
from streamreen_face.transfer.composite import composite
from streamreen_face.transfer.lowpass import gaussian_blur, smooth_within
from streamreen_face.transfer.face import _hair_filled
from streamreen_face.transfer.region import (COLOURED_GROUPS, closed_path, core_mask, entering, eye_lines, feature_mask, foreign, grown, lifted_brows, outline_mask,
                                             off_features, polygon_mask, shrunk, replaced_region, shading_weights, skin_likelihood,
                                             socket_zone)

from ..synthetic import portrait, portrait_landmarks

DARK = (40, 25, 20)


SCALE = 2.5  # the portrait's face (43 px between the eyes) as large as the footage's (100-120 px)


def box_of_face():
    """The portrait and its landmarks cropped to the face box the warper would use, enlarged."""
    image, points = portrait(), portrait_landmarks()
    lo = np.floor(np.vstack([points, lifted_brows(points, 0.7)]).min(0)).astype(int) - 4
    hi = np.ceil(points.max(0)).astype(int) + 5
    crop = cv2.resize(image[lo[1]:hi[1], lo[0]:hi[0]], None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_CUBIC)
    return crop, ((points - lo) * SCALE).astype(np.float32)


def actor_with_marks():
    """The portrait as an actor whose brows sit higher than the landmarks say (by 0.18
    inter-ocular distances, as dlib fits raised brows) and who wears eyeliner wings; the
    marks' own mask (h, w) bool."""
    image, points = box_of_face()
    iod = float(inter_ocular(points))
    marks = np.zeros(image.shape[:2], np.uint8)
    for brow in (np.arange(17, 22), np.arange(22, 27)):
        cv2.polylines(marks, [np.round(lifted_brows(points, 0.18)[brow - 17]).astype(np.int32)], False, 1, max(int(0.06 * iod), 2))
    for outer, inner in ((36, 39), (45, 42)):
        direction = (points[outer] - points[inner]) / np.linalg.norm(points[outer] - points[inner])
        tip = points[outer] + 0.22 * iod * direction + np.array([0, -0.08 * iod])
        cv2.line(marks, tuple(np.round(points[outer]).astype(int)), tuple(np.round(tip).astype(int)), 1, 2)
    image[marks > 0] = DARK
    return image, points, marks > 0


def user_picture(image):
    """Another 'user': the same geometry, warmer and darker skin."""
    return np.clip(image.astype(np.float32) * (0.85, 0.75, 0.65), 0, 255).astype(np.uint8)


def test_closed_path_finds_the_cheap_ring_and_closes():
    angles, steps = 40, 12
    cost = np.ones((angles, steps), np.float32)
    want = (6 + np.round(3 * np.sin(np.arange(angles) * 2 * np.pi / angles))).astype(int)
    cost[np.arange(angles), want] = 0.0
    path = closed_path(cost)
    assert np.array_equal(path, want)
    assert np.abs(np.diff(np.r_[path, path[0]])).max() <= 1  # steps of one row, around and back


def test_core_holds_both_faces_features_and_the_outline_keeps_hair_out():
    _, points = box_of_face()
    shape = (400, 400)
    moved = points + np.array([6.0, -4.0], np.float32)
    core = core_mask(points, moved, shape)
    for p in np.vstack([points[17:68], moved[17:68], lifted_brows(points, 0.15)]):
        assert core[int(round(p[1])), int(round(p[0]))], "a feature outside the core"
    outline = outline_mask(points, shape)
    assert outline.sum() > core.sum() * 0.9
    assert not outline[0, :].any(), "the outline stays below the forehead line"


def test_region_takes_every_actor_mark_and_its_boundary_runs_through_skin():
    actor, points, marks = actor_with_marks()
    user = user_picture(box_of_face()[0])
    valid = np.ones(actor.shape[:2], bool)
    region = replaced_region(actor, user, valid, points, points) > 0
    # the brows' outer tips, where they pass the face's outline, may stay (docs/transfer.md)
    assert region[marks].mean() > 0.95, f"{(~region[marks]).sum()} pixels of the actor's raised brows and wings stay outside"
    boundary = region ^ (cv2.erode(region.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
    skin_actor = skin_likelihood(actor, points)
    skin_user = skin_likelihood(user, points)
    crossed = (boundary & marks).sum()  # where the brows' outer tips pass the face's outline (docs/transfer.md)
    assert crossed < 0.03 * marks.sum(), f"the boundary crosses a drawn feature on {crossed} of {marks.sum()} pixels"
    assert np.median(skin_actor[boundary]) > 0.5 and np.median(skin_user[boundary]) > 0.5
    features = np.zeros(actor.shape[:2], np.uint8)
    for group in (RIGHT_EYE, LEFT_EYE, np.arange(48, 60), np.arange(17, 27)):
        cv2.fillConvexPoly(features, cv2.convexHull(np.round(points[group]).astype(np.int32)), 1)
    assert region[features > 0].all(), "every landmarked feature is replaced"


def test_eyeliner_wings_and_raised_brows_are_the_faces_own():
    actor, points, marks = actor_with_marks()
    occluders = foreign(skin_likelihood(actor, points), points)
    assert occluders[marks].mean() < 0.05, "the eyeliner wings and raised brows would stay on top as occluders"


def test_composite_with_skin_of_identical_pictures_returns_the_picture():
    """With everything the warper hands on for the skin seam: shading, the eye sockets and
    the lines at the eyes (the sockets' exchange at the default half: the user's side
    counts every pixel off the features, the actor's only skin, so it moves the picture
    by up to 4 grey levels here)."""
    image, points = box_of_face()
    shape = image.shape[:2]
    seam = replaced_region(image, image, np.ones(shape, bool), points, points)
    skin = (skin_likelihood(image, points), skin_likelihood(image, points))
    shade = (shading_weights(image, points), shading_weights(image, points))
    transfer = {"box": (0, 0, shape[1], shape[0]), "image": image.copy(), "seam": seam, "skin": skin,
                "shade": shade, "scale": float(inter_ocular(points)),
                "sockets": (socket_zone(points, shape), (1 - feature_mask(points, shape, grow=0.04)).astype(np.float32)),
                "eye_lines": eye_lines(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), points)}
    out = composite(image, transfer)
    assert np.abs(out.astype(int) - image.astype(int)).max() <= 4  # the colour space's rounding


def test_shading_exchange_removes_the_users_dark_sockets():
    """A user whose skin around the eyes is 40% darker (shadowed sockets): exchanging the
    coarse shading brings the result's sockets towards the actor's brightness, the more the
    finer the low-pass (at the default 0.5 inter-ocular distances only a little: a
    socket is smaller than that)."""
    actor, points = box_of_face()
    iod = float(inter_ocular(points))
    sockets = np.zeros(actor.shape[:2], np.float32)
    for eye in (RIGHT_EYE, LEFT_EYE):
        cv2.ellipse(sockets, tuple(np.round(points[eye].mean(0)).astype(int)), (int(0.4 * iod), int(0.3 * iod)), 0, 0, 360, 1.0, -1)
    sockets = cv2.GaussianBlur(sockets, (0, 0), 0.1 * iod)
    user = np.clip(actor * (1 - 0.4 * sockets)[..., None], 0, 255).astype(np.uint8)
    seam = replaced_region(actor, user, np.ones(actor.shape[:2], bool), points, points)
    transfer = {"box": (0, 0, actor.shape[1], actor.shape[0]), "image": user, "seam": seam,
                "skin": (skin_likelihood(user, points), skin_likelihood(actor, points)),
                "shade": (shading_weights(user, points), shading_weights(actor, points)), "scale": iod}
    ring = (sockets > 0.5) & (shading_weights(actor, points) > 0.5)
    grey = lambda im: cv2.cvtColor(im, cv2.COLOR_RGB2GRAY).astype(float)[ring].mean()  # noqa: E731
    kept = grey(composite(actor, transfer, shading=0.0))
    coarse = grey(composite(actor, transfer, shading=0.5))
    fine = grey(composite(actor, transfer, shading=0.2))
    assert grey(actor) - kept > 15, "with the user's own shading the sockets come out dark"
    assert kept < coarse < fine < grey(actor)
    assert grey(actor) - fine < 0.75 * (grey(actor) - kept)


def test_eye_lines_are_the_wings_and_lashes_that_join_an_eye_not_hair_or_strands():
    """The actor with eyeliner wings drawn from the eyes' outer corners, a broad dark patch
    of hair at one temple and a thin dark strand that joins no eye, below the other: the
    wings are found, the hair and the strand are not."""
    actor, points, marks = actor_with_marks()
    iod = float(inter_ocular(points))
    wings = marks.copy()
    for brow in (np.arange(17, 22), np.arange(22, 27)):  # the brows of the marks are not wings
        wings &= ~(grown(polygon_mask(np.vstack([points[brow], lifted_brows(points, 0.3)[brow - 17]]), marks.shape), 0.05 * iod) > 0)
    hair = np.zeros(marks.shape, np.uint8)
    corner = points[36] + np.float32([-0.3 * iod, -0.15 * iod])
    cv2.circle(hair, tuple(int(v) for v in np.round(corner)), int(0.12 * iod), 1, -1)
    strand = np.zeros(marks.shape, np.uint8)
    start = points[45] + np.float32([-0.05 * iod, 0.25 * iod])
    cv2.line(strand, tuple(int(v) for v in np.round(start)), tuple(int(v) for v in np.round(start + [0.25 * iod, 0.0])), 1, 2)
    actor[(hair > 0) | (strand > 0)] = DARK
    found = eye_lines(cv2.cvtColor(actor, cv2.COLOR_RGB2GRAY), points)
    assert wings.sum() > 20 and found[wings].mean() > 0.8
    assert found[cv2.erode(hair, np.ones((5, 5), np.uint8)) > 0].mean() < 0.05
    assert not found[strand > 0].any()
    eyes = (polygon_mask(points[RIGHT_EYE], marks.shape) | polygon_mask(points[LEFT_EYE], marks.shape)) > 0
    assert not found[eyes].any()


def test_the_socket_zone_holds_the_eyes_and_fades_out_by_a_third_of_their_distance():
    _, points = box_of_face()
    iod = float(inter_ocular(points))
    zone = socket_zone(points, (328, 252))
    assert zone.dtype == np.float32 and zone.shape == (328, 252) and 0 <= zone.min() and zone.max() <= 1
    for eye in (RIGHT_EYE, LEFT_EYE):
        x, y = np.round(points[eye].mean(0)).astype(int)
        bottom = int(np.ceil(points[eye][:, 1].max()))  # the lower lid's lowest point
        assert zone[y, x] == 1 and zone[bottom + round(0.1 * iod), x] == 1  # the eye and the skin just under it
        below = [zone[bottom + round(k * iod), x] for k in (0.15, 0.2, 0.25)]  # fading with the distance
        assert 1 > below[0] > below[1] > below[2] > 0
        assert zone[bottom + round(0.32 * iod), x] == 0
    mouth = np.round(points[48:68].mean(0)).astype(int)
    assert zone[mouth[1], mouth[0]] == 0


def test_socket_exchange_removes_the_users_rings_round_the_eyes_and_keeps_the_eyes():
    """A user with dark rings round the eyes (the skin 40% darker, a blurred ellipse of
    0.4 by 0.3 inter-ocular distances): exchanging the finer shading of the socket zone
    takes away more than half of the ring's darkness that the coarse exchange leaves; the
    eyes keep their contrast and nothing changes away from the zone; half of it takes away
    less."""
    actor, points = box_of_face()
    iod, shape = float(inter_ocular(points)), actor.shape[:2]
    ring = np.zeros(shape, np.float32)
    for eye in (RIGHT_EYE, LEFT_EYE):
        cv2.ellipse(ring, tuple(np.round(points[eye].mean(0)).astype(int)), (int(0.4 * iod), int(0.3 * iod)), 0, 0, 360, 1.0, -1)
    ring = cv2.GaussianBlur(ring, (0, 0), 0.1 * iod)
    user = np.clip(actor * (1 - 0.4 * ring)[..., None], 0, 255).astype(np.uint8)
    seam = replaced_region(actor, user, np.ones(shape, bool), points, points)
    transfer = {"box": (0, 0, shape[1], shape[0]), "image": user, "seam": seam,
                "skin": (skin_likelihood(user, points), skin_likelihood(actor, points)),
                "shade": (shading_weights(user, points), shading_weights(actor, points)), "scale": iod,
                "sockets": (socket_zone(points, shape), (1 - feature_mask(points, shape, grow=0.04)).astype(np.float32))}
    grey = lambda im: cv2.cvtColor(im, cv2.COLOR_RGB2GRAY).astype(float)  # noqa: E731
    skin_ring = (ring > 0.5) & (feature_mask(points, shape, grow=0.04) == 0)
    eyes = (polygon_mask(points[RIGHT_EYE], shape) | polygon_mask(points[LEFT_EYE], shape)) > 0
    without, half, with_sockets = (composite(actor, transfer, sockets=share, detail=0.0) for share in (0.0, 0.5, 1.0))
    left = [grey(actor)[skin_ring].mean() - grey(out)[skin_ring].mean() for out in (without, half, with_sockets)]
    assert left[0] > 20, "the coarse exchange alone leaves the rings dark"
    assert left[2] < 0.5 * left[0] and left[2] < left[1] < left[0]
    assert grey(with_sockets)[eyes].std() >= 0.9 * grey(without)[eyes].std()
    away = (socket_zone(points, shape) == 0) & (seam > 0)
    assert np.abs(grey(with_sockets) - grey(without))[away].max() <= 1  # the colour space's rounding


def test_growing_and_shrinking_match_a_disc_and_cost_the_same_at_any_radius():
    mask = np.zeros((160, 200), np.uint8)
    cv2.fillConvexPoly(mask, np.array([[40, 30], [150, 50], [120, 130], [60, 110]], np.int32), 1)
    for radius in (1, 4, 12, 25):
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
        for ours, theirs in ((grown(mask, radius), cv2.dilate(mask, disc)), (shrunk(mask, radius), cv2.erode(mask, disc))):
            assert ours.dtype == np.uint8 and set(np.unique(ours)) <= {0, 1}
            assert np.count_nonzero(ours != theirs) <= 0.03 * max(np.count_nonzero(theirs), 1) + 8, radius
    assert shrunk(np.ones((20, 20), np.uint8), 5).all()  # the picture's border does not erode
    assert not grown(np.zeros((20, 20), np.uint8), 5).any()


def test_the_cheapest_closed_path_is_found():
    rng = np.random.default_rng(3)
    for _ in range(20):
        cost = rng.random((5, 4))
        path = closed_path(cost)
        steps = np.abs(np.diff(np.append(path, path[0])))
        assert (steps <= 1).all()
        best = min(sum(cost[a, p[a]] for a in range(5)) for p in itertools.product(range(4), repeat=5)
                   if (np.abs(np.diff(np.append(p, p[0]))) <= 1).all())
        assert sum(cost[a, path[a]] for a in range(5)) == pytest.approx(best)


def test_a_wide_blur_on_a_scaled_down_picture_matches_the_full_one():
    rng = np.random.default_rng(1)
    picture = cv2.GaussianBlur(rng.random((220, 190, 3)).astype(np.float32) * 255, (0, 0), 6)
    for sigma in (2.0, 9.0, 40.0, 180.0):
        full = cv2.GaussianBlur(picture, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)
        assert np.abs(gaussian_blur(picture, sigma) - full).max() < 1.0, sigma


def test_the_users_hair_at_the_seam_does_not_lighten_the_face_beside_it():
    """A user whose dark hair crosses the side of the seam, at the cheek: the Poisson
    membrane is the boundary's actor-minus-user difference, so the hair, taken as the
    user's boundary value, would pour the opposite of its darkness into the cheek beside it
    as a bright patch (seen on the footage: a white patch over a brow, below the user's
    hairline). With the user's non-skin at the boundary filled from the skin around it, the
    cheek beside the hair comes out as it does for the same user without the hair."""
    actor, points = box_of_face()
    iod = float(inter_ocular(points))
    clean = user_picture(actor)
    seam = replaced_region(actor, clean, np.ones(actor.shape[:2], bool), points, points)
    row = int(points[30, 1])
    left = int(np.nonzero(seam[row])[0][0])
    hair = np.zeros(actor.shape[:2], np.uint8)
    cv2.ellipse(hair, (left, row), (int(0.12 * iod), int(0.3 * iod)), 0, 0, 360, 1, -1)
    haired = clean.copy()
    haired[hair > 0] = DARK

    def composited(user):
        transfer = {"box": (0, 0, actor.shape[1], actor.shape[0]), "image": user, "seam": seam,
                    "skin": (skin_likelihood(user, points), skin_likelihood(actor, points)),
                    "shade": (shading_weights(user, points), shading_weights(actor, points)), "scale": iod}
        return cv2.cvtColor(composite(actor, transfer, shading=0.0), cv2.COLOR_RGB2GRAY).astype(float)

    beside = np.zeros(actor.shape[:2], bool)
    beside[row - int(0.2 * iod):row + int(0.2 * iod), left + int(0.15 * iod):left + int(0.4 * iod)] = True
    beside &= (seam > 0) & (hair == 0)
    assert beside.sum() > 300
    change = composited(haired)[beside] - composited(clean)[beside]
    assert np.abs(change).mean() < 6 and np.percentile(np.abs(change), 95) < 12  # before the fill: 58.9 and 85


def full_size_smooth_within(values, weights, sigma):
    """The normalized convolution of ``smooth_within`` worked out at full size (the reference)."""
    w = weights.astype(np.float32)
    near, wide = gaussian_blur(w, sigma), gaussian_blur(w, 4 * sigma)
    num_near, num_wide = gaussian_blur(values * w[..., None], sigma), gaussian_blur(values * w[..., None], 4 * sigma)
    trust = np.clip(near / 0.2, 0, 1)[..., None]
    return trust * num_near / np.maximum(near, 1e-6)[..., None] + (1 - trust) * num_wide / np.maximum(wide, 1e-6)[..., None]


@pytest.mark.parametrize("sigma", [4.0, 9.0, 20.0, 50.0])
def test_a_low_pass_over_the_skin_worked_out_scaled_down_matches_the_full_size_one(sigma):
    """``smooth_within`` runs a wide low-pass on the picture scaled down to its scale; on
    the portrait's skin it agrees with the full-size computation to within a hundredth of
    the picture's range, also where only some pixels are asked for (``at``)."""
    image, points = box_of_face()
    values = image.astype(np.float32)
    weights = shading_weights(image, points)
    reference = full_size_smooth_within(values, weights, sigma)
    out = smooth_within(values, weights, sigma)
    skin = weights > 0.3
    assert out.shape == values.shape
    assert np.abs(out - reference)[skin].max() < 0.01 * 255
    at = skin & (np.arange(image.shape[1])[None, :] % 7 == 0)
    assert np.array_equal(smooth_within(values, weights, sigma, at=at), out[at])


def test_wings_inside_the_feather_are_replaced_whole():
    """A seam that ends 6 px past the actor's eyeliner wings' tips, as where the face's
    outline stops it: the 9 px feather alone lets the wings' tips through; with the lines at
    the eyes handed on, the result where the wings were is within 25 grey levels of the
    result on the actor without them on 95% of their pixels."""
    actor, points, marks = actor_with_marks()
    clean = box_of_face()[0]
    user = user_picture(clean)
    iod, shape = float(inter_ocular(points)), actor.shape[:2]
    wings = marks & (np.abs(np.arange(shape[0])[:, None] - points[36:48, 1].mean()) < 0.2 * iod)
    xs = np.nonzero(wings)[1]
    seam = replaced_region(actor, user, np.ones(shape, bool), points, points)
    seam[:, : xs.min() - 6] = 0
    seam[:, xs.max() + 7:] = 0
    transfer = {"box": (0, 0, shape[1], shape[0]), "image": user, "seam": seam,
                "skin": (skin_likelihood(user, points), skin_likelihood(actor, points)),
                "shade": (shading_weights(user, points), shading_weights(actor, points)), "scale": iod}
    without_marks = composite(clean, dict(transfer, skin=(transfer["skin"][0], skin_likelihood(clean, points)),
                                          shade=(transfer["shade"][0], shading_weights(clean, points))))
    lines = eye_lines(cv2.cvtColor(actor, cv2.COLOR_RGB2GRAY), points)
    trace = [np.abs(composite(actor, t).astype(int) - without_marks.astype(int)).max(2)[wings]
             for t in (transfer, dict(transfer, eye_lines=lines))]
    assert np.percentile(trace[0], 95) > 60, "the feather lets the wings' tips through"
    assert np.percentile(trace[1], 95) <= 25, f"the wings show through by {np.percentile(trace[1], 95)} grey levels"


def test_the_features_that_are_not_skin_leave_the_nose_in():
    """The highlights' weights: the nose is skin (a highlight on it must be bounded), the
    eyes, brows and lips are not."""
    image, points = box_of_face()
    every, coloured = off_features(points, image.shape[:2]), off_features(points, image.shape[:2], COLOURED_GROUPS)
    tip = tuple(np.round(points[30]).astype(int))[::-1]
    eye = tuple(np.round(points[36:42].mean(0)).astype(int))[::-1]
    mouth = tuple(np.round(points[60:68].mean(0)).astype(int))[::-1]
    assert every[tip] == 0 and coloured[tip] == 1
    assert every[eye] == coloured[eye] == 0 and every[mouth] == coloured[mouth] == 0


def strand_into_the_region():
    """The portrait, its landmarks, its replaced region (the picture onto itself), and a
    strand of hair 0.1 inter-ocular distances thick drawn across the cheek from outside the
    region to 0.45 of them inside it; with the strand's own mask (h, w) bool and each pixel's
    distance from the region's edge in inter-ocular distances (h, w) float32."""
    image, points = box_of_face()
    iod, shape = float(inter_ocular(points)), image.shape[:2]
    region = replaced_region(image, image, np.ones(shape, bool), points, points)
    depth = cv2.distanceTransform(region, cv2.DIST_L2, cv2.DIST_MASK_5) / iod
    y = int(round(points[30][1]))
    row = np.nonzero(region[y])[0]
    strand = np.zeros(shape, np.uint8)
    cv2.line(strand, (int(row[0] - 0.15 * iod), y), (int(row[0] + 0.45 * iod), y), 1, max(int(0.1 * iod), 3))
    return image, points, region, strand > 0, depth


def test_what_enters_the_region_from_its_edge_and_is_not_skin_is_taken_near_the_edge():
    """A strand under the skin level that enters the region from its edge is taken up to 0.2
    inter-ocular distances in, with its soft edge (2 px at 0.6); a dark patch that lies as
    near the edge but does not touch it is not, nor any feature, nor the strand's deeper part,
    nor a shadowed socket that another strand joins to the edge, nor a dark patch beside the
    glasses rims kept on top (one a hole in the region, one reaching in from outside it)."""
    image, points, region, strand, depth = strand_into_the_region()
    iod, shape = float(inter_ocular(points)), region.shape
    skin = np.ones(shape, np.float32)
    soft = (cv2.dilate(strand.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0) & ~strand
    skin[soft] = 0.6
    skin[strand] = 0.2
    patch = np.zeros(shape, np.uint8)
    y = int(round(points[30][1]))
    centre = (int(np.nonzero(region[y])[0][-1] - 0.13 * iod), y)  # the other cheek, near the edge
    cv2.circle(patch, centre, int(0.05 * iod), 1, -1)
    skin[patch > 0] = 0.2
    sockets = socket_zone(points, shape) > 0
    skin[sockets] = 0.2  # shadowed sockets, joined to the region's edge by a second strand
    corner = points[36]
    edge_x = np.nonzero(region[int(round(corner[1]))])[0][0]
    cv2.line(skin, (int(edge_x - 0.1 * iod), int(round(corner[1]))), tuple(int(v) for v in np.round(corner)), 0.2, max(int(0.06 * iod), 2))
    rim = np.zeros(shape, np.uint8)  # a hole where the actor's glasses rim is kept, and a dark patch beside it
    top = points[27] + np.float32([0.0, -0.15 * iod])
    cv2.line(rim, tuple(int(v) for v in np.round(top - [0.2 * iod, 0])), tuple(int(v) for v in np.round(top + [0.2 * iod, 0])), 1, 3)
    y = int(round(points[19][1]))  # and a rim's arm from outside the region, at the brows' height
    x = np.nonzero(region[y])[0][0]
    cv2.line(rim, (int(x - 0.1 * iod), y), (int(x + 0.25 * iod), y), 1, 3)
    beside = (cv2.dilate(rim, np.ones((9, 9), np.uint8)) > 0) & (rim == 0) & (depth > 0.05)  # off the region's own edge
    region = region * (1 - rim)
    skin[beside] = 0.2
    features = feature_mask(points, shape, grow=0.04) > 0
    skin[features] = 0.1
    taken = entering(region, skin, points, kept=rim > 0)
    inside = (region > 0) & ~features
    assert taken[strand & inside & (depth <= 0.18)].mean() > 0.99
    assert taken[soft & inside & (depth <= 0.18)].mean() > 0.99
    assert not taken[depth > 0.21].any()
    assert (depth[patch > 0] < 0.2).all() and (depth[patch > 0] > 0.05).all()
    assert not taken[patch > 0].any() and not taken[features].any() and not taken[region == 0].any()
    assert not taken[sockets].any() and not taken[beside].any()


def test_the_users_hair_at_the_regions_edge_is_filled_with_her_skin():
    """The strand painted dark grey on the user's picture: where it enters the region it
    comes out as the skin around it (within 20 grey levels of the picture without it, where
    it was over 100 darker), and no pixel changes further than 0.08 inter-ocular distances
    from what :func:`entering` takes."""
    image, points, region, strand, depth = strand_into_the_region()
    user = image.copy()
    user[strand] = (30, 30, 30)
    skin = skin_likelihood(user, points)
    filled = _hair_filled(user, region > 0, skin, points)
    grey = lambda im: cv2.cvtColor(im, cv2.COLOR_RGB2GRAY).astype(float)  # noqa: E731
    near = strand & (region > 0) & (depth <= 0.15)
    assert near.sum() > 50 and np.abs(grey(user) - grey(image))[near].mean() > 100
    assert np.abs(grey(filled) - grey(image))[near].mean() < 20
    changed = np.abs(filled.astype(int) - user.astype(int)).max(-1) > 0
    beyond = cv2.distanceTransform((~entering(region, skin, points)).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5)
    assert not changed[beyond > 0.08 * float(inter_ocular(points))].any()  # the fill's fade
