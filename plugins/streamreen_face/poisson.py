"""Poisson image blending (Perez et al. 2003), solved exactly with sine transforms.

The discrete problem, on a rectangle R (the seam's bounding box grown by ``margin`` pixels
and clipped to the image): unknown f on the interior of R, f = target on R's outer ring,
and for every interior pixel p

    4 f_p - sum_{q ~ p} f_q = sum_{q ~ p} v_pq,

with the guidance v_pq = s_p - s_q (the warped source) on every edge that touches the seam,
and t_p - t_q (the target) elsewhere. With a rectangular domain and Dirichlet boundary the
5-point Laplacian is diagonalized by the 2D type-I discrete sine transform, so the system
is solved exactly in O(N log N) for all channels at once (scipy.fft's DST-I).

Why this formulation, measured (benchmarks/NOTES.md): pinning f to the target on the
irregular seam boundary itself needs an iterative or sparse solver per frame; a sparse
direct solve took tens of milliseconds on a face-sized seam, against a few for this one.
Outside the seam f follows the target's own gradients, so it stays close to the target, and
the final Gaussian feathering (sigma 9 px, paper 6.2) hands over to the target exactly.
"""

from __future__ import annotations

import numpy as np
import scipy.fft


def solve_dirichlet(rhs: np.ndarray) -> np.ndarray:
    """Solve 4 f_p - sum_{q ~ p} f_q = rhs_p on an (h, w[, C]) grid with f = 0 outside
    (float32, scipy's type-I DST over the first two axes)."""
    h, w = rhs.shape[:2]
    coef = scipy.fft.dstn(rhs.astype(np.float32), type=1, axes=(0, 1))
    ky = 2 - 2 * np.cos(np.pi * np.arange(1, h + 1) / (h + 1))
    kx = 2 - 2 * np.cos(np.pi * np.arange(1, w + 1) / (w + 1))
    eig = (ky[:, None] + kx[None, :]).astype(np.float32)
    coef /= eig[..., None] if coef.ndim == 3 else eig
    return scipy.fft.idstn(coef, type=1, axes=(0, 1))


def poisson_rhs(source: np.ndarray, target: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The right-hand side for the interior of a box: guidance divergence plus the known
    ring values. source, target: (h, w, C) float; mask: (h, w) bool. Returns (h-2, w-2, C)."""
    s = source.astype(np.float32)
    t = target.astype(np.float32)
    m = mask.astype(bool)
    c = (slice(1, -1), slice(1, -1))
    rhs = np.zeros(s[c].shape, np.float32)
    for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        q = (slice(1 + dy, s.shape[0] - 1 + dy), slice(1 + dx, s.shape[1] - 1 + dx))
        use_source = (m[c] | m[q])[..., None]
        rhs += np.where(use_source, s[c] - s[q], t[c] - t[q])
    # the outer ring is known (the target): move it to the right-hand side
    rhs[0] += t[0, 1:-1]
    rhs[-1] += t[-1, 1:-1]
    rhs[:, 0] += t[1:-1, 0]
    rhs[:, -1] += t[1:-1, -1]
    return rhs


def _fast_span(lo: int, hi: int, size: int) -> tuple[int, int]:
    """Grow [lo, hi) within [0, size) so the DST-I length (interior + 1) factors into small
    primes, which pocketfft transforms several times faster than awkward lengths."""
    lo, hi = max(lo, 0), min(hi, size)
    want = scipy.fft.next_fast_len(hi - lo - 1, real=True) + 1  # box = interior + 2; interior + 1 fast
    grow = want - (hi - lo)
    hi2 = min(hi + grow, size)
    lo2 = max(lo - (grow - (hi2 - hi)), 0)
    return lo2, hi2


def poisson_blend(source: np.ndarray, target: np.ndarray, mask: np.ndarray, *, margin: int = 2) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """Blend ``source`` into ``target`` inside ``mask``, all (H, W[, C]) float images.

    Returns (the solved box, (y0, y1, x0, x1)): the float32 values of f on the box around the
    mask (ring included, equal to the target there). A mask touching the image border is
    fine: the box is clipped and its ring is the target's border.
    """
    if not mask.any():
        return target.astype(np.float32)[0:0, 0:0], (0, 0, 0, 0)
    squeeze = source.ndim == 2
    if squeeze:
        source, target = source[..., None], target[..., None]
    ys, xs = np.nonzero(mask)
    h, w = mask.shape
    y0, y1 = _fast_span(int(ys.min()) - margin, int(ys.max()) + margin + 1, h)
    x0, x1 = _fast_span(int(xs.min()) - margin, int(xs.max()) + margin + 1, w)
    box = target[y0:y1, x0:x1].astype(np.float32)
    if y1 - y0 >= 3 and x1 - x0 >= 3:
        rhs = poisson_rhs(source[y0:y1, x0:x1], target[y0:y1, x0:x1], mask[y0:y1, x0:x1])
        box[1:-1, 1:-1] = solve_dirichlet(rhs)
    return (box[..., 0] if squeeze else box), (y0, y1, x0, x1)
