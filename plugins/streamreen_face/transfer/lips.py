"""The reenacted mouth opens as far as the actor's, and closes where the actor's closes
(``warper lips=actor``, docs/transfer.md; not in the paper).

The paper's shape transfer mixes the source's lip gap into the reenacted shape (a third of
it with w_nr 0.65), so a source that rarely closes its mouth keeps the reenacted mouth open
where the actor's is shut. Here each inner-lip pair (61-67, 62-66, 63-65) keeps the
reenacted shape's midpoint and takes the actor's gap, scaled down to nothing as the actor's
mean gap falls from OPEN_AT to CLOSED_AT inter-ocular distances: the *closure*, 0 open to
1 shut, smoothstep in between so that the lips never snap shut. Where the actor's lips are
shut, a source frame that shows no teeth between its lips (a dark opening, or lips that
meet) keeps the shape transfer's gap: its opening, squeezed to a third, is the crease of
lips that press together. One that shows teeth closes all the way.

A closing mouth is drawn from a source frame whose lips are apart, often over teeth. The
face's Delaunay triangles may join an upper-lip point to a lower-lip one across the teeth,
so inside the outer lips the texture is warped again through LIP_TRIANGLES, a fixed mesh
of the upper lip, the lower lip and the opening between them; the opening's triangles
shrink to nothing as the lips meet (the warp paints thin triangles first, so the lips' own
triangles take their pixels). The source's inner lips are also pulled towards its outer
lips by PULL times the share by which the mouth closes, so that the lips sample lip, not
the teeth's edge (times how much the source shows teeth: others keep their lips whole). Where the lips meet, the actor's own crease (the
dark line where real lips press together, which no open source frame has) is laid in by
its luminance ratio to its surroundings, times the actor's closure and how much the source
shows teeth.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..layout import inter_ocular
from .warp import TriangleRaster, triangle_affines, warp

LIP_PAIRS = np.array([(61, 67), (62, 66), (63, 65)])  # inner lips: upper, lower
OUTER_OF = {60: 48, 61: 50, 62: 51, 63: 52, 64: 54, 65: 56, 66: 57, 67: 58}  # the outer-lip point across the lip
CREASE = (60, 61, 62, 63, 64)  # where lips that meet touch: the upper inner lip
CLOSED_AT, OPEN_AT = 0.03, 0.06  # the actor's mean inner-lip gap in inter-ocular distances
PULL = 0.2  # at most this share of the lip's thickness
CREASE_WIDTH = 0.05  # inter-ocular distances: the band around the crease line
CREASE_SCALE = 0.03  # inter-ocular distances: the surroundings the crease is darker than
LIP_TRIANGLES = np.array([  # upper lip, lower lip (outer 48-59, inner 60-67), the opening
    (48, 49, 60), (49, 61, 60), (49, 50, 61), (50, 51, 61), (51, 62, 61), (51, 63, 62), (51, 52, 63), (52, 53, 63), (53, 64, 63), (53, 54, 64),
    (54, 55, 64), (55, 65, 64), (55, 56, 65), (56, 57, 65), (57, 66, 65), (57, 67, 66), (57, 58, 67), (58, 59, 67), (59, 60, 67), (59, 48, 60),
    (60, 61, 67), (61, 66, 67), (61, 62, 66), (62, 65, 66), (62, 63, 65), (63, 64, 65)], np.int32)
TEETH_RATIO = (1.0, 1.3)  # the opening's bright end over the lips: no teeth, teeth
INNER = np.arange(60, 68)
MEET = 1e-3  # px: the gap of lips that meet (not 0: a triangle must keep an inverse)


def lip_gap(points: np.ndarray) -> float:
    """Mean inner-lip gap of (68, 2) landmarks in their pixels."""
    p = np.asarray(points, np.float64)
    return float(np.mean(np.linalg.norm(p[LIP_PAIRS[:, 0]] - p[LIP_PAIRS[:, 1]], axis=1)))


def closure(actor: np.ndarray) -> float:
    """0 (open) to 1 (shut): how closed the (68, 2) ``actor`` landmarks' mouth is."""
    g = lip_gap(actor) / max(float(inter_ocular(np.asarray(actor, np.float64))), 1e-9)
    x = float(np.clip((OPEN_AT - g) / (OPEN_AT - CLOSED_AT), 0.0, 1.0))
    return x * x * (3 - 2 * x)


