"""The multiband compositor: the Laplacian-pyramid blend, the colour-statistics transfer, and
the composite on the portrait with an actor's marks drawn in."""

import cv2
import numpy as np

from streamreen_face.layout import inter_ocular
from streamreen_face.transfer.composite import composite
from streamreen_face.transfer.multiband import laplacian_blend, match_statistics, weighted_stats
from streamreen_face.transfer.region import replaced_region, shading_weights, skin_likelihood

from .test_region import actor_with_marks, box_of_face, user_picture


def transfer_of(user: np.ndarray, actor: np.ndarray, points: np.ndarray, offset=(0, 0)) -> dict:
    """The skin-seam transfer of ``user`` onto ``actor`` (same geometry), its box at ``offset``."""
    seam = replaced_region(actor, user, np.ones(actor.shape[:2], bool), points, points)
    x0, y0 = offset
    return {"box": (x0, y0, x0 + actor.shape[1], y0 + actor.shape[0]), "image": user, "seam": seam,
            "skin": (skin_likelihood(user, points), skin_likelihood(actor, points)),
            "shade": (shading_weights(user, points), shading_weights(actor, points)), "scale": float(inter_ocular(points))}


def test_laplacian_blend_of_identical_images_returns_the_image():
    rng = np.random.default_rng(1)
    image = rng.uniform(0, 255, (97, 130, 3)).astype(np.float32)  # odd sizes: the pyramid's up-sampling must fit
    alpha = rng.uniform(0, 1, (97, 130)).astype(np.float32)
    assert np.abs(laplacian_blend(image, image.copy(), alpha, 4) - image).max() < 1e-3
    other = image[::-1].copy()
    assert np.abs(laplacian_blend(image, other, np.ones_like(alpha), 4) - image).max() < 1e-3
    assert np.abs(laplacian_blend(image, other, np.zeros_like(alpha), 4) - other).max() < 1e-3


def test_multiband_composite_of_identical_pictures_keeps_most_of_the_picture():
    """Not the picture to 1 grey level, as the pure blend is: where the actor has something
    that is not its skin inside the region (brows, eyes, lips, the fringe at the forehead's
    top), the actor's side of the pyramid has it filled with skin, so that the actor's
    features cannot come back in the coarse bands, and the coarse bands cross over within
    half an inter-ocular distance of the boundary; there a feature loses some of its coarse
    contrast (measured 2026-12-17: 13% of the box off by more than 1 grey level, 1% by more
    than 51, 98 at most: at the fringe, the eyes and the mouth's corners)."""
    image, points = box_of_face()
    out = composite(image, transfer_of(image.copy(), image, points), blend="multiband")
    error = np.abs(out.astype(int) - image.astype(int)).max(2)
    assert (error <= 1).mean() > 0.85 and np.percentile(error, 99) <= 55, \
        f"{(error > 1).mean():.3f} of the pixels off by more than 1, 99% within {np.percentile(error, 99)}"


def test_colour_transfer_moves_the_weighted_statistics_onto_the_actors():
    rng = np.random.default_rng(2)
    source = (rng.normal(0, 1, (60, 80, 3)) * (10, 4, 6) + (40, 5, -3)).astype(np.float32)  # gains 1.2, 0.9, 0.85: within the limits
    target = (rng.normal(0, 1, (60, 80, 3)) * (12, 3.6, 5.1) + (55, 9, 2)).astype(np.float32)
    ws = rng.uniform(0, 1, (60, 80)).astype(np.float32)
    wt = rng.uniform(0, 1, (60, 80)).astype(np.float32)
    ws[:, :20] = 0  # pixels outside a face count for nothing
    source[:, :20] = 500
    moved, _ = match_statistics(source, ws, target, wt)
    mean_m, std_m = weighted_stats(moved, ws)
    mean_t, std_t = weighted_stats(target, wt)
    assert np.allclose(mean_m, mean_t, atol=1e-3) and np.allclose(std_m, std_t, rtol=1e-3)


