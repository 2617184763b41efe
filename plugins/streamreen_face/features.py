"""The appearance features of the paper's section 5.1.

Every frame is warped onto the reference frame by the affine transform that best maps its
landmarks onto the reference landmarks. Four fixed regions, the bounding boxes of the
mouth, right eye, left eye and nose landmarks in the reference frame padded by 10 px, are
split into tiles: mouth 3 rows x 5 columns, each eye 2 rows x 3 columns, nose 4 rows x 2
columns (the paper gives 3x5, 3x2, 4x2 without an orientation; we lay the larger count
along the region's longer side: mouths and eyes are wide, noses tall). Each tile gets a
59-bin uniform LBP-8 histogram and a 16-bin plain LBP-4 histogram, 75 bins, each histogram
normalized to sum 1. A frame's descriptor is all tiles' histograms concatenated:
35 tiles x 75 = 2625 float32 values.

Appearance distance: sum over regions of w_j times the region's normalized chi-squared
distance, the mean over its tiles of 0.5 * sum (a - b)^2 / (a + b) over each tile's two
histograms, halved (each histogram contributes at most 1, so a tile's distance lies in
[0, 1]). Weights 0.6 mouth, 0.15 each eye, 0.1 nose, summing to 1: d_app lies in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .align import apply_affine, fit_affine
from .layout import LEFT_EYE, MOUTH, NOSE, RIGHT_EYE
from .lbp import PLAIN4_BINS, UNIFORM_BINS, lbp4, lbp8

BINS = UNIFORM_BINS + PLAIN4_BINS
PAD = 10
REGIONS = (
    ("mouth", MOUTH, (3, 5), 0.6),
    ("right_eye", RIGHT_EYE, (2, 3), 0.15),
    ("left_eye", LEFT_EYE, (2, 3), 0.15),
    ("nose", NOSE, (4, 2), 0.1),
)


@dataclass(frozen=True)
class Region:
    """A region of interest in reference coordinates: integer box [x0, y0, x1, y1),
    tile grid (rows, cols), and weight."""

    name: str
    box: tuple[int, int, int, int]
    grid: tuple[int, int]
    weight: float

    @property
    def tiles(self) -> int:
        return self.grid[0] * self.grid[1]


def make_regions(reference: np.ndarray, pad: int = PAD) -> list[Region]:
    """The four regions from (68, 2) reference landmarks."""
    regions = []
    for name, idx, grid, weight in REGIONS:
        pts = reference[idx]
        x0, y0 = np.floor(pts.min(0)).astype(int) - pad
        x1, y1 = np.ceil(pts.max(0)).astype(int) + pad
        regions.append(Region(name, (int(x0), int(y0), int(x1), int(y1)), grid, weight))
    return regions


class FeatureExtractor:
    """Aligns frames to a reference shape and computes their LBP descriptors."""

    def __init__(self, reference: np.ndarray, regions: list[Region] | None = None):
        self.reference = np.asarray(reference, np.float32)
        self.regions = regions or make_regions(self.reference)
        boxes = np.array([r.box for r in self.regions])
        # the canvas covering every region, one pixel more each side for the LBP ring
        self.origin = (int(boxes[:, 0].min()) - 1, int(boxes[:, 1].min()) - 1)
        self.size = (int(boxes[:, 2].max()) + 1 - self.origin[0], int(boxes[:, 3].max()) + 1 - self.origin[1])
        self._tile_maps = [self._tile_map(r) for r in self.regions]
        self._tile_count = sum(r.tiles for r in self.regions)
        self.bin_weights = bin_weights()

    @property
    def dims(self) -> int:
        """Length of a descriptor."""
        return self._tile_count * BINS

    def _tile_map(self, r: Region) -> tuple[slice, slice, np.ndarray]:
        """Where a region lies in the LBP maps of the canvas, and the tile of each of its
        pixels (regions may overlap, so each has its own map)."""
        x0, y0, x1, y1 = r.box
        rows, cols = r.grid
        oy, ox = y0 - self.origin[1] - 1, x0 - self.origin[0] - 1
        h, w = y1 - y0, x1 - x0
        ty = np.minimum((np.arange(h) * rows) // h, rows - 1)
        tx = np.minimum((np.arange(w) * cols) // w, cols - 1)
        return slice(oy, oy + h), slice(ox, ox + w), (ty[:, None] * cols + tx[None, :]).ravel()

    def alignment(self, landmarks: np.ndarray) -> np.ndarray:
        """(2, 3) affine transform from a frame's landmarks to the reference."""
        return fit_affine(landmarks, self.reference)

    def canvas(self, gray: np.ndarray, affine: np.ndarray) -> np.ndarray:
        """The aligned canvas: (h, w) uint8 of the frame warped into reference coordinates."""
        m = affine.copy()
        m[:, 2] -= self.origin
        return cv2.warpAffine(gray, m, self.size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

    def describe(self, gray: np.ndarray, landmarks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(descriptor (D,) float32, aligned landmarks (68, 2) float32) of one frame."""
        affine = self.alignment(landmarks)
        return self.describe_canvas(self.canvas(gray, affine)), apply_affine(affine, landmarks)

    def describe_canvas(self, canvas: np.ndarray) -> np.ndarray:
        """The (D,) float32 descriptor of an aligned canvas."""
        codes8, codes4 = lbp8(canvas), lbp4(canvas)
        parts = []
        for (ys, xs, tiles), r in zip(self._tile_maps, self.regions):
            u = np.bincount(tiles * UNIFORM_BINS + codes8[ys, xs].ravel(), minlength=r.tiles * UNIFORM_BINS)
            p = np.bincount(tiles * PLAIN4_BINS + codes4[ys, xs].ravel(), minlength=r.tiles * PLAIN4_BINS)
            u = u.reshape(r.tiles, UNIFORM_BINS).astype(np.float32)
            p = p.reshape(r.tiles, PLAIN4_BINS).astype(np.float32)
            u /= np.maximum(u.sum(1, keepdims=True), 1)
            p /= np.maximum(p.sum(1, keepdims=True), 1)
            parts.append(np.hstack([u, p]).ravel())
        return np.concatenate(parts)


def bin_weights() -> np.ndarray:
    """(D,) float32: per descriptor bin, region weight / tiles x 1/2 (chi-squared) x 1/2
    (two histograms per tile)."""
    return np.concatenate([np.full(rows * cols * BINS, 0.25 * weight / (rows * cols), np.float32)
                           for _, _, (rows, cols), weight in REGIONS])


class DistanceIndex:
    """d_app of query descriptors against a fixed set of descriptors, prepared once.

    Two identities make it fast. Chi-squared is linear in a common scale of both arguments,
    w (a - b)^2 / (a + b) = (wa - wb)^2 / (wa + wb), so the bin weights are folded into the
    descriptors; and (a - b)^2 / (a + b) = a + b - 4ab / (a + b), so with each member's bin
    sum kept, a query needs ab / (a + b) for every member and bin (a bin empty in both counts
    0: a tiny constant in the denominator keeps 0 / 0 out), summed by a matrix-vector
    product. The set is walked in blocks of BLOCK members so that the work buffers stay in
    the caches, and a longer set costs proportionally more (benchmarks/NOTES.md). Not
    thread-safe: one index per thread.
    """

    BLOCK = 64

    def __init__(self, descriptors: np.ndarray, weights: np.ndarray):
        self._weights = np.asarray(weights, np.float32)
        self._rows = np.ascontiguousarray(np.asarray(descriptors, np.float32) * self._weights)  # (M, D)
        self._sums = self._rows.sum(1, dtype=np.float64)
        self._ones = np.ones(self._rows.shape[1], np.float32)
        self._total = np.empty((self.BLOCK, self._rows.shape[1]), np.float32)
        self._product = np.empty_like(self._total)

    def __len__(self) -> int:
        return len(self._rows)

    def query(self, a: np.ndarray, start: int = 0) -> np.ndarray:
        """(N, M - start) float32 distances of (N, D) query descriptors to the set's
        members ``start`` and after."""
        a = np.atleast_2d(np.asarray(a, np.float32)) * self._weights
        shifted = a + np.float32(1e-30)
        query_sums = a.sum(1, dtype=np.float64)
        out = np.empty((len(a), len(self) - start), np.float64)
        for j in range(start, len(self), self.BLOCK):
            block = self._rows[j : j + self.BLOCK]
            total, product = self._total[: len(block)], self._product[: len(block)]
            for i, row in enumerate(a):
                np.add(block, shifted[i], out=total)
                np.multiply(block, row, out=product)
                np.divide(product, total, out=product)
                out[i, j - start : j - start + len(block)] = product @ self._ones
        out *= -4.0
        out += self._sums[None, start:] + query_sums[:, None]
        np.maximum(out, 0.0, out=out)  # rounding can leave -1e-7 for identical descriptors
        return out.astype(np.float32)


def appearance_distance(a: np.ndarray, b: np.ndarray, bin_weights: np.ndarray) -> np.ndarray:
    """d_app between every row of ``a`` (N, D) and every row of ``b`` (M, D): (N, M) float32.

    ``bin_weights`` (D,) folds the region weights, the 1/tiles mean, the chi-squared 1/2 and
    the 1/2 that puts a tile's two histograms in [0, 1] into one factor per bin
    (:func:`bin_weights`). For many queries against one set, keep a :class:`DistanceIndex`.
    """
    return DistanceIndex(b, bin_weights).query(a)
