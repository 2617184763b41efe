"""The actor's glasses, kept whole on top of the new face (issue 19).

A glasses rim is a thin dark line that rings each eye. Thin metal rims are too light and
too thin for the skin model alone (:func:`.region.foreign` finds a rim only where it is one
unbroken patch of non-skin), so the rims are found as lines: pixels darker than their
surroundings, or less skin-like, within a structuring element of 0.08 inter-ocular
distances (a morphological black-hat), outside the eyes, brows, lips and nostrils.

Whether a face wears glasses is judged from the rim's likeliest course around each eye, a
closed path through the ring 0.3 to 0.65 inter-ocular distances from its centre
(:func:`rim_paths`), by the share of its directions that lie on such lines. A rim gives a
long run of them; creases, wrinkles and hair give short stretches at scattered distances.
One frame's figure is noisy (on ``shared/data/videos``, 2026-12-17, every tenth frame: d9,
thin metal rims, median 0.65 and 10th percentile 0.45; the faces without glasses medians
0.04-0.21 and at most 0.35), so the warper averages it over the frames of a track
(:func:`rim_evidence`) and keeps the rims where the average reaches :data:`WEARS_GLASSES`.
Clear plastic frames (d12, median 0.08) are skin-coloured and nearly edgeless at this
scale: they are not found, and are replaced with the face as before.

Pure functions of one face's box: gray (h, w) uint8, skin likelihood (h, w) float32 and
(68, 2) landmarks in box coordinates.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..layout import LEFT_EYE, RIGHT_EYE, inter_ocular
from .region import _dark_feature_masks, closed_path

WEARS_GLASSES = 0.45
RING = (0.3, 0.65)  # inter-ocular distances from an eye's centre where a rim lies
EVIDENCE_WEIGHT = 0.1  # each frame's share of the running average


def _eyes_zone(points: np.ndarray, shape: tuple[int, int]) -> tuple[slice, slice]:
    """The part of a picture of ``shape`` (h, w) within 0.8 inter-ocular distances of either
    eye's centre, as (rows, columns): all a rim and its bridge can reach."""
    iod = float(inter_ocular(points))
    centres = np.stack([points[RIGHT_EYE].mean(0), points[LEFT_EYE].mean(0)])
    lo = np.maximum(np.floor(centres.min(0) - 0.8 * iod), 0).astype(int)
    hi = np.minimum(np.ceil(centres.max(0) + 0.8 * iod), (shape[1], shape[0])).astype(int)
    return slice(lo[1], max(hi[1], lo[1])), slice(lo[0], max(hi[0], lo[0]))


def rim_lines(gray: np.ndarray, skin: np.ndarray, points: np.ndarray, *, depth: float = 8.0, skin_depth: float = 0.2) -> np.ndarray:
    """(h, w) bool: thin dark lines around the eyes, of a glasses rim's kind.

    A pixel is on one where the closing of ``gray`` (h, w) uint8 over a disc of 0.08
    inter-ocular distances exceeds it by more than ``depth`` grey levels, or the closing of
    ``skin`` (h, w) float32 exceeds it by more than ``skin_depth``; the eyes (grown 0.08
    inter-ocular distances), the brows' lifted hulls (0.3 up, grown 0.1: where a raised brow
    may really be, and whose edges ring the top of a bare eye as a rim would), the lips and
    the nostrils are left out. A rim's stretch across a brow's lifted hull is left out with
    it. Only the pixels within 0.8 inter-ocular distances of an eye's centre are looked at.
    """
    iod = float(inter_ocular(points))
    rows, cols = _eyes_zone(points, gray.shape)
    size = max(3, int(round(0.08 * iod)) | 1)
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    zone_gray, zone_skin = gray[rows, cols], skin[rows, cols]
    lines = np.zeros(gray.shape, bool)
    if zone_gray.size == 0:
        return lines
    dark = cv2.morphologyEx(zone_gray, cv2.MORPH_BLACKHAT, disc) > depth
    unskin = cv2.morphologyEx(zone_skin, cv2.MORPH_CLOSE, disc) - zone_skin > skin_depth
    origin = np.array([cols.start, rows.start], np.float32)
    (features,) = _dark_feature_masks(points - origin, zone_gray.shape, (0.08, 0.1, 0.1))
    lines[rows, cols] = (dark | unskin) & (features == 0)
    return lines


ANGLES, STEPS = 48, 24


