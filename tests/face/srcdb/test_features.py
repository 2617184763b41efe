"""The appearance features of paper 5.1 against direct implementations of their documented
definitions: the uniform LBP table, LBP codes with ties, the padded region boxes, the
canvas that covers the regions, and each tile's two normalized histograms."""

from __future__ import annotations

import numpy as np
import pytest

from streamreen_face.align import apply_affine
from streamreen_face.layout import LEFT_EYE, MOUTH, NOSE, RIGHT_EYE
from streamreen_face.srcdb import lbp
from streamreen_face.srcdb.features import BINS, PAD, REGIONS, FeatureExtractor, Region, make_regions
from streamreen_face.srcdb.lbp import PLAIN4_BINS, UNIFORM_BINS, UNIFORM_TABLE, lbp4, lbp8

from ..synthetic import portrait, portrait_landmarks

RING8 = ((-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1))  # clockwise from the top left
RING4 = ((-1, 0), (0, 1), (1, 0), (0, -1))


def uniform_reference() -> np.ndarray:
    """The uniform labels by their definition: codes with at most two 0/1 changes around the
    circular 8-bit ring get labels 0, 1, ... in increasing code order, all others 58."""
    table = np.full(256, 58, np.uint8)
    uniform = [c for c in range(256) if sum(((c >> k) & 1) != ((c >> ((k + 1) % 8)) & 1) for k in range(8)) <= 2]
    table[uniform] = np.arange(len(uniform))
    return table


def test_the_uniform_table_is_built_by_its_definition() -> None:
    expected = uniform_reference()
    assert np.array_equal(lbp._uniform_table(), expected) and lbp._uniform_table().dtype == np.uint8
    assert np.array_equal(UNIFORM_TABLE, expected) and UNIFORM_TABLE.dtype == np.uint8
    assert UNIFORM_TABLE[0] == 0 and UNIFORM_TABLE[1] == 1 and UNIFORM_TABLE[255] == 57  # 58 uniform codes
    assert UNIFORM_TABLE[0b00000101] == 58  # four changes: not uniform
    assert UNIFORM_TABLE[0b10000001] != 58  # two changes across the ring's wrap: uniform


def brute_codes(g: np.ndarray, ring: tuple[tuple[int, int], ...]) -> np.ndarray:
    h, w = g.shape
    out = np.zeros((h - 2, w - 2), np.int64)
    for y in range(1, h - 1):
        for x in range(1, w - 1):
            out[y - 1, x - 1] = sum(int(g[y + dy, x + dx] >= g[y, x]) << k for k, (dy, dx) in enumerate(ring))
    return out


@pytest.mark.parametrize("levels", [2, 3, 256])
def test_lbp_codes_count_equal_neighbours_as_not_darker(levels: int) -> None:
    """Few grey levels make many ties: a neighbour equal to the centre sets its bit."""
    g = np.random.default_rng(levels).integers(0, levels, (12, 14)).astype(np.uint8)
    c8, c4 = lbp8(g), lbp4(g)
    assert c8.shape == c4.shape == (10, 12) and c8.dtype == c4.dtype == np.uint8
    assert np.array_equal(c8, uniform_reference()[brute_codes(g, RING8)])
    assert np.array_equal(c4, brute_codes(g, RING4))
    assert c4.max() < PLAIN4_BINS and c8.max() < UNIFORM_BINS


def test_a_flat_image_is_all_ones_and_a_lone_bright_pixel_all_zeros() -> None:
    flat = np.full((5, 5), 7, np.uint8)
    assert (lbp4(flat) == 15).all() and (lbp8(flat) == UNIFORM_TABLE[255]).all()
    peak = flat.copy()
    peak[2, 2] = 9
    assert lbp4(peak)[1, 1] == 0 and lbp8(peak)[1, 1] == UNIFORM_TABLE[0]
    dip = flat.copy()
    dip[1, 2] = 3  # above the centre (2, 2): bit 0 of lbp4, bit 1 of lbp8, cleared
    assert lbp4(dip)[1, 1] == 0b1110 and lbp8(dip)[1, 1] == UNIFORM_TABLE[0b11111101]


def reference_landmarks() -> np.ndarray:
    """The portrait's landmarks moved by a fraction of a pixel, so that floor and ceil differ."""
    return portrait_landmarks().astype(np.float64) + np.array([0.3, 0.6])


