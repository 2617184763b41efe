"""Piecewise-affine warping through a triangulation of the landmarks (paper 6.1).

The triangulation is made once, on one shape (the source reference), over the 68 landmarks
plus a ring of 12 points around the face (the landmarks' centre pushed out to 1.25 times the
farthest landmark in each direction), so the warp stays well-behaved just outside the jaw and
above the brows. Every shape gets the same ring construction, so triangles correspond.

A warp is one ``cv2.remap``: for every destination pixel inside the triangles, the affine
transform of its triangle gives the source position; the maps are computed with numpy over
the destination's bounding box only.
"""

from __future__ import annotations

import cv2
import numpy as np

RING = 12


def with_ring(points: np.ndarray, scale: float = 1.25) -> np.ndarray:
    """(68, 2) landmarks plus RING points around them: (68 + RING, 2) float32."""
    p = np.asarray(points, np.float32)
    centre = p.mean(0)
    angles = np.arange(RING) * (2 * np.pi / RING)
    directions = np.stack([np.cos(angles), np.sin(angles)], 1)
    reach = (p - centre) @ directions.T  # (68, RING) projections
    radius = reach.max(0) * scale
    return np.vstack([p, centre + directions * radius[:, None]]).astype(np.float32)


def triangulate(points: np.ndarray, skip=()) -> np.ndarray:
    """Delaunay triangles of (N, 2) points as (K, 3) int32 vertex indices, leaving out the
    points whose indices are in ``skip``."""
    keep = np.setdiff1d(np.arange(len(points)), np.asarray(skip, int))
    p = np.asarray(points, np.float64)[keep]
    lo, hi = p.min(0) - 10, p.max(0) + 10
    subdiv = cv2.Subdiv2D((int(lo[0]), int(lo[1]), int(hi[0] - lo[0]) + 1, int(hi[1] - lo[1]) + 1))
    for x, y in p:
        subdiv.insert((float(x), float(y)))
    triangles = []
    for x1, y1, x2, y2, x3, y3 in subdiv.getTriangleList():
        idx = [int(np.argmin(((p - (x, y)) ** 2).sum(1))) for x, y in ((x1, y1), (x2, y2), (x3, y3))]
        if len(set(idx)) == 3:
            triangles.append(keep[idx])
    return np.array(triangles, np.int32).reshape(-1, 3)


def triangle_affines(dst: np.ndarray, src: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(K, 2, 3) affine transforms taking each destination triangle onto its source triangle."""
    d = dst[triangles].astype(np.float64)  # (K, 3, 2)
    s = src[triangles].astype(np.float64)
    dh = np.concatenate([d, np.ones((len(triangles), 3, 1))], axis=2)  # (K, 3, 3)
    # solve dh @ X = s for X (3, 2) per triangle; degenerate triangles fall back to least squares
    try:
        x = np.linalg.solve(dh, s)
    except np.linalg.LinAlgError:
        x = np.stack([np.linalg.lstsq(a, b, rcond=None)[0] for a, b in zip(dh, s)])
    return np.transpose(x, (0, 2, 1))


def _thin_first(dst: np.ndarray, triangles: np.ndarray, thin: float = 1.0) -> np.ndarray:
    """The order to paint (K, 3) ``triangles`` of (N, 2) ``dst`` in: those under ``thin``
    px of area first, so that their neighbours' edges take the pixels of a triangle squeezed
    to a sliver (whose affine is all but singular); then the others, in index order."""
    d = np.asarray(dst, np.float64)[triangles]
    area = np.abs((d[:, 1, 0] - d[:, 0, 0]) * (d[:, 2, 1] - d[:, 0, 1]) - (d[:, 2, 0] - d[:, 0, 0]) * (d[:, 1, 1] - d[:, 0, 1])) / 2
    return np.concatenate([np.flatnonzero(area < thin), np.flatnonzero(area >= thin)])


class TriangleRaster:
    """Which triangle covers each pixel of a destination shape's bounding box."""

    def __init__(self, dst: np.ndarray, triangles: np.ndarray, shape: tuple[int, int],
                 clip: tuple[int, int, int, int] | None = None, within: np.ndarray | None = None):
        """``clip`` (x0, y0, x1, y1) limits the box; ``within``, a bool mask over the clip
        box, limits the mapped pixels further."""
        h, w = shape
        lo = np.floor(dst.min(0)).astype(int)
        hi = np.ceil(dst.max(0)).astype(int) + 1
        self.x0, self.y0 = max(int(lo[0]), 0), max(int(lo[1]), 0)
        self.x1, self.y1 = min(int(hi[0]), w), min(int(hi[1]), h)
        if clip is not None:
            self.x0, self.y0 = max(self.x0, clip[0]), max(self.y0, clip[1])
            self.x1, self.y1 = min(self.x1, clip[2]), min(self.y1, clip[3])
        self.ids = np.full((max(self.y1 - self.y0, 0), max(self.x1 - self.x0, 0)), -1, np.int32)
        corners = np.round((dst - np.array([self.x0, self.y0], np.float32)) * 16).astype(np.int32)
        for k in (_thin_first(dst, triangles) if self.ids.size else []):  # OpenCV refuses an empty image
            cv2.fillConvexPoly(self.ids, corners[triangles[k]], int(k), cv2.LINE_8, 4)
        self.inside = self.ids >= 0
        if within is not None and self.ids.size:
            cx, cy = (0, 0) if clip is None else clip[:2]
            self.inside &= within[self.y0 - cy : self.y1 - cy, self.x0 - cx : self.x1 - cx]
        self.ids[~self.inside] = len(triangles)  # a last, sentinel transform maps to -1
        if len(triangles) < 256:  # cv2.LUT gathers from 8-bit indices several times faster
            self.ids = self.ids.astype(np.uint8)
        self._xs, self._ys = np.meshgrid(np.arange(self.x0, self.x1, dtype=np.float32),
                                         np.arange(self.y0, self.y1, dtype=np.float32))

    @property
    def box(self) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1) of the raster in image pixels."""
        return self.x0, self.y0, self.x1, self.y1

    def maps(self, affines: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """remap maps over the box: source x and y for each pixel (-1 outside the triangles)."""
        table = np.zeros((max(len(affines) + 1, 256), 6), np.float32)
        table[: len(affines)] = affines.reshape(len(affines), 6)
        table[len(affines) :, [2, 5]] = -1
        if self.ids.dtype == np.uint8:
            a = [cv2.LUT(self.ids, np.ascontiguousarray(table[:256, i])) for i in range(6)]
        else:
            a = [np.take(table[:, i], self.ids) for i in range(6)]
        return a[0] * self._xs + a[1] * self._ys + a[2], a[3] * self._xs + a[4] * self._ys + a[5]


def warp(image: np.ndarray, raster: TriangleRaster, affines: np.ndarray, interpolation: int = cv2.INTER_LINEAR) -> np.ndarray:
    """``image`` inverse-warped onto the destination shape, over the raster's box
    ((y1 - y0, x1 - x0[, C]) of image's dtype; zero outside the triangles)."""
    mx, my = raster.maps(affines)
    return cv2.remap(image, mx, my, interpolation, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
