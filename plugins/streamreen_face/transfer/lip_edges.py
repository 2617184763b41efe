"""The lower lip's outer edge found by colour on a source frame (not in the paper).

dlib's outer lower-lip landmarks (55-59) sit well inside a full lower lip: on d11.mp4's
child they cover about the upper half of it. The warp carries the lip below them as if it
were chin, so on an actor with thinner lips the result showed a second, blurred lower lip
"running well below the lip line onto the chin" (blind reviews, docs/results.md). Here each
of those landmarks is moved, along the line from its inner-lip partner through it, to
where the lip's redness (CIELAB a*) gives way to the chin's: the crossing of the midpoint
between the lip's median a* and the chin's, nearest the landmark, within MAX_OUT
inter-ocular distances outwards and MAX_IN inwards. Where lip and chin differ by less than
MIN_CONTRAST in a*, or no crossing is found, a landmark stays where it is.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..layout import inter_ocular

MAX_OUT = 0.2  # inter-ocular distances a landmark may move outwards (down the chin)
MAX_IN = 0.06  # and inwards, towards the mouth
MIN_CONTRAST = 6.0  # a* levels (OpenCV's 0-255 scale) between lip and chin below which nothing moves
# outer lower-lip landmark: its partners on the inner lower lip (averaged)
PARTNERS = {55: (65,), 56: (65, 66), 57: (66,), 58: (66, 67), 59: (67,)}
CHIN = {55: 10, 56: 9, 57: 8, 58: 7, 59: 6}  # the jaw landmark below each, where the chin's colour is sampled


def _sample(values: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) float32: ``values`` (h, w) float32 at (N, 2) float points, bilinear, edges clamped."""
    maps = np.ascontiguousarray(points, np.float32).reshape(-1, 1, 2)
    return cv2.remap(values, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()


def lower_lip_edges(picture: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(68, 2) float32: ``points`` (68, 2) with the outer lower-lip landmarks 55-59 moved to
    the lip's edge in ``picture`` (H, W, 3) uint8 RGB; the other landmarks unchanged."""
    points = np.asarray(points, np.float32)
    iod = float(inter_ocular(points))
    if iod < 8:
        return points
    lo = np.floor(np.vstack([points[48:68], points[6:11]]).min(0) - 0.05 * iod).astype(int)
    hi = np.ceil(np.vstack([points[48:68], points[6:11]]).max(0) + 0.05 * iod).astype(int) + 1
    h, w = picture.shape[:2]
    x0, y0, x1, y1 = max(lo[0], 0), max(lo[1], 0), min(hi[0], w), min(hi[1], h)
    if x1 - x0 < 4 or y1 - y0 < 4:
        return points
    redness = cv2.cvtColor(picture[y0:y1, x0:x1], cv2.COLOR_RGB2LAB)[..., 1].astype(np.float32)
    redness = cv2.GaussianBlur(redness, (0, 0), max(0.01 * iod, 0.8))
    local = points - np.float32([x0, y0])
    inner = {k: local[list(p)].mean(0) for k, p in PARTNERS.items()}
    body = np.vstack([inner[k] + f * (local[k] - inner[k]) for k in PARTNERS for f in (0.3, 0.5, 0.7)])
    chin = np.vstack([local[k] + f * (local[CHIN[k]] - local[k]) for k in PARTNERS for f in (0.45, 0.6, 0.75)])
    lip, skin = float(np.median(_sample(redness, body))), float(np.median(_sample(redness, chin)))
    if lip - skin < MIN_CONTRAST:
        return points
    level = 0.5 * (lip + skin)
    step = 0.5
    offsets = np.arange(-MAX_IN * iod, MAX_OUT * iod + step, step, dtype=np.float32)
    out = points.copy()
    for k in PARTNERS:
        direction = local[k] - inner[k]
        length = float(np.hypot(*direction))
        if length < 1e-3:
            direction, length = local[8] - local[k], float(np.hypot(*(local[8] - local[k])))
            if length < 1e-3:
                continue
        direction = direction / length
        profile = _sample(redness, local[k] + offsets[:, None] * direction) - level
        # where the profile falls from lip to chin (outwards), the one nearest the landmark
        falls = np.nonzero((profile[:-1] >= 0) & (profile[1:] < 0))[0]
        if falls.size == 0:
            continue
        i = falls[np.argmin(np.abs(offsets[falls]))]
        t = offsets[i] + step * profile[i] / (profile[i] - profile[i + 1])
        out[k] = points[k] + t * direction
    return out
