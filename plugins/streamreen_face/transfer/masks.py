"""Seam masks (paper 6.2).

The source mask is made once, on the user at rest (the reference frame): the convex hull of
the main facial features (brows, eyes, nose, mouth: landmarks 17-67), eroded with a
Gaussian structuring element (blurred with sigma ``erode`` inter-ocular distances and
thresholded at ``level``), and constrained by the landmarks: each feature's own hull, grown
by ``keep`` inter-ocular distances, stays in the mask, so the seam runs between the features
and the face outline and never through a feature. The paper gives no numbers for these.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..layout import INNER_LIPS, LEFT_BROW, LEFT_EYE, NOSE, OUTER_LIPS, RIGHT_BROW, RIGHT_EYE, inter_ocular

FEATURE_GROUPS = (RIGHT_BROW, LEFT_BROW, RIGHT_EYE, LEFT_EYE, NOSE, np.concatenate([OUTER_LIPS, INNER_LIPS]))
FEATURES = np.arange(17, 68)


def hull_mask(points: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) uint8, 1 inside the convex hull of (N, 2) points."""
    mask = np.zeros(shape, np.uint8)
    cv2.fillConvexPoly(mask, cv2.convexHull(np.round(points).astype(np.int32)), 1)
    return mask


def seam_mask(points: np.ndarray, shape: tuple[int, int], *, erode: float = 0.12, level: float = 0.6, keep: float = 0.06) -> np.ndarray:
    """The seam mask of a face at rest: (H, W) uint8 in {0, 1}; points (68, 2)."""
    iod = float(inter_ocular(points))
    base = hull_mask(points[FEATURES], shape).astype(np.float32)
    sigma = max(erode * iod, 0.5)
    eroded = (cv2.GaussianBlur(base, (0, 0), sigma) >= level).astype(np.uint8)
    grow = max(int(round(keep * iod)), 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * grow + 1, 2 * grow + 1))
    for group in FEATURE_GROUPS:
        eroded |= cv2.dilate(hull_mask(points[group], shape), kernel)
    return eroded


def target_mask(points: np.ndarray, shape: tuple[int, int], grow: float = 0.08, pad: int = 0) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """The target actor's feature mask: the hull of landmarks 17-67 grown by ``grow``
    inter-ocular distances, over its bounding box grown by ``pad`` px and clipped to the
    (H, W) image. Returns (mask (h, w) uint8 in {0, 1}, box (x0, y0, x1, y1))."""
    g = max(int(round(grow * float(inter_ocular(points)))), 1)
    h, w = shape
    lo = np.floor(points[FEATURES].min(0)).astype(int) - g - pad
    hi = np.ceil(points[FEATURES].max(0)).astype(int) + g + pad + 1
    x0, y0 = max(int(lo[0]), 0), max(int(lo[1]), 0)
    x1, y1 = max(min(int(hi[0]), w), x0), max(min(int(hi[1]), h), y0)
    if x1 == x0 or y1 == y0:  # the face is wholly outside the image (OpenCV refuses an empty one)
        return np.zeros((y1 - y0, x1 - x0), np.uint8), (x0, y0, x1, y1)
    mask = hull_mask(points[FEATURES] - np.array([x0, y0], np.float32), (y1 - y0, x1 - x0))
    return cv2.dilate(mask, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * g + 1, 2 * g + 1))), (x0, y0, x1, y1)
