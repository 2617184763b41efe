"""The paper's landmark correction (section 4): landmarks moved by dense optical flow from a
key frame, the flow averaged over a circular neighbourhood with Gaussian weights.

Pure functions: gray images and point arrays in, arrays out.
"""

from __future__ import annotations

import cv2
import numpy as np


def neighbourhood(r: int = 2, p: int = 8, spacing: float = 1.0) -> np.ndarray:
    """The r*p sample offsets: p points evenly on each circle of radius 1..r (times
    ``spacing`` pixels). Returns (r*p, 2) float32."""
    radii = np.repeat(np.arange(1, r + 1, dtype=np.float64) * spacing, p)
    angles = np.tile(np.arange(p) * (2 * np.pi / p), r)
    return np.stack([radii * np.cos(angles), radii * np.sin(angles)], 1).astype(np.float32)


def gaussian_weights(offsets: np.ndarray, sigma: float) -> np.ndarray:
    """Normalized Gaussian weights of (K, 2) offsets around the centre; (K,) float32."""
    w = np.exp(-(offsets**2).sum(1) / (2 * sigma**2))
    return (w / w.sum()).astype(np.float32)


def crop_box(points: np.ndarray, shape: tuple[int, int], pad: float = 0.25) -> tuple[int, int, int, int]:
    """Integer crop (x0, y0, x1, y1) around (N, 2) points, padded by ``pad`` of its size and
    clipped to an image of ``shape`` (H, W)."""
    lo, hi = points.min(0), points.max(0)
    margin = (hi - lo) * pad + 4
    x0, y0 = np.maximum(np.floor(lo - margin), 0).astype(int)
    x1 = int(min(np.ceil(hi[0] + margin[0]), shape[1]))
    y1 = int(min(np.ceil(hi[1] + margin[1]), shape[0]))
    return int(x0), int(y0), max(x1, int(x0) + 2), max(y1, int(y0) + 2)


def shrink_by(image: np.ndarray, scale: float) -> np.ndarray:
    """(h, w) uint8 shrunk by ``scale`` (< 1) by area averaging: by the largest whole factor
    first, then by the rest (at most 2x). OpenCV's area averaging by a fractional factor took
    0.22 ms on a 280x270 crop at once, 0.09 ms this way. The last rows and columns that do
    not fill a whole block are left out, so pixel centres map as one resize by ``scale``
    would map them."""
    whole = int(1 / scale)
    if whole >= 2:
        h, w = (n // whole for n in image.shape[:2])
        image = cv2.resize(image[: h * whole, : w * whole], (w, h), interpolation=cv2.INTER_AREA)
        scale *= whole
    return cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)


class FlowField:
    """Dense optical flow (OpenCV DIS) between two gray images, on a crop only.

    The crop is shrunk so its longer side is at most ``size`` pixels before the flow is
    computed (faces are smooth at that scale, and DIS cost grows with the area).
    """

    def __init__(self, preset: str = "fast", size: int = 96):
        presets = {"ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST, "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
                   "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM}
        self._dis = cv2.DISOpticalFlow_create(presets[preset])
        self.size = size

    def compute(self, src: np.ndarray, dst: np.ndarray, box: tuple[int, int, int, int]) -> tuple[np.ndarray, float]:
        """Flow from ``src`` to ``dst`` (both (H, W) uint8) inside ``box``.

        Returns (flow, scale): flow is (h, w, 2) float32 on the crop shrunk by ``scale``
        (<= 1), in shrunk pixels: crop pixel (x, y) moves by flow[y * scale, x * scale] / scale.
        """
        x0, y0, x1, y1 = box
        a, b = src[y0:y1, x0:x1], dst[y0:y1, x0:x1]
        scale = min(1.0, self.size / max(x1 - x0, y1 - y0)) if self.size else 1.0
        if scale < 1.0:
            a, b = shrink_by(a, scale), shrink_by(b, scale)
        return self._dis.calc(np.ascontiguousarray(a), np.ascontiguousarray(b), None), scale


def sample_flow(flow: np.ndarray, origin: tuple[int, int], points: np.ndarray, offsets: np.ndarray, weights: np.ndarray,
                scale: float = 1.0) -> np.ndarray:
    """Gaussian-weighted mean flow over the neighbourhood of each point.

    flow : (h, w, 2) float32 for a crop whose top-left is ``origin`` (x, y) in the image,
        shrunk by ``scale`` (see :meth:`FlowField.compute`).
    points : (N, 2) image coordinates. offsets : (K, 2) in image pixels. weights : (K,)
        summing to 1. Returns (N, 2) float32 displacements in image pixels. Samples are
        bilinear; outside the crop they clamp.
    """
    local = points.astype(np.float32) - np.asarray(origin, np.float32)
    where = (local[:, None, :] + offsets[None, :, :]) * scale
    mapx = np.ascontiguousarray(where[..., 0])
    mapy = np.ascontiguousarray(where[..., 1])
    samples = cv2.remap(flow, mapx, mapy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)  # (N, K, 2)
    return (np.einsum("nkc,k->nc", samples, weights) / scale).astype(np.float32)


def propagate(flow_field: FlowField, key_gray: np.ndarray, key_points: np.ndarray, gray: np.ndarray,
              offsets: np.ndarray, weights: np.ndarray, near: np.ndarray | None = None) -> np.ndarray:
    """Landmarks of ``key_gray`` moved into ``gray`` by the neighbourhood-averaged flow.

    key_gray, gray : (H, W) uint8. key_points : (68, 2). near : (68, 2) current estimate that
    the crop must also cover (the raw landmarks). Returns (68, 2) float32.
    """
    cover = key_points if near is None else np.vstack([key_points, near])
    box = crop_box(cover, gray.shape)
    flow, scale = flow_field.compute(key_gray, gray, box)
    return key_points + sample_flow(flow, box[:2], key_points, offsets, weights, scale)


def blend(raw: np.ndarray, propagated: np.ndarray, iod: float, *, weight: float | np.ndarray, tolerance: float) -> np.ndarray:
    """Combine the tracker's landmarks with flow-propagated ones, point by point.

    Each point takes ``weight`` (a scalar, or (68,) per point) of the propagated position, less where the two disagree by
    more than ``tolerance`` inter-ocular distances (flow fails on appearing teeth, occlusion),
    so the tracker bounds any drift. Returns (68, 2) float32.
    """
    d = np.linalg.norm(propagated - raw, axis=1) / max(iod * tolerance, 1e-6)
    w = weight * np.exp(-(d**2))
    return (raw + w[:, None] * (propagated - raw)).astype(np.float32)