def test_nothing_outside_the_seam_changes():
    actor, points, _ = actor_with_marks()
    user = user_picture(box_of_face()[0])
    frame = np.full((actor.shape[0] + 60, actor.shape[1] + 80, 3), 90, np.uint8)
    frame[30:30 + actor.shape[0], 50:50 + actor.shape[1]] = actor
    transfer = transfer_of(user, actor, points, offset=(50, 30))
    out = composite(frame, transfer, blend="multiband")
    seam = np.zeros(frame.shape[:2], bool)
    seam[30:30 + actor.shape[0], 50:50 + actor.shape[1]] = transfer["seam"] > 0
    assert np.array_equal(out[~seam], frame[~seam])
    assert np.abs(out[seam].astype(int) - frame[seam]).mean() > 2  # the face was replaced (by one in the actor's colours)


def test_inside_the_seam_the_users_detail_and_none_of_the_actors_features():
    """The actor's raised brows and eyeliner wings leave no trace: the result where they were
    drawn is the result on the actor without them (within 25 grey levels on 99% of those
    pixels, the difference of the skin filled in from around against the actor's own skin
    there; the Poisson blend leaves the marks, 127). The user's own freckles, drawn on the
    cheeks and the forehead, keep most of their contrast."""
    actor, points, marks = actor_with_marks()
    clean = box_of_face()[0]
    user = user_picture(clean)
    iod = float(inter_ocular(points))
    freckles = np.zeros(user.shape[:2], np.uint8)
    for p in (points[30] + (-0.45 * iod, 0.05 * iod), points[30] + (0.45 * iod, 0.05 * iod), points[27] + (0.0, -0.55 * iod)):
        cv2.circle(freckles, tuple(np.round(p).astype(int)), max(int(0.03 * iod), 2), 1, -1)
    user[freckles > 0] = (user[freckles > 0] * 0.5).astype(np.uint8)
    transfer = transfer_of(user, actor, points)
    with_marks = composite(actor, transfer, blend="multiband")
    without = composite(clean, dict(transfer, skin=(transfer["skin"][0], skin_likelihood(clean, points)),
                                    shade=(transfer["shade"][0], shading_weights(clean, points))), blend="multiband")
    seam = transfer["seam"] > 0
    inner = cv2.erode(seam.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0
    assert (marks & inner).sum() > 0.85 * marks.sum()  # the brows' outer tips may pass the outline (test_region.py)
    trace = np.abs(with_marks.astype(int) - without.astype(int)).max(2)[marks & inner]
    assert np.percentile(trace, 99) <= 25, f"the actor's marks show through by up to {trace.max()} grey levels"
    grey = lambda im: cv2.cvtColor(im, cv2.COLOR_RGB2GRAY).astype(float)  # noqa: E731
    ring = (cv2.dilate(freckles, np.ones((9, 9), np.uint8)) > 0) & (freckles == 0)
    contrast = lambda im: grey(im)[ring].mean() - grey(im)[freckles > 0].mean()  # noqa: E731
    assert contrast(with_marks) > 0.7 * contrast(user), f"freckles {contrast(with_marks):.1f} against the user's {contrast(user):.1f}"


def test_the_seams_edge_is_the_actors_own_where_the_actor_is_not_skin():
    """Where the region's boundary runs through something of the actor's that is not skin
    (hair over the temples), the composite hands over to the actor's own pixels: the
    actor's side of the pyramid has that hair filled with skin, and a hard cut at the
    boundary showed the fill as a pale patch with a straight edge (on d3.mp4 onto d10.mp4,
    2026-12-18: 108 grey levels at the 90th percentile of the boundary's inner ring)."""
    actor, points, _ = actor_with_marks()
    user = user_picture(box_of_face()[0])
    seam = transfer_of(user, actor, points)["seam"] > 0
    edge = seam & ~(cv2.erode(seam.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
    hair = np.zeros(seam.shape, bool)
    hair[:, : int(points[0, 0]) + 12] = True  # a dark lock down one side, over the seam's edge
    hair[:, int(points[16, 0]) - 12:] = True
    actor = actor.copy()
    actor[hair] = (40, 30, 25)
    out = composite(actor, transfer_of(user, actor, points), blend="multiband")
    on_edge = edge & hair
    assert on_edge.sum() > 20
    jump = np.abs(out.astype(int) - actor.astype(int)).max(2)[on_edge]
    assert np.percentile(jump, 99) <= 8, f"the seam's edge departs from the actor's hair by up to {jump.max()} grey levels"
