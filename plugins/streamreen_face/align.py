"""2D affine alignment of landmark sets (paper 5.1: every frame is mapped onto the reference)."""

from __future__ import annotations

import numpy as np


def fit_affine(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The (2, 3) affine transform minimizing sum ||A src_i + b - dst_i||^2.

    src, dst : (N, 2) with N >= 3. Returns float64 [[a11, a12, b1], [a21, a22, b2]].
    """
    src = np.asarray(src, np.float64)
    dst = np.asarray(dst, np.float64)
    design = np.hstack([src, np.ones((len(src), 1))])
    solution, *_ = np.linalg.lstsq(design, dst, rcond=None)
    return solution.T


def apply_affine(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N, 2) points (or (..., N, 2)) through a (2, 3) transform; float32."""
    return (np.asarray(points, np.float64) @ m[:, :2].T + m[:, 2]).astype(np.float32)