def rim_paths(lines: np.ndarray, points: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """For each eye, the rim's likeliest course: (centre (2,), radius (A,) px in each of A
    directions, on (A,) bool: whether the course lies on ``lines`` there).

    The ring around the eye (:data:`RING`) is unwrapped into A directions by 24 distances,
    and the course is the cheapest closed path through it (:func:`.region.closed_path`,
    moving at most two distances between neighbouring directions) where a pixel on a line
    (or beside one) costs 0 and any other 1: it follows a rim all round, while scattered
    creases, wrinkles and hairs give it only short stretches."""
    iod = float(inter_ocular(points))
    angles = np.arange(ANGLES) * (2 * np.pi / ANGLES)
    radii = np.linspace(RING[0] * iod, RING[1] * iod, STEPS, dtype=np.float32)
    near = cv2.dilate(lines.astype(np.uint8), np.ones((3, 3), np.uint8))
    out = []
    for eye in (RIGHT_EYE, LEFT_EYE):
        centre = points[eye].mean(0).astype(np.float32)
        xs = (centre[0] + np.cos(angles)[:, None] * radii[None, :]).astype(np.float32)
        ys = (centre[1] + np.sin(angles)[:, None] * radii[None, :]).astype(np.float32)
        support = cv2.remap(near, xs, ys, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0) > 0
        path = closed_path(1.0 - support.astype(np.float32), max_step=2)
        out.append((centre, radii[path], support[np.arange(ANGLES), path]))
    return out


def rim_coverage(paths: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> float:
    """The share of directions in which the rim's course (``paths`` of :func:`rim_paths`)
    lies on a line, the smaller of the two eyes' (0 to 1)."""
    return float(min(on.mean() for _, _, on in paths))


def rim_evidence(coverage: float, before: float | None) -> float:
    """The running average of :func:`rim_coverage` over a track: ``before`` None on its first
    frame."""
    return coverage if before is None else (1 - EVIDENCE_WEIGHT) * before + EVIDENCE_WEIGHT * coverage


def rim_mask(lines: np.ndarray, points: np.ndarray, paths: list[tuple[np.ndarray, np.ndarray, np.ndarray]], *,
             width: float = 0.05) -> np.ndarray:
    """(h, w) bool: the rims and the bridge of a pair of glasses, from ``lines`` and their
    ``paths`` (:func:`rim_paths`).

    Around each eye, the rim is the lines within ``width`` inter-ocular distances of its
    course, in the directions where the course runs on a line and beside them. The bridge
    is the lines between the two rims, within 0.2 inter-ocular distances of the line joining
    the eyes. Not grown: a pixel beside a rim is the actor's skin, or the skin seen through
    clear nose pads, which would show as a pale fringe on a darker user.
    """
    iod = float(inter_ocular(points))
    ys, xs = np.nonzero(lines)
    x, y = xs.astype(np.float32), ys.astype(np.float32)
    keep = np.zeros(len(xs), bool)
    for centre, radius, on in paths:
        dx, dy = x - centre[0], y - centre[1]
        direction = np.round(np.mod(np.arctan2(dy, dx), 2 * np.pi) / (2 * np.pi) * ANGLES).astype(int) % ANGLES
        beside = on | np.roll(on, 1) | np.roll(on, -1)  # where the course runs on a line, and beside it
        keep |= beside[direction] & (np.abs(np.hypot(dx, dy) - radius[direction]) <= width * iod)
    a, b = paths[0][0], paths[1][0]
    span = float(np.hypot(*(b - a)))
    along = (b - a) / max(span, 1e-6)
    t = (x - a[0]) * along[0] + (y - a[1]) * along[1]
    across = -(x - a[0]) * along[1] + (y - a[1]) * along[0]
    keep |= (t > 0.3 * span) & (t < 0.7 * span) & (np.abs(across) < 0.2 * iod)
    mask = np.zeros(lines.shape, bool)
    mask[ys[keep], xs[keep]] = True
    return mask


def find_rims(gray: np.ndarray, skin: np.ndarray, points: np.ndarray, before: float | None,
              keep: bool = False) -> tuple[float, np.ndarray | None]:
    """One frame's step of the track's glasses rims: (the running evidence, with ``before``
    the track's on the frames before, None on its first; the rims (h, w) bool where that
    evidence reaches :data:`WEARS_GLASSES`, or on every frame with ``keep``, else None)."""
    lines = rim_lines(gray, skin, points)
    paths = rim_paths(lines, points)
    evidence = rim_evidence(rim_coverage(paths), before)
    return evidence, rim_mask(lines, points, paths) if keep or evidence >= WEARS_GLASSES else None