def test_regions_are_the_landmark_boxes_padded_outwards() -> None:
    ref = reference_landmarks()
    regions = make_regions(ref)
    expected = [("mouth", MOUTH, (3, 5), 0.6), ("right_eye", RIGHT_EYE, (2, 3), 0.15),
                ("left_eye", LEFT_EYE, (2, 3), 0.15), ("nose", NOSE, (4, 2), 0.1)]
    for region, (name, idx, grid, weight) in zip(regions, expected, strict=True):
        pts = ref[idx]
        box = (int(np.floor(pts[:, 0].min())) - PAD, int(np.floor(pts[:, 1].min())) - PAD,
               int(np.ceil(pts[:, 0].max())) + PAD, int(np.ceil(pts[:, 1].max())) + PAD)
        assert region == Region(name, box, grid, weight)
        assert all(type(v) is int for v in region.box)
    narrow = make_regions(ref, pad=0)
    assert narrow[0].box == (int(np.floor(ref[MOUTH, 0].min())), int(np.floor(ref[MOUTH, 1].min())),
                             int(np.ceil(ref[MOUTH, 0].max())), int(np.ceil(ref[MOUTH, 1].max())))


def test_the_canvas_covers_every_region_and_one_pixel_more() -> None:
    ref = reference_landmarks()
    ex = FeatureExtractor(ref)
    boxes = np.array([r.box for r in ex.regions])
    assert ex.origin == (boxes[:, 0].min() - 1, boxes[:, 1].min() - 1)
    assert ex.size == (boxes[:, 2].max() + 1 - ex.origin[0], boxes[:, 3].max() + 1 - ex.origin[1])
    assert ex.reference.dtype == np.float32 and np.allclose(ex.reference, ref)
    assert ex.dims == 35 * BINS == sum(r.tiles for r in ex.regions) * BINS
    gray = np.random.default_rng(1).integers(0, 256, (512, 512)).astype(np.uint8)
    identity = np.float64([[1, 0, 0], [0, 1, 0]])
    canvas = ex.canvas(gray, identity)
    (ox, oy), (w, h) = ex.origin, ex.size
    assert canvas.shape == (h, w) and canvas.dtype == np.uint8
    assert np.array_equal(canvas, gray[oy : oy + h, ox : ox + w])
    shift = np.float64([[1, 0, -3], [0, 1, 5]])  # the frame 3 px right of and 5 px above the reference
    assert np.array_equal(ex.canvas(gray, shift), gray[oy - 5 : oy - 5 + h, ox + 3 : ox + 3 + w])


