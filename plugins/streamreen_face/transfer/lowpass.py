"""Low-passes of one box: a Gaussian that costs the same at any width, and a normalized
convolution over the pixels a weight map trusts."""

from __future__ import annotations

import cv2
import numpy as np

COARSE_SIGMA = 3.0  # px: wider Gaussians run on a picture scaled down to give them this width


def coarse_size(shape: tuple[int, ...], sigma: float) -> tuple[int, int] | None:
    """The (width, height) at which a low-pass of ``sigma`` px over a picture of ``shape``
    (h, w[, C]) is COARSE_SIGMA px wide (at least 8 px a side), or None where that would not
    shrink it by more than half."""
    factor = sigma / COARSE_SIGMA
    h, w = shape[:2]
    size = (max(8, round(w / factor)), max(8, round(h / factor)))
    return size if factor > 2 and size[0] < w and size[1] < h else None


def gaussian_blur(x: np.ndarray, sigma: float) -> np.ndarray:
    """(h, w[, C]) float32 ``x`` blurred by a Gaussian of ``sigma`` px (reflected border).
    A wide one runs on ``x`` scaled down until it is COARSE_SIGMA px wide, then scaled
    back: what it keeps has no detail finer than that scale, and it costs the same at
    any width (a 120 px Gaussian at full size took 20 ms on a 300 px box)."""
    size = coarse_size(x.shape, sigma)
    if size is None:
        return cv2.GaussianBlur(x, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)
    (sw, sh), (h, w) = size, x.shape[:2]
    small = cv2.resize(x, (sw, sh), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (0, 0), sigmaX=sigma * sw / w, sigmaY=sigma * sh / h, borderType=cv2.BORDER_REFLECT)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)


def smooth_within(values: np.ndarray, weights: np.ndarray, sigma: float, at: np.ndarray | None = None) -> np.ndarray:
    """(h, w, C) float32: ``values`` (h, w, C) low-passed with a Gaussian of ``sigma`` px
    over the pixels that ``weights`` (h, w) float32 in [0, 1] trust (normalized convolution);
    where they trust almost nothing nearby, a Gaussian four times wider fills in. With
    ``at`` (h, w) bool: only the (N, C) values at its pixels."""
    w = weights.astype(np.float32)
    h, wd = w.shape
    small = coarse_size(w.shape, sigma)
    if small is not None:
        # a low-pass has nothing finer than the scale it runs at: all of it on the picture
        # scaled down to it, and only the result scaled back
        down = lambda x: cv2.resize(x, small, interpolation=cv2.INTER_AREA)  # noqa: E731
        w_small = down(w)
        mean_small = down(values * w[..., None]).reshape(small[1], small[0], -1) / np.maximum(w_small, 1e-6)[..., None]
        out = smooth_within(mean_small, w_small, sigma * small[0] / wd)
        out = cv2.resize(out, (wd, h), interpolation=cv2.INTER_LINEAR).reshape(values.shape)
        return out[at] if at is not None else out
    weighted = values * w[..., None]
    near, wide = gaussian_blur(w, sigma), gaussian_blur(w, 4 * sigma)
    num_near, num_wide = gaussian_blur(weighted, sigma), gaussian_blur(weighted, 4 * sigma)
    if at is not None:
        near, wide, num_near, num_wide = near[at], wide[at], num_near[at], num_wide[at]
    trust = np.clip(near / 0.2, 0, 1)[..., None]
    return trust * num_near / np.maximum(near, 1e-6)[..., None] + (1 - trust) * num_wide / np.maximum(wide, 1e-6)[..., None]
