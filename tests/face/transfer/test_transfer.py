"""Shape transfer, warping, colour space, Poisson blending and compositing, with known answers."""

import cv2
import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from streamreen_face.transfer.colorspace import _BACKWARD, A_INV, perceptual_to_rgb8, to_perceptual
from streamreen_face.transfer.masks import seam_mask, target_mask
from streamreen_face.transfer.poisson import blend_box, solve_box
from streamreen_face.transfer.shape_transfer import betas, smoothed_target, transfer_shape
from streamreen_face.transfer.composite import composite
from streamreen_face.transfer.warp import TriangleRaster, triangle_affines, triangulate, warp, with_ring

from ..synthetic import portrait, portrait_landmarks, portrait_seam


def test_smoothing_and_betas():
    a, b, c = (np.full((68, 2), v, np.float32) for v in (0.0, 1.0, 2.0))
    assert np.allclose(smoothed_target(a, b, c), 1.0)
    assert np.allclose(smoothed_target(None, b, c), 0.9 * 1 + 0.1 * 2)
    assert betas(10, 10, 20) == (1.0, 0.0) and betas(20, 10, 20) == (0.0, 1.0)
    assert betas(15, 10, 20) == (0.5, 0.5) and betas(12, None, 20) == (0.0, 1.0) and betas(12, 10, None) == (1.0, 0.0)


def test_shape_transfer_closed_form():
    rng = np.random.default_rng(0)
    target = rng.uniform(100, 200, (68, 2)).astype(np.float32)
    source = target * 0.5 + 30 + rng.normal(0, 2, (68, 2)).astype(np.float32)  # another face, another place
    assert np.allclose(transfer_shape(target, [(source, 1.0)], w_nr=1.0), target, atol=1e-4)
    only_source = transfer_shape(target, [(source, 1.0)], w_nr=0.0)
    # the source shape, globally aligned to the target: its residual is the non-affine part only
    assert np.abs(only_source - target).mean() < 5
    mixed = transfer_shape(target, [(source, 1.0)], w_nr=0.65)
    assert np.allclose(mixed, 0.65 * target + 0.35 * only_source, atol=1e-3)
    # the closed form is the minimizer: any perturbation raises the energy
    def energy(x):
        return 0.65 * ((x - target) ** 2).sum() + 0.35 * ((x - only_source) ** 2).sum()
    assert energy(mixed) < energy(mixed + rng.normal(0, 0.5, mixed.shape))


def test_triangulation_covers_the_face_once():
    ref = with_ring(portrait_landmarks())
    tris = triangulate(ref)
    assert tris.shape[1] == 3 and len(tris) > 100
    raster = TriangleRaster(ref, tris, (512, 512))
    hull = np.zeros((512, 512), np.uint8)
    cv2.fillConvexPoly(hull, cv2.convexHull(np.round(ref).astype(np.int32)), 1)
    x0, y0, x1, y1 = raster.box
    inner = cv2.erode(hull, np.ones((5, 5), np.uint8))[y0:y1, x0:x1] > 0
    assert raster.inside[inner].all()


def test_warp_between_identical_shapes_returns_the_image():
    image = portrait()
    ref = with_ring(portrait_landmarks())
    tris = triangulate(ref)
    raster = TriangleRaster(ref, tris, image.shape[:2])
    out = warp(image, raster, triangle_affines(ref, ref, tris))
    x0, y0, x1, y1 = raster.box
    inside = raster.inside
    assert np.abs(out[inside].astype(int) - image[y0:y1, x0:x1][inside].astype(int)).max() <= 1