def reference_descriptor(ex: FeatureExtractor, canvas: np.ndarray) -> np.ndarray:
    """Per region, per tile (rows and columns of the box split evenly, row-major), the 59-bin
    uniform LBP-8 and the 16-bin LBP-4 histograms of the tile's pixels, each summing to 1."""
    c8 = uniform_reference()[brute_codes(canvas.astype(np.int64), RING8)]
    c4 = brute_codes(canvas.astype(np.int64), RING4)
    ox, oy = ex.origin
    parts = []
    for r in ex.regions:
        x0, y0, x1, y1 = r.box
        rows, cols = r.grid
        hists = np.zeros((rows, cols, BINS))
        for y in range(y0, y1):
            for x in range(x0, x1):
                tile = hists[(y - y0) * rows // (y1 - y0), (x - x0) * cols // (x1 - x0)]
                tile[c8[y - oy - 1, x - ox - 1]] += 1  # the LBP maps lose the canvas' outer ring
                tile[UNIFORM_BINS + c4[y - oy - 1, x - ox - 1]] += 1
        hists[..., :UNIFORM_BINS] /= hists[..., :UNIFORM_BINS].sum(-1, keepdims=True)
        hists[..., UNIFORM_BINS:] /= hists[..., UNIFORM_BINS:].sum(-1, keepdims=True)
        parts.append(hists.ravel())
    return np.concatenate(parts)


def test_descriptors_are_each_tiles_two_normalized_histograms() -> None:
    ref = reference_landmarks()
    ex = FeatureExtractor(ref)
    gray = portrait().mean(-1).astype(np.uint8)
    canvas = ex.canvas(gray, np.float64([[1, 0, 0], [0, 1, 0]]))
    d = ex.describe_canvas(canvas)
    assert d.dtype == np.float32 and d.shape == (ex.dims,)
    assert np.allclose(d, reference_descriptor(ex, canvas), atol=1e-6)


def test_every_histogram_sums_to_one_even_with_codes_missing_and_one_pixel_tiles() -> None:
    """A ramp canvas has one LBP-8 and one LBP-4 code everywhere (the last bins empty in
    every tile); tiles of one pixel still hold histograms of sum 1."""
    ref = reference_landmarks()
    ex = FeatureExtractor(ref)
    w, h = ex.size
    ramp = (np.arange(w)[None, :] + np.arange(h)[:, None]).astype(np.uint8)
    assert len(np.unique(lbp8(ramp))) == len(np.unique(lbp4(ramp))) == 1
    d = ex.describe_canvas(ramp)
    assert d.shape == (ex.dims,) and np.allclose(d, reference_descriptor(ex, ramp), atol=1e-6)
    tiny = FeatureExtractor(ref, [Region("dots", (200, 150, 203, 151), (1, 3), 1.0)])
    canvas = np.random.default_rng(3).integers(0, 256, (tiny.size[1], tiny.size[0])).astype(np.uint8)
    hists = tiny.describe_canvas(canvas).reshape(3, BINS)
    assert np.allclose(hists[:, :UNIFORM_BINS].sum(1), 1) and np.allclose(hists[:, UNIFORM_BINS:].sum(1), 1)
    assert np.allclose(hists, reference_descriptor(tiny, canvas).reshape(3, BINS))


def test_where_the_canvas_reaches_past_the_frame_its_edge_is_repeated() -> None:
    """No black border: a face at the frame's edge keeps the edge's own texture."""
    ref = reference_landmarks()
    ex = FeatureExtractor(ref)
    (ox, oy), (w, h) = ex.origin, ex.size
    gray = np.random.default_rng(4).integers(30, 256, (oy + h // 2, ox + w // 2)).astype(np.uint8)  # cut through the canvas
    canvas = ex.canvas(gray, np.float64([[1, 0, 0], [0, 1, 0]]))
    inside = gray[oy:, ox:]
    assert np.array_equal(canvas[: inside.shape[0], : inside.shape[1]], inside)
    assert np.array_equal(canvas[: inside.shape[0], -1], inside[:, -1])  # the last column, repeated
    assert np.array_equal(canvas[-1, : inside.shape[1]], inside[-1])  # the last row, repeated
    assert canvas.min() >= 30


def test_describe_aligns_the_frame_onto_the_reference_first() -> None:
    """A frame moved by whole pixels, with its landmarks moved alike, has the descriptor of
    the unmoved frame, and its aligned landmarks are the reference."""
    ref = reference_landmarks()
    ex = FeatureExtractor(ref)
    gray = portrait().mean(-1).astype(np.uint8)
    still, aligned = ex.describe(gray, ref)
    assert np.allclose(aligned, ref, atol=1e-3) and aligned.shape == (68, 2)
    assert np.allclose(still, ex.describe_canvas(ex.canvas(gray, np.float64([[1, 0, 0], [0, 1, 0]]))), atol=1e-6)
    moved = np.zeros_like(gray)
    moved[7:, :-4] = gray[:-7, 4:]  # 4 px left, 7 px down
    d, aligned = ex.describe(moved, ref + np.array([-4.0, 7.0]))
    assert np.allclose(aligned, ref, atol=1e-3)
    assert np.allclose(d, still, atol=1e-6)
    m = np.float64([[1.1, 0.05, -20], [-0.05, 1.1, 8]])
    assert np.allclose(ex.alignment(apply_affine(m, ref)) @ np.vstack([m, [0, 0, 1]]), [[1, 0, 0], [0, 1, 0]], atol=1e-4)


def test_an_extractor_keeps_regions_it_is_given() -> None:
    ref = reference_landmarks()
    regions = [Region("mouth", (200, 150, 230, 170), (1, 2), 1.0)]
    ex = FeatureExtractor(ref, regions)
    assert ex.regions == regions and ex.dims == 2 * BINS
    assert ex.origin == (199, 149) and ex.size == (32, 22)
    assert [n for n, *_ in REGIONS] == [r.name for r in FeatureExtractor(ref).regions]
