"""The 68-point iBUG 300-W landmark layout and measurements on it.

Indices (0-based, the subject's right is the image's left)::

    0-16 jaw   17-21 right brow   22-26 left brow   27-35 nose
    36-41 right eye   42-47 left eye   48-59 outer lips   60-67 inner lips

The paper's 66-point CLM layout is this one without the inner mouth corners 60 and 64.
"""

from __future__ import annotations

import numpy as np

N_POINTS = 68
JAW = np.arange(0, 17)
RIGHT_BROW = np.arange(17, 22)
LEFT_BROW = np.arange(22, 27)
NOSE = np.arange(27, 36)
RIGHT_EYE = np.arange(36, 42)
LEFT_EYE = np.arange(42, 48)
OUTER_LIPS = np.arange(48, 60)
INNER_LIPS = np.arange(60, 68)
EYELIDS = np.array([37, 38, 40, 41, 43, 44, 46, 47])  # the eyes without their corners
MOUTH = np.arange(48, 68)


def inter_ocular(points: np.ndarray) -> np.ndarray:
    """Distance between the eye centres. points: (..., 68, 2) -> (...,) float."""
    return np.linalg.norm(points[..., RIGHT_EYE, :].mean(-2) - points[..., LEFT_EYE, :].mean(-2), axis=-1)


def expression_measures(points: np.ndarray) -> dict[str, np.ndarray]:
    """Mouth opening and width, eye openings and brow height, each over the inter-ocular
    distance. points: (..., 68, 2) -> dict of (...,) float arrays."""
    p = np.asarray(points, np.float64)
    iod = np.maximum(inter_ocular(p), 1e-6)

    def dist(a: int, b: int) -> np.ndarray:
        return np.linalg.norm(p[..., a, :] - p[..., b, :], axis=-1)

    eye_r = (dist(37, 41) + dist(38, 40)) / 2
    eye_l = (dist(43, 47) + dist(44, 46)) / 2
    brow = (np.linalg.norm(p[..., RIGHT_BROW, :].mean(-2) - p[..., RIGHT_EYE, :].mean(-2), axis=-1)
            + np.linalg.norm(p[..., LEFT_BROW, :].mean(-2) - p[..., LEFT_EYE, :].mean(-2), axis=-1)) / 2
    return {
        "mouth_open": dist(62, 66) / iod,
        "mouth_width": dist(48, 54) / iod,
        "eye_open_right": eye_r / iod,
        "eye_open_left": eye_l / iod,
        "brow_height": brow / iod,
    }


def jitter(track: np.ndarray) -> float:
    """Mean norm of the second temporal difference of every landmark over the inter-ocular
    distance. track: (T, 68, 2) with T >= 3; frames with NaN are left out."""
    t = np.asarray(track, np.float64)
    second = t[2:] - 2 * t[1:-1] + t[:-2]
    iod = inter_ocular(t[1:-1])[:, None]
    values = np.linalg.norm(second, axis=-1) / iod
    return float(np.nanmean(values))


def box_of(points: np.ndarray) -> np.ndarray:
    """(4,) float32 box [x0, y0, x1, y1] around (N, 2) points."""
    return np.concatenate([points.min(0), points.max(0)]).astype(np.float32)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two [x0, y0, x1, y1] boxes."""
    w = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    h = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = w * h
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return float(inter / union) if union > 0 else 0.0