def follow_actor(reenacted: np.ndarray, actor: np.ndarray, teeth: float = 1.0) -> np.ndarray:
    """(68, 2) float32: ``reenacted`` with each inner-lip pair about its own midpoint at the
    (68, 2) ``actor``'s gap times 1 - :func:`closure`; as the actor's mouth shuts, plus the
    pair's own gap (the shape transfer's) times 1 - ``teeth`` (how much the source frames
    show teeth, 0 to 1): a dark opening squeezed by the shape transfer reads as the crease
    of shut lips, teeth would read as a white line, so they go."""
    out = np.array(reenacted, np.float32)
    a = np.asarray(actor, np.float64)
    shut = closure(a)
    for up, low in LIP_PAIRS:
        own = (out[up].astype(np.float64) - out[low]) / 2
        set_gap(out, up, low, (a[up] - a[low]) / 2 * (1.0 - shut) + own * shut * (1.0 - teeth))
    return out


def set_gap(points: np.ndarray, up: int, low: int, half: np.ndarray) -> None:
    """Move ``points[up]`` and ``points[low]`` ((N, 2), in place) to their midpoint plus and
    minus ``half`` (2,), at least MEET / 2 long, so that every triangle keeps an inverse."""
    length = float(np.linalg.norm(half))
    if length < MEET / 2:
        half = np.array([0.0, -MEET / 2]) if length < 1e-12 else half * (MEET / 2 / length)
    mid = (points[up].astype(np.float64) + points[low]) / 2
    points[up], points[low] = mid + half, mid - half


def _quantile(values: np.ndarray, q: float) -> float:
    """The ``q`` quantile of a 1-D array, nearest rank (np.percentile's overhead is most of
    the cost on a mouth's few hundred pixels)."""
    k = min(int(q * len(values)), len(values) - 1)
    return float(np.partition(values, k)[k])


def teeth_shown(picture: np.ndarray, points: np.ndarray) -> float:
    """0 to 1: how much the mouth of ``picture`` (h, w, 3) uint8 with (68, 2) landmarks
    ``points`` shows teeth: the 90th percentile of the luminance between the inner lips over
    the lips' median, smoothstep from TEETH_RATIO[0] (a dark opening, or lips that meet) to
    TEETH_RATIO[1]; 0 where the inner lips enclose under 3 pixels."""
    p = np.asarray(points, np.float64)
    h, w = picture.shape[:2]
    x0, y0 = np.maximum(np.floor(p[48:60].min(0)).astype(int) - 2, 0)
    x1, y1 = np.minimum(np.ceil(p[48:60].max(0)).astype(int) + 3, (w, h))
    if x1 - x0 < 3 or y1 - y0 < 3:
        return 0.0
    lum = cv2.cvtColor(np.ascontiguousarray(picture[y0:y1, x0:x1]), cv2.COLOR_RGB2GRAY).astype(np.float32)
    inner, outer = np.zeros(lum.shape, np.uint8), np.zeros(lum.shape, np.uint8)
    cv2.fillPoly(inner, [np.round((p[INNER] - (x0, y0)) * 16).astype(np.int32)], 1, cv2.LINE_8, 4)
    cv2.fillPoly(outer, [np.round((p[48:60] - (x0, y0)) * 16).astype(np.int32)], 1, cv2.LINE_8, 4)
    lips = (outer > 0) & (inner == 0)
    if inner.sum() < 3 or not lips.any():
        return 0.0
    ratio = _quantile(lum[inner > 0], 0.9) / max(_quantile(lum[lips], 0.5), 1.0)
    x = float(np.clip((ratio - TEETH_RATIO[0]) / (TEETH_RATIO[1] - TEETH_RATIO[0]), 0.0, 1.0))
    return x * x * (3 - 2 * x)