def test_triangulated_warp_of_an_affine_motion_matches_warp_affine():
    image = portrait()
    src = with_ring(portrait_landmarks())
    m = np.array([[1.05, 0.08, -12.0], [-0.06, 0.97, 9.0]])
    dst = src @ m[:, :2].T + m[:, 2]
    tris = triangulate(src)
    raster = TriangleRaster(dst, tris, image.shape[:2])
    ours = warp(image, raster, triangle_affines(dst, src, tris))
    reference = cv2.warpAffine(image, m, (512, 512), flags=cv2.INTER_LINEAR)
    x0, y0, x1, y1 = raster.box
    inner = cv2.erode(raster.inside.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    diff = np.abs(ours[inner].astype(int) - reference[y0:y1, x0:x1][inner].astype(int))
    assert diff.max() <= 1


def from_perceptual(f):
    """The exact inverse of the float path of to_perceptual, in float64: F to sRGB in [0, 1]."""
    bx = np.exp(np.asarray(f, np.float64) @ A_INV.T)
    c = np.clip(bx @ _BACKWARD.T, 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def test_colour_space_round_trip():
    rng = np.random.default_rng(0)
    rgb = rng.uniform(0.01, 1.0, (64, 64, 3))
    back = from_perceptual(to_perceptual(rgb))
    assert np.abs(back - rgb).max() < 1e-5
    u8 = rng.integers(0, 256, (32, 32, 3), dtype=np.uint8)
    assert np.array_equal(perceptual_to_rgb8(to_perceptual(u8)), u8)
    assert np.isfinite(to_perceptual(np.zeros((2, 2, 3), np.uint8))).all()  # black stays finite


def direct_solve(source, target, mask):
    """The discrete problem solve_box documents, assembled pixel by pixel from its
    definition (guidance from the source on edges touching the mask, from the target
    elsewhere; the ring fixed to the target) and solved with scipy.sparse."""
    h, w = mask.shape
    index = np.arange((h - 2) * (w - 2)).reshape(h - 2, w - 2)
    rows, cols, vals = [], [], []
    rhs = np.zeros((index.size, source.shape[2]))
    for y in range(1, h - 1):
        for x in range(1, w - 1):
            i = index[y - 1, x - 1]
            rows.append(i), cols.append(i), vals.append(4.0)
            for yy, xx in ((y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)):
                guide = source if mask[y, x] or mask[yy, xx] else target
                rhs[i] += guide[y, x] - guide[yy, xx]
                if 0 < yy < h - 1 and 0 < xx < w - 1:
                    rows.append(i), cols.append(index[yy - 1, xx - 1]), vals.append(-1.0)
                else:
                    rhs[i] += target[yy, xx]
    a = scipy.sparse.csr_matrix((vals, (rows, cols)), shape=(index.size, index.size))
    out = target.astype(np.float64).copy()
    for c in range(source.shape[2]):
        out[1:-1, 1:-1, c] = scipy.sparse.linalg.spsolve(a, rhs[:, c]).reshape(h - 2, w - 2)
    return out


def test_poisson_matches_a_direct_sparse_solve():
    rng = np.random.default_rng(1)
    h, w = 23, 31
    source = rng.uniform(0, 1, (h, w, 3)).astype(np.float32)
    target = rng.uniform(0, 1, (h, w, 3)).astype(np.float32)
    for centre in ((15, 11), (3, 2)):  # inside the image; touching two of its borders
        mask = np.zeros((h, w), bool)
        cv2.ellipse(mask.view(np.uint8), centre, (10, 6), 20, 0, 360, 1, -1)
        y0, y1, x0, x1 = blend_box(cv2.boundingRect(mask.view(np.uint8)), mask.shape, margin=2)
        solved = solve_box(source[y0:y1, x0:x1], target[y0:y1, x0:x1], mask[y0:y1, x0:x1])
        exact = direct_solve(source[y0:y1, x0:x1], target[y0:y1, x0:x1], mask[y0:y1, x0:x1])
        assert np.linalg.norm(solved - exact) / np.linalg.norm(exact) < 1e-4


def test_poisson_reproduces_the_source_up_to_a_constant_when_inside():
    rng = np.random.default_rng(2)
    source = cv2.GaussianBlur(rng.uniform(0, 1, (40, 40)).astype(np.float32), (0, 0), 3)
    target = source + 0.3  # the same picture, brighter
    mask = np.zeros((40, 40), bool)
    mask[10:30, 10:30] = True
    y0, y1, x0, x1 = blend_box(cv2.boundingRect(mask.view(np.uint8)), mask.shape)
    solved = solve_box(source[y0:y1, x0:x1, None], target[y0:y1, x0:x1, None], mask[y0:y1, x0:x1])[..., 0]
    assert np.allclose(solved, target[y0:y1, x0:x1], atol=1e-4)  # gradients agree: the target comes back


def test_blending_a_frame_into_itself_returns_it():
    image, (x0, y0, x1, y1), seam = portrait_seam()
    transfer = {"box": (x0, y0, x1, y1), "image": image[y0:y1, x0:x1].copy(), "seam": seam}
    for space in ("perceptual", "rgb"):
        out = composite(image, transfer, 9.0, space)
        assert np.abs(out.astype(int) - image.astype(int)).max() <= 1
    # a seam filling its transfer's whole box: nothing outside the box may be read as source
    transfer = {"box": (x0, y0, x1, y1), "image": image[y0:y1, x0:x1].copy(), "seam": np.ones((y1 - y0, x1 - x0), np.uint8)}
    out = composite(image, transfer, 9.0)
    assert np.abs(out.astype(int) - image.astype(int)).max() <= 1


def test_seam_at_the_image_border_does_not_crash_or_smear():
    image = portrait()
    source = np.full_like(image, 200)
    seam = np.zeros(image.shape[:2], np.uint8)
    seam[0:60, 0:80] = 1  # touches two borders
    transfer = {"box": (0, 0, 120, 100), "image": source[0:100, 0:120], "seam": seam[0:100, 0:120]}
    out = composite(image, transfer, 9.0)
    assert out.shape == image.shape
    far = (slice(200, None), slice(200, None))
    assert np.array_equal(out[far], image[far])  # nothing leaks far from the seam
    near = out[0:60, 0:80].astype(int) - image[0:60, 0:80].astype(int)
    assert np.isfinite(near).all() and np.abs(near).mean() < 40


def test_seam_mask_keeps_the_features_and_stays_in_the_face():
    pts = portrait_landmarks()
    seam = seam_mask(pts, (512, 512))
    for i in list(range(17, 27)) + list(range(36, 68)):
        x, y = np.round(pts[i]).astype(int)
        assert seam[y, x], f"landmark {i} outside the seam"
    crop, (x0, y0, x1, y1) = target_mask(pts, (512, 512))
    actor = np.zeros((512, 512), np.uint8)
    actor[y0:y1, x0:x1] = crop
    assert (seam <= actor).all(), "on the same face, the seam lies inside the actor's feature mask"
