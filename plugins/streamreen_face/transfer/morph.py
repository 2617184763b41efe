"""The in-between cross-dissolve as a morph (docs/transfer.md, "The dissolve as a morph").

The warper mixes the source frames of the selections around t (paper 6.1), each warped
onto the reenacted shape through the landmark triangulation. Between the landmarks their
features need not line up: a nostril, an iris or a lid crease sits a few pixels apart in
each, and the plain mix draws it twice, faintly. Here each picture is moved onto the
layout the weights average to before the mix. With picture r of the largest weight as the
reference and F_j the optical flow from r to picture j (r(x) ~ j(x + F_j(x)), F_r = 0), the
mean layout is D = sum_j b_j F_j, and the output at y takes picture j at y - D(y) + F_j(y).
For two pictures at weight t this is the classic morph: r moved by t F, j by -(1 - t) F.
The layout is the same whichever picture is the reference (F_jk ~ F_rk - F_rj), so it moves
as smoothly as the weights do, where carrying every picture onto the reference's layout
jumps when the largest weight changes hands.

The flow is held to zero over the lips and the mouth (``hold``): the lips' own texture is
laid on by :mod:`.lips` and a flow across an opening mouth tears the lips' outline. It is
smoothed and bounded by MAX_SHIFT inter-ocular distances: the landmarks have already
aligned the pictures to within that, and a larger flow is a mismatch, not a feature.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..layout import OUTER_LIPS, inter_ocular

MAX_SHIFT = 0.06  # inter-ocular distances
SMOOTH = 0.02  # inter-ocular distances: the Gaussian over the flow


def _flow(reference: np.ndarray, other: np.ndarray) -> np.ndarray:
    """(h, w, 2) float32 F with reference(x) ~ other(x + F(x)), for (h, w) uint8 pictures."""
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_FAST)
    return dis.calc(reference, other, None)


def morphed_mix(pictures: list[np.ndarray], betas: list[float], inside: np.ndarray, hold: np.ndarray,
                iod: float) -> np.ndarray:
    """sum_j betas[j] pictures[j], each moved onto the layout the betas average to.

    ``pictures``: (h, w, 3) float32 in [0, 255], the warped source frames, zero outside
    ``inside`` (h, w) bool; ``betas`` summing to 1; ``hold`` (h, w) float32 in [0, 1]: 1
    where no picture moves; ``iod``: the face's inter-ocular distance in px.
    Returns (h, w, 3) float32, zero outside ``inside``.
    """
    if len(pictures) < 2 or iod <= 0:
        return sum(b * p for b, p in zip(betas, pictures))
    r = int(np.argmax(betas))
    grey = [cv2.cvtColor(np.clip(p + 0.5, 0, 255).astype(np.uint8), cv2.COLOR_RGB2GRAY) for p in pictures]
    free = (1.0 - hold) * inside
    limit, sigma = MAX_SHIFT * iod, SMOOTH * iod
    flows = []
    for j, g in enumerate(grey):
        if j == r:
            flows.append(np.zeros(g.shape + (2,), np.float32))
            continue
        f = cv2.GaussianBlur(_flow(grey[r], g), (0, 0), sigma)
        length = np.sqrt(f[..., 0] ** 2 + f[..., 1] ** 2)
        flows.append(f * (np.minimum(1.0, limit / np.maximum(length, 1e-6)) * free)[..., None])
    mean = sum(b * f for b, f in zip(betas, flows))
    h, w = inside.shape
    grid = np.dstack(np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32)))
    weight = inside.astype(np.float32)
    out = np.zeros_like(pictures[0])
    reached = np.zeros((h, w), np.float32)
    for b, picture, f in zip(betas, pictures, flows):
        at = grid + (f - mean)
        out += b * cv2.remap(picture, at[..., 0], at[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        reached += b * cv2.remap(weight, at[..., 0], at[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    edge = (reached < 0.999) & inside  # near the warp's edge the moved pictures bring in its zeros
    out[edge] /= np.maximum(reached[edge], 1e-6)[:, None]
    short = (reached <= 0.5) & inside  # where they hardly reach: the plain mix
    if short.any():
        out[short] = sum(b * p[short] for b, p in zip(betas, pictures))
    out[~inside] = 0
    return out

HOLD_GROW = 0.05  # inter-ocular distances around the outer lips where nothing moves
HOLD_FEATHER = 0.03  # inter-ocular distances: the Gaussian over the hold's edge


def lip_hold(points: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """(y1 - y0, x1 - x0) float32 in [0, 1]: 1 over the outer lips of the (68, 2) image
    landmarks ``points`` grown by HOLD_GROW, fading to 0 over HOLD_FEATHER; in ``box``
    (x0, y0, x1, y1)."""
    x0, y0, x1, y1 = box
    iod = float(inter_ocular(points))
    hull = cv2.convexHull(np.round(points[OUTER_LIPS] - np.float32([x0, y0])).astype(np.int32))
    hold = np.zeros((y1 - y0, x1 - x0), np.uint8)
    cv2.fillConvexPoly(hold, hull, 1)
    grow = max(1, round(HOLD_GROW * iod))
    hold = cv2.dilate(hold, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * grow + 1, 2 * grow + 1)))
    return np.minimum(1.0, cv2.GaussianBlur(hold.astype(np.float32), (0, 0), max(0.5, HOLD_FEATHER * iod)) * 2)