def onto_lips(source: np.ndarray, gap: float, pull: float = PULL) -> np.ndarray:
    """(N >= 68, 2) float32 source landmarks whose inner lips move towards their outer lips
    by ``pull`` times the share by which the mouth closes: 1 - ``gap`` (the reenacted gap,
    in the source's pixels) / the source's own gap, if positive."""
    out = np.array(source, np.float32)
    share = float(np.clip(1 - gap / max(lip_gap(out[:68]), 1e-6), 0.0, 1.0))
    for inner, outer in OUTER_OF.items():
        out[inner] += pull * share * (out[outer] - out[inner])
    return out


def crease_factor(actor_lips: np.ndarray, reach: np.ndarray, reenacted: np.ndarray, shut: float) -> np.ndarray | None:
    """(h, w) float32 in (0, 1] multiplying the texture along the reenacted upper inner lip
    (``reenacted`` (68, 2) in the box's pixels): the actor's crease (:func:`dark_line`
    of ``actor_lips`` (h, w, 3), the actor's lips warped onto the reenacted shape, where
    ``reach`` (h, w) bool), times ``shut``; None where ``shut`` is 0."""
    if shut <= 0 or not reach.any():
        return None
    points = np.asarray(reenacted, np.float64)
    return dark_line(actor_lips, reach, [points[list(CREASE)]], [shut], float(inter_ocular(points)))


def dark_line(picture: np.ndarray, reach: np.ndarray, lines: list[np.ndarray], strengths: list[float], iod: float,
              width: float = CREASE_WIDTH, scale: float = CREASE_SCALE) -> np.ndarray:
    """(h, w) float32 in (0, 1]: the luminance of ``picture`` (h, w, 3) over its Gaussian
    surroundings (``scale`` inter-ocular distances ``iod``, within ``reach`` (h, w) bool),
    only where darker, in a band ``width`` inter-ocular distances wide along each polyline
    of ``lines`` ((N, 2) in the picture's pixels), times its strength; 1 elsewhere."""
    weight = reach.astype(np.float32)
    lum = (picture.astype(np.float32).mean(-1) + 1.0) * weight
    sigma = max(scale * iod, 0.5)
    around = cv2.GaussianBlur(lum, (0, 0), sigma) / np.maximum(cv2.GaussianBlur(weight, (0, 0), sigma), 1e-6)
    ratio = np.where(reach, np.minimum(lum / np.maximum(around, 1e-6), 1.0), 1.0)
    band = np.zeros(lum.shape, np.float32)
    for line, strength in zip(lines, strengths):
        if strength > 0:
            corners = np.round(np.asarray(line, np.float64) * 16).astype(np.int32)
            cv2.polylines(band, [corners], False, float(strength), max(1, round(width * iod)), cv2.LINE_AA, 4)
    band = cv2.GaussianBlur(band, (0, 0), max(width * iod / 4, 0.5))
    return (1.0 - band * (1.0 - ratio)).astype(np.float32)


def lip_texture(sources: list[tuple[np.ndarray, np.ndarray, float]], reenacted: np.ndarray,
                box: tuple[int, int, int, int], image_shape: tuple[int, int]) -> tuple[tuple[int, int, int, int], np.ndarray, np.ndarray]:
    """The mouth warped through LIP_TRIANGLES onto ``reenacted`` (68, 2), within ``box``
    (x0, y0, x1, y1) of an image of ``image_shape`` (H, W): (the lips' own box (x0, y0, x1,
    y1) in image pixels, within ``box``; the cross-dissolve there of the ``sources``
    (landmarks (N >= 68, 2), picture (h, w, 3) uint8, beta), (y1 - y0, x1 - x0, 3) float32,
    zero outside the lips; where it reaches, (y1 - y0, x1 - x0) bool)."""
    dst = np.asarray(reenacted, np.float32)[48:68]  # the lips alone, so the raster's box is theirs
    triangles = LIP_TRIANGLES - 48
    raster = TriangleRaster(dst, triangles, image_shape, clip=box)
    part = np.zeros(raster.ids.shape + (3,), np.float32)
    if raster.inside.any():
        for pts, picture, b in sources:
            part += b * warp(picture, raster, triangle_affines(dst, np.asarray(pts, np.float32)[48:68], triangles)).astype(np.float32)
    return raster.box, part, raster.inside
