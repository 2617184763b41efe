"""The piecewise-affine warp's parts on small synthetic meshes with a known answer: the
raster's box and masks, its remap maps (8-bit and wide triangle indices), the affines of
degenerate triangles, the triangulation against scipy's Delaunay, and the ring's geometry."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.spatial

from streamreen_face.transfer.warp import RING, TriangleRaster, triangle_affines, triangulate, warp, with_ring


def checkerboard_mesh(rows: int, cols: int, step: float = 6.0, origin: tuple[float, float] = (3.0, 4.0)) -> tuple[np.ndarray, np.ndarray]:
    """Vertices of a (rows + 1) x (cols + 1) grid and the two triangles of every other cell
    (a checkerboard, so that the box holds pixels outside every triangle): (V, 2) float32,
    (K, 3) int32 with K = 2 * ceil(rows * cols / 2)."""
    ys, xs = np.mgrid[0 : rows + 1, 0 : cols + 1]
    vertices = np.stack([xs.ravel() * step + origin[0], ys.ravel() * step + origin[1]], 1).astype(np.float32)
    triangles = []
    for i in range(rows):
        for j in range(cols):
            if (i + j) % 2:
                continue
            a, b, c, d = i * (cols + 1) + j, i * (cols + 1) + j + 1, (i + 1) * (cols + 1) + j, (i + 1) * (cols + 1) + j + 1
            triangles += [[a, b, d], [a, d, c]]
    return vertices, np.array(triangles, np.int32)


def test_the_box_is_the_shapes_bounding_box_within_the_image() -> None:
    """(floor of the minimum, ceiling of the maximum + 1) per axis, clipped to the image,
    for a shape whose x and y ranges differ, and at the image's top-left corner."""
    dst = np.float32([[12.3, 40.6], [30.2, 41.0], [20.5, 57.2]])
    tri = np.int32([[0, 1, 2]])
    assert TriangleRaster(dst, tri, (100, 100)).box == (12, 40, 32, 59)
    corner = np.float32([[0.4, 0.7], [9.5, 0.2], [3.0, 8.1]])
    assert TriangleRaster(corner, tri, (100, 100)).box == (0, 0, 11, 10)
    assert TriangleRaster(dst, tri, (50, 25)).box == (12, 40, 25, 50)
    assert TriangleRaster(dst, tri, (100, 100), clip=(15, 45, 28, 55)).box == (15, 45, 28, 55)


@pytest.mark.parametrize("dst", [np.float32([[120, 10], [140, 12], [130, 30]]), np.float32([[10, 120], [30, 125], [20, 140]])])
def test_a_shape_outside_the_image_rasters_to_nothing(dst: np.ndarray) -> None:
    """A triangle beyond the right or the bottom edge leaves an empty raster."""
    raster = TriangleRaster(dst, np.int32([[0, 1, 2]]), (100, 100))
    assert raster.inside.size == 0


@pytest.mark.parametrize("rows, cols", [(4, 5), (16, 16), (20, 15)])  # 20, 256 and 300 triangles
def test_maps_give_each_triangles_affine_and_minus_one_outside(rows: int, cols: int) -> None:
    """Inside the triangles the maps are each triangle's affine (here a translation of its
    own), outside them exactly (-1, -1): with fewer than 256 triangles, exactly 256, and more."""
    dst, triangles = checkerboard_mesh(rows, cols)
    raster = TriangleRaster(dst, triangles, (200, 200))
    assert 0.3 < raster.inside.mean() < 0.7
    shifts = np.stack([np.arange(len(triangles)) * 0.01, -np.arange(len(triangles)) * 0.02], 1)
    affines = np.zeros((len(triangles), 2, 3))
    affines[:, 0, 0] = affines[:, 1, 1] = 1
    affines[:, :, 2] = shifts
    mx, my = raster.maps(affines)
    x0, y0, x1, y1 = raster.box
    ys, xs = np.mgrid[y0:y1, x0:x1]
    inside = raster.inside
    np.testing.assert_array_equal(mx[~inside], -1)
    np.testing.assert_array_equal(my[~inside], -1)
    # each inside pixel's shift is one of its triangle's: recover k from x and check y agrees
    k = np.round((mx[inside] - xs[inside]) / 0.01)
    assert k.min() >= 0 and k.max() <= len(triangles) - 1 and len(np.unique(k)) == len(triangles)
    np.testing.assert_allclose(mx[inside] - xs[inside], k * 0.01, atol=1e-3)
    np.testing.assert_allclose(my[inside] - ys[inside], -k * 0.02, atol=1e-3)


@pytest.mark.parametrize("rows, cols", [(16, 16), (20, 15)])
def test_a_warp_between_identical_meshes_keeps_the_triangles_and_zeroes_the_rest(rows: int, cols: int) -> None:
    """With 256 and 300 triangles: the image inside them, exactly zero outside."""
    dst, triangles = checkerboard_mesh(rows, cols)
    image = np.random.default_rng(3).integers(1, 256, (200, 200, 3), dtype=np.uint8)
    raster = TriangleRaster(dst, triangles, (200, 200))
    out = warp(image, raster, triangle_affines(dst, dst, triangles))
    x0, y0, x1, y1 = raster.box
    crop = image[y0:y1, x0:x1]
    assert (out[~raster.inside] == 0).all()
    np.testing.assert_array_equal(out[raster.inside], crop[raster.inside])


