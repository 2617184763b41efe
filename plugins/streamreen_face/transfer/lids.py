"""The reenacted eyes shut where the actor's shut (``warper eyelids=actor``, docs/transfer.md;
not in the paper).

The shape transfer keeps a third of the source's lid gap, so an open-eyed source frame on
an actor whose eyes are shut leaves the user's eyes as half-open slits of iris. Here, per
eye, the *closure* rises from 0 to 1 as the actor's mean lid gap (37-41 and 38-40, 43-47
and 44-46) falls from OPEN_AT to SHUT_AT inter-ocular distances (smoothstep), and each lid
pair keeps its midpoint while its gap shrinks by the closure: shut, the eye's opening
shrinks to nothing (the warp paints its sliver triangles first, so the lids take their
pixels) and the user's upper lid covers it. Open eyes keep the user's own shape. Where
they shut, the actor's lash line (the dark line a shut eye has, which an open source frame
has not) is laid along the reenacted upper lid by its luminance ratio to its surroundings,
times the closure.
"""

from __future__ import annotations

import numpy as np

from ..layout import inter_ocular
from .lips import dark_line, set_gap

LID_PAIRS = (((37, 41), (38, 40)), ((43, 47), (44, 46)))  # right eye, left eye: upper, lower
UPPER_LIDS = ((36, 37, 38, 39), (42, 43, 44, 45))
SHUT_AT, OPEN_AT = 0.035, 0.07  # the actor's mean lid gap in inter-ocular distances
LASH_WIDTH = 0.04  # inter-ocular distances: the band along the upper lid
LASH_SCALE = 0.03  # inter-ocular distances: the surroundings the lash line is darker than


def eye_closures(actor: np.ndarray) -> tuple[float, float]:
    """(right, left), each 0 (open) to 1 (shut): how closed the (68, 2) ``actor``
    landmarks' eyes are."""
    a = np.asarray(actor, np.float64)
    iod = max(float(inter_ocular(a)), 1e-9)
    out = []
    for pairs in LID_PAIRS:
        gap = float(np.mean([np.linalg.norm(a[u] - a[low]) for u, low in pairs])) / iod
        x = float(np.clip((OPEN_AT - gap) / (OPEN_AT - SHUT_AT), 0.0, 1.0))
        out.append(x * x * (3 - 2 * x))
    return out[0], out[1]


def shut_lids(reenacted: np.ndarray, closures: tuple[float, float]) -> np.ndarray:
    """(68, 2) float32: ``reenacted`` with each lid pair about its own midpoint, its gap
    times 1 - the eye's closure (:func:`.lips.set_gap`)."""
    out = np.array(reenacted, np.float32)
    for pairs, c in zip(LID_PAIRS, closures):
        if c <= 0:
            continue
        for up, low in pairs:
            set_gap(out, up, low, (out[up].astype(np.float64) - out[low]) / 2 * (1.0 - c))
    return out


def lash_factor(actor_picture: np.ndarray, reach: np.ndarray, reenacted: np.ndarray,
                closures: tuple[float, float]) -> np.ndarray | None:
    """(h, w) float32 in (0, 1] multiplying the texture along each reenacted upper lid
    (``reenacted`` (68, 2) in the picture's pixels): the actor's lash line, from
    ``actor_picture`` (h, w, 3) (the actor warped onto the reenacted shape, where ``reach``
    (h, w) bool), times the eye's closure; None where neither eye shuts."""
    if max(closures) <= 0 or not reach.any():
        return None
    points = np.asarray(reenacted, np.float64)
    return dark_line(actor_picture, reach, [points[list(lid)] for lid in UPPER_LIDS], list(closures),
                     float(inter_ocular(points)), LASH_WIDTH, LASH_SCALE)
