"""The user's irises turned to where the actor's look (``warper irises=actor``,
docs/transfer.md; not in the paper).

The selected source frames look where the user looked, most often straight ahead, so the
result stared ahead where the actor looked aside. Per eye, the iris position along the
eye (:func:`..match.gaze.iris_positions`, in eye widths from the middle of the corners) of
the actor and of the warped user are compared, and the inside of the user's eye (the
polygon of its lids) is moved along the eye's axis by the difference, at most MAX_SHIFT
eye widths: by all of it over the middle of the eye, falling smoothly to nothing over the
RAMP of the eye's width next to each corner, so that the corners and the lids stay where
they are. Only along the eye: looking up or down moves the lids, which the shape transfer
already follows.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..layout import LEFT_EYE, RIGHT_EYE
from ..match.gaze import iris_positions

MAX_SHIFT = 0.2  # eye widths: the most an iris is moved (the ramps keep the warp one-to-one up to 0.23)
RAMP = 0.35  # of the eye's width: the stretch next to each corner over which the move fades out


def iris_shifts(user: np.ndarray, actor: np.ndarray, closures: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """(2,) float32: per eye (right, left), how far along the eye, in eye widths, the user's
    iris is to move: the actor's (4,) :func:`iris_positions` less the user's, clipped to
    MAX_SHIFT, times 1 - the eye's closure; 0 for an eye without a position on either side."""
    shift = np.asarray(actor, np.float64)[[0, 2]] - np.asarray(user, np.float64)[[0, 2]]
    shift = np.clip(np.nan_to_num(shift, nan=0.0), -MAX_SHIFT, MAX_SHIFT) * (1.0 - np.asarray(closures, np.float64))
    return shift.astype(np.float32)


def _along(t: np.ndarray) -> np.ndarray:
    """The share of the move at ``t`` (0 at one corner, 1 at the other): 1 in the middle,
    smoothstep down to 0 over RAMP next to each corner."""
    def smooth(x: np.ndarray) -> np.ndarray:
        x = np.clip(x, 0.0, 1.0)
        return x * x * (3 - 2 * x)
    return smooth(t / RAMP) * smooth((1 - t) / RAMP)


def turned_irises(texture: np.ndarray, points: np.ndarray, shifts: np.ndarray) -> np.ndarray:
    """(h, w, 3) float32: ``texture`` (h, w, 3) float32 with the inside of each eye of the
    (68, 2) ``points`` (in its pixels) moved along the eye by ``shifts`` (2,) eye widths
    (:func:`iris_shifts`)."""
    out = texture
    h, w = texture.shape[:2]
    for eye, shift in zip((RIGHT_EYE, LEFT_EYE), shifts):
        if abs(float(shift)) < 1e-3:
            continue
        pts = np.asarray(points, np.float64)[eye]
        axis = pts[3] - pts[0]
        width = float(np.linalg.norm(axis))
        if width < 4:
            continue
        x0, y0 = np.maximum(np.floor(pts.min(0)).astype(int) - 2, 0)
        x1, y1 = np.minimum(np.ceil(pts.max(0)).astype(int) + 3, (w, h))
        if x1 - x0 < 3 or y1 - y0 < 3:
            continue
        mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.fillConvexPoly(mask, np.round(pts - (x0, y0)).astype(np.int32), 1)
        inside = cv2.GaussianBlur(mask.astype(np.float32), (0, 0), 0.7)
        ys, xs = np.mgrid[y0:y1, x0:x1].astype(np.float64)
        ux = axis / width
        t = ((xs - pts[0, 0]) * ux[0] + (ys - pts[0, 1]) * ux[1]) / width
        move = float(shift) * width * _along(t) * inside  # px along the axis
        map_x = (xs - move * ux[0]).astype(np.float32)
        map_y = (ys - move * ux[1]).astype(np.float32)
        if out is texture:
            out = texture.copy()
        out[y0:y1, x0:x1] = cv2.remap(texture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    return out


def follow_gaze(texture: np.ndarray, points: np.ndarray, actor_picture: np.ndarray, actor: np.ndarray,
                closures: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """(texture (h, w, 3) float32 with the user's irises turned, the (2,) shifts): the
    user's warped ``texture`` with reenacted ``points`` (68, 2) against the actor's
    ``actor_picture`` (h, w, 3) uint8 with landmarks ``actor`` (68, 2), both in the same
    pixels; ``closures``: how shut each reenacted eye is made (:func:`.lids.eye_closures`)."""
    grey = cv2.cvtColor(np.clip(texture + 0.5, 0, 255).astype(np.uint8), cv2.COLOR_RGB2GRAY)
    user = iris_positions(grey, points)
    seen = iris_positions(cv2.cvtColor(actor_picture, cv2.COLOR_RGB2GRAY), actor)
    shifts = iris_shifts(user, seen, closures)
    return turned_irises(texture, points, shifts), shifts