def test_within_limits_the_mapped_pixels_without_a_clip() -> None:
    """Without a clip, ``within`` is read from the image's top-left corner."""
    dst, triangles = checkerboard_mesh(3, 4)
    within = np.zeros((60, 60), bool)
    within[:, :15] = True
    within[10:13, 20:] = True
    raster = TriangleRaster(dst, triangles, (60, 60), within=within)
    full = TriangleRaster(dst, triangles, (60, 60))
    x0, y0, x1, y1 = full.box
    np.testing.assert_array_equal(raster.inside, full.inside & within[y0:y1, x0:x1])


def test_within_is_read_over_the_clip_box() -> None:
    """With a clip larger than the shape's box, ``within`` (over the clip box) is read at
    the raster's own offset in it, and only narrows the triangles' pixels."""
    dst, triangles = checkerboard_mesh(3, 4, origin=(20.0, 30.0))
    clip = (10, 20, 70, 80)
    within = np.zeros((60, 60), bool)
    within[15:, 12:] = True  # image y >= 35, x >= 22
    raster = TriangleRaster(dst, triangles, (100, 100), clip=clip, within=within)
    full = TriangleRaster(dst, triangles, (100, 100))
    assert raster.box == full.box
    x0, y0, x1, y1 = full.box
    image_within = np.zeros((100, 100), bool)
    image_within[35:, 22:] = True
    np.testing.assert_array_equal(raster.inside, full.inside & image_within[y0:y1, x0:x1])
    assert raster.inside.any() and not raster.inside.all()


def test_degenerate_triangles_fall_back_to_least_squares() -> None:
    """A destination triangle with collinear corners gets an affine that still takes its
    corners onto the source's (least squares, exact here), and the others stay exact."""
    dst = np.float64([[0, 0], [10, 0], [0, 10], [5, 0], [20, 0], [20, 20]])
    triangles = np.int32([[0, 1, 2], [0, 3, 1], [1, 4, 5]])  # the second is a segment
    m = np.array([[1.2, 0.3, 4.0], [-0.2, 0.9, -2.0]])
    src = dst @ m[:, :2].T + m[:, 2]
    affines = triangle_affines(dst, src, triangles)
    assert affines.shape == (3, 2, 3)
    for affine, tri in zip(affines, triangles):
        mapped = dst[tri] @ affine[:, :2].T + affine[:, 2]
        np.testing.assert_allclose(mapped, src[tri], atol=1e-9)
    np.testing.assert_allclose(affines[0], m, atol=1e-9)
    np.testing.assert_allclose(affines[2], m, atol=1e-9)


def test_triangulation_is_delaunays_anywhere_in_the_plane() -> None:
    """The triangles of scattered points are scipy's Delaunay triangles (OpenCV may leave
    out a sliver on the hull), and the same wherever the points lie, left of and above the
    image's origin too."""
    rng = np.random.default_rng(7)
    points = rng.uniform(0, 1, (40, 2)) * (90.0, 60.0) + (20.0, 30.0)
    ours = {tuple(sorted(t)) for t in triangulate(points).tolist()}
    theirs = {tuple(sorted(t)) for t in scipy.spatial.Delaunay(points).simplices.tolist()}
    assert ours <= theirs and len(ours) >= len(theirs) - 2
    for shift in ((-400.0, 10.0), (10.0, -400.0), (-300.0, -250.0)):
        moved = triangulate(points + shift)
        assert moved.dtype == np.int32
        assert {tuple(sorted(t)) for t in moved.tolist()} == ours


def test_the_ring_lies_at_the_scaled_reach_in_twelve_directions() -> None:
    """Ring point k is the landmarks' centre pushed out along the angle 30k degrees to
    ``scale`` times the farthest landmark's projection on that direction."""
    rng = np.random.default_rng(5)
    points = (rng.normal(0, 1, (68, 2)) * (30.0, 12.0) + (200.0, 80.0)).astype(np.float32)
    for scale in (1.25, 1.6):
        ringed = with_ring(points, scale)
        assert ringed.dtype == np.float32 and ringed.shape == (68 + RING, 2)
        np.testing.assert_array_equal(ringed[:68], points)
        centre = points.astype(np.float64).mean(0)
        for k, point in enumerate(ringed[68:]):
            direction = np.array([np.cos(np.pi * k / 6), np.sin(np.pi * k / 6)])
            offset = point - centre
            reach = ((points - centre) @ direction).max()
            np.testing.assert_allclose(offset, scale * reach * direction, atol=2e-3)


def test_a_triangulation_can_leave_points_out() -> None:
    rng = np.random.default_rng(3)
    points = rng.uniform(0, 100, (30, 2)).astype(np.float32)
    skip = [4, 7, 20]
    triangles = triangulate(points, skip=skip)
    assert not np.isin(triangles, skip).any()
    keep = np.setdiff1d(np.arange(30), skip)
    expected = scipy.spatial.Delaunay(points[keep]).simplices
    assert {frozenset(keep[t]) for t in expected} == {frozenset(t) for t in triangles.tolist()}


def test_a_triangle_squeezed_thin_leaves_its_pixels_to_its_neighbours() -> None:
    """Two triangles either side of a third pressed to a sliver (as the opening between lips
    that meet): every pixel goes to one of the two, whichever order the triangles come in."""
    dst = np.array([[0, 0], [40, 0], [40, 10], [40, 10.001], [0, 20]], np.float32)
    for order in ([0, 1, 2], [0, 2, 1], [2, 0, 1], [1, 2, 0]):
        triangles = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4]], np.int32)[order]
        sliver = order.index(1)
        raster = TriangleRaster(dst, triangles, (30, 50))
        assert raster.inside.sum() > 300
        assert not (raster.ids[raster.inside] == sliver).any()
