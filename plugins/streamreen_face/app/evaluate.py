"""Quality figures of a reenactment, measured on the videos themselves.

All use dlib's HOG detector and 68-point predictor (the tracker's pure functions, without
flow correction, so the figures see what is in the pictures) and, for identity, the
face-recognition ResNet that ``face-recognition-models`` ships.

identity_transfer  1 - d(R, S) / d(T, S), d the distance between the mean face embeddings
expr_corr          mean Pearson correlation, target vs output, of mouth opening and width,
                   eye openings and brow height (each over the inter-ocular distance)
jitter_ratio       landmark jitter of the output over that of the target
flicker_ratio      mean absolute frame-to-frame change inside the inner face, output over target
outside_psnr       PSNR of output against target outside the target's dilated face hull
face_rate          share of target frames with a face where the output has one too (any
                   face: a transfer switched off leaves the actor's, and still counts)
swap_rate          share of the sampled target frames (EMBED_FRAMES by default, evenly spaced) with a
                   face where the output's face embedding is nearer the user's mean embedding
                   than the actor's own embedding on that frame (an output without a face there
                   counts as not swapped)
source_match_rate  share of the same frames where the output's embedding lies within
                   SAME_PERSON (0.6, dlib's own same-person threshold) of the user's mean
touched_rate       share of target frames with a face where the output's inner face differs
                   from the target's by more than REPLACED grey levels on average: changed at
                   all, beyond what re-encoding does
show_through       the actor's fine detail surviving in the output: per target frame with a
                   face, the correlation of the output's band-pass detail (difference of
                   Gaussians, sigmas DETAIL_BAND px, of the grey picture) with the target's,
                   inside the actor's brows and eyes (the hull of landmarks 17-26 and 36-47,
                   grown DETAIL_GROW inter-ocular distances), less the actor's glasses rims
                   where the target's faces are found to wear them (transfer/glasses.py,
                   the evidence averaged over the frames since the last cut, as the warper
                   does; the rims are kept on purpose); mean over frames. 1 when the
                   actor's brows, lashes and eyeliner are all still there, about 0 when
                   another face's detail replaced them (docs/results.md)
skin_detail        the output's fine detail on the actor's skin against the target's: per
                   target frame with a face, the root-mean-square of the grey picture less its
                   Gaussian of SKIN_DETAIL_SIGMA px, output over target, over the inner face
                   off its features (each feature's hull grown SKIN_ZONE_GROW inter-ocular
                   distances); mean over frames. 1: the face is as sharp and grainy as the
                   actor's; below 1 it reads as waxy or blurred, above 1 as oversharpened
bright_skin        the output's skin brighter than the actor's light gives: per target frame
                   with a face, the share of the same skin zone where the output's L* (smoothed
                   over 1.5 px) is more than BRIGHT_MARGIN above the brightest of the target's
                   skin zone within BRIGHT_REACH inter-ocular distances; mean over frames. 0 for
                   the target itself; pale crescents, a white stripe down the nose or a glare
                   patch raise it (docs/results.md)
face_switches      times that flips between consecutive target frames with a face within a
                   shot (no scene cut between them, as the tracker sees cuts): the face
                   switching between the actor's and the user's
mouth_agree        share of frames with a face in both where target and output agree on the
                   mouth being open: inner-lip gap (landmarks 62-66) / inter-ocular >= 0.06
eye_agree          the same for the eyes being closed: mean lid gap of both eyes
                   / inter-ocular < 0.045
gaze_error         how far the output's irises look from the target's: per frame with a face
                   in both, the mean over the eyes found open in both of the difference of
                   the iris positions along the eye (match/gaze.py: the darkest pixels inside
                   the lids, relative to the middle of the corners, in eye widths); mean over
                   frames. About 0.1 when the result looks ahead wherever the actor looks
pop_rate           share of frame pairs where the output's mean absolute change inside the
                   target's inner face, with the motion taken out, exceeds the target's own by
                   more than 12 grey levels: both previous frames are first carried onto the
                   current one along the target's optical flow (DIS), so that a face that
                   moves fast is not a pop, and a face that changes where it stands is
mismatch           (self-reenactment, source and target the same file, with the matcher's
                   report) selections whose source frame lies outside their cluster (with
                   regions=split, each cluster's eyes and mouth selections)
target_frames,     (only when the two differ: a partial output) the frames of each video;
output_frames      the figures cover the first ``frames`` of them
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import av
import cv2
import numpy as np

from streamreen import MediaError, media_error
from streamreen_io import open_input, upright

from ..layout import expression_measures, inter_ocular, jitter
from ..match.gaze import iris_positions
from ..track.flow import FlowField
from ..track.tracking import TrackingParams, scene_cut, shrink, thumbnail
from ..transfer.glasses import find_rims
from ..transfer.region import skin_likelihood

CUT_THRESHOLD = TrackingParams().cut_threshold

EMBED_FRAMES = 40
REPLACED = 3.0  # grey levels; re-encoding an untouched face changes it by about 1 at crf 18
MOUTH_OPEN = 0.06  # inner-lip gap over inter-ocular distance: open at or above
EYES_CLOSED = 0.045  # mean lid gap over inter-ocular distance: closed below
POP_LEVELS = 12.0  # grey levels of inner-face change beyond the target's that make a pop
SAME_PERSON = 0.6  # embedding distance below which dlib calls two faces one person
DETAIL_BAND = (1.0, 3.0)  # px: the sigmas of the difference of Gaussians (hairs, lashes, liner edges)
DETAIL_GROW = 0.1  # inter-ocular distances around the brows and eyes: brow tops, lashes, liner tails
SKIN_DETAIL_SIGMA = 4.0  # px: skin detail is the picture less its Gaussian of this width (grain, pores, fine lines)
SKIN_ZONE_GROW = 0.1  # inter-ocular distances around each feature left out of the skin zone
BRIGHT_REACH = 0.15  # inter-ocular distances: the target's skin whose brightest the output's skin is compared with
BRIGHT_MARGIN = 10.0  # L* levels (OpenCV's 0-255 scale) by which the output's skin may pass that before it counts
FEATURES = (slice(17, 22), slice(22, 27), slice(36, 42), slice(42, 48), slice(31, 36), slice(48, 60))  # brows, eyes, nostrils, lips


def _decoded(container: Any) -> Iterator[Any]:
    """The video frames of an open container up to where its data breaks off (a file cut
    short: what is before the break is kept, as the decoder node keeps it)."""
    stream = container.decode(video=0)
    while True:
        try:
            yield next(stream)
        except StopIteration:
            return
        except av.error.InvalidDataError:
            return


def frames(path: str | Path, every: int = 1, count: int | None = None) -> Iterator[np.ndarray]:
    """Every ``every``-th of the first ``count`` frames of a video as (H, W, 3) uint8 RGB,
    upright as the decoder node gives them, one at a time."""
    with av.open(str(path)) as c:
        for i, f in enumerate(_decoded(c)):
            if count is not None and i >= count:
                return
            if i % every == 0:
                yield upright(f)


def decode(path: str | Path, every: int = 1) -> list[np.ndarray]:
    """:func:`frames` as a list."""
    return list(frames(path, every))


def frames_at(path: str | Path, indices: Iterable[int]) -> dict[int, np.ndarray]:
    """The frames at ``indices`` (those the video has), upright, decoding no further than the last."""
    wanted = set(indices)
    last = max(wanted, default=-1)
    found = {}
    with av.open(str(path)) as c:
        for i, f in enumerate(_decoded(c)):
            if i > last:
                break
            if i in wanted:
                found[i] = upright(f)
    return found


def frame_count(path: str | Path) -> int:
    """How many frames a video decodes to."""
    with av.open(str(path)) as c:
        return sum(1 for _ in _decoded(c))


def frame_size(path: str | Path) -> tuple[int, int]:
    """(width, height) of a video's first frame, upright; MediaError when it cannot be read."""
    with open_input(str(path)) as c:
        try:
            for frame in c.decode(video=0):
                h, w = upright(frame).shape[:2]
                return w, h
        except av.error.FFmpegError as exc:
            raise media_error(f"{path}: cannot decode its first frame", exc) from exc
    raise MediaError(f"{path}: no video frame")


def check_videos(source: str | Path, target: str | Path, output: str | Path) -> None:
    """Before any measuring: MediaError when a video cannot be read, ValueError when the
    output is not the target's size."""
    frame_size(source)
    (tw, th), (ow, oh) = frame_size(target), frame_size(output)
    if (tw, th) != (ow, oh):
        raise ValueError(f"the output is {ow}x{oh} and the target {tw}x{th}: a reenactment keeps its target's size")


class Fitting:
    """dlib's 68-point predictor and HOG detector, loaded once (about a second each here)
    for every video one evaluation tracks; neither keeps state between frames."""

    def __init__(self) -> None:
        from ..track.backends import make_backend
        from ..track.detection import HogDetector

        self.backend = make_backend("dlib")
        self.detector = HogDetector()


def tracked(images: Iterable[np.ndarray], fitting: Fitting | None = None) -> Iterator[tuple[np.ndarray, np.ndarray | None]]:
    """(image, dlib landmarks (68, 2) or None without a face) per image, as they come: a fit
    on every frame, no flow correction, repeated pictures fitted again no bridges or
    fades (the ``tracker`` node on a file with ``correct=false repeat_tolerance=0``, its
    other properties at their defaults). No time budget for detections, as for a file: the
    figures do not depend on how busy the machine is. ``fitting``: the models (loaded here
    when not given)."""
    from ..track.tracking import FaceTracker

    fitting = fitting or Fitting()
    tracker = FaceTracker(fitting.backend, fitting.detector, TrackingParams(detect_budget=0))
    for i, im in enumerate(images):
        obs = tracker.update(cv2.cvtColor(im, cv2.COLOR_RGB2GRAY), im, i)
        yield im, (obs.landmarks if obs.found else None)


def track(images: Iterable[np.ndarray], fitting: Fitting | None = None) -> list[np.ndarray | None]:
    """:func:`tracked`'s landmarks as a list."""
    return [lm for _, lm in tracked(images, fitting)]


class Embedder:
    """dlib's face-recognition ResNet: 128-D embeddings of faces."""

    def __init__(self) -> None:
        import dlib
        import face_recognition_models as models

        self._dlib = dlib
        self._net = dlib.face_recognition_model_v1(models.face_recognition_model_location())
        self._predictor = dlib.shape_predictor(models.pose_predictor_model_location())

    def vectors(self, faces: Iterable[tuple[np.ndarray, np.ndarray | None]]) -> list[np.ndarray | None]:
        """The (128,) float64 embedding of each (image, landmarks) pair; None where there is no face."""
        vectors: list[np.ndarray | None] = []
        for im, lm in faces:
            if lm is None:
                vectors.append(None)
                continue
            x0, y0 = lm.min(0)
            x1, y1 = lm.max(0)
            shape = self._predictor(im, self._dlib.rectangle(int(x0), int(y0), int(x1), int(y1)))
            # PyAV pads rows (a 720-wide frame has 2304-byte rows); the ResNet takes only contiguous images
            vectors.append(np.array(self._net.compute_face_descriptor(np.ascontiguousarray(im), shape)))
        return vectors

    def mean(self, faces: Iterable[tuple[np.ndarray, np.ndarray | None]]) -> np.ndarray | None:
        """Mean embedding over the (image, landmarks) pairs with a face (None when there is none)."""
        return mean_vector(self.vectors(faces))


def mean_vector(vectors: list[np.ndarray | None]) -> np.ndarray | None:
    """The mean of the (128,) embeddings that are not None (None when all are)."""
    found = [v for v in vectors if v is not None]
    return np.mean(found, 0) if found else None


def swap_rate(user: np.ndarray | None, targets: list[np.ndarray | None], outputs: list[np.ndarray | None]) -> float:
    """Share of the frames with the actor's face (``targets[i]`` not None) where the output's
    (128,) embedding is nearer the user's mean ``user`` than the actor's own ``targets[i]``;
    an output without a face (None) is not swapped. NaN without a user or such a frame."""
    pairs = [(t, o) for t, o in zip(targets, outputs) if t is not None]
    if user is None or not pairs:
        return float("nan")
    return float(sum(o is not None and np.linalg.norm(o - user) < np.linalg.norm(o - t) for t, o in pairs) / len(pairs))


def source_match_rate(user: np.ndarray | None, targets: list[np.ndarray | None], outputs: list[np.ndarray | None],
                      threshold: float = SAME_PERSON) -> float:
    """Share of the frames with the actor's face where the output's (128,) embedding lies
    within ``threshold`` of the user's mean; an output without a face does not match. NaN
    without a user or such a frame."""
    found = [o for t, o in zip(targets, outputs) if t is not None]
    if user is None or not found:
        return float("nan")
    return float(sum(o is not None and np.linalg.norm(o - user) < threshold for o in found) / len(found))


def hull(points: np.ndarray, shape: tuple[int, int], grow: float = 0.0, iod: float | None = None) -> np.ndarray:
    """(H, W) bool: the convex hull of (N, 2) points, dilated by ``grow`` inter-ocular
    distances (``iod``; by default that of the points, then 68 landmarks)."""
    mask = np.zeros(shape, np.uint8)
    cv2.fillConvexPoly(mask, cv2.convexHull(np.round(points).astype(np.int32)), 1)
    if grow:
        r = max(1, int(grow * float(inter_ocular(points) if iod is None else iod)))
        x, y, w, h = cv2.boundingRect(mask)  # dilated only around the hull: the rest stays 0
        box = (slice(max(0, y - r), y + h + r), slice(max(0, x - r), x + w + r))
        mask[box] = cv2.dilate(mask[box], cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)))
    return mask > 0


def expression_correlation(target_lm, output_lm) -> float:
    both = [(t, o) for t, o in zip(target_lm, output_lm) if t is not None and o is not None]
    if len(both) < 3:
        return float("nan")
    mt = expression_measures(np.array([t for t, _ in both]))
    mo = expression_measures(np.array([o for _, o in both]))
    values = []
    for key in mt:
        if np.std(mt[key]) > 1e-9 and np.std(mo[key]) > 1e-9:
            values.append(float(np.corrcoef(mt[key], mo[key])[0, 1]))
    return float(np.mean(values)) if values else float("nan")


def mouth_open(lm: np.ndarray) -> bool:
    """Whether (68, 2) landmarks show an open mouth (inner-lip gap >= MOUTH_OPEN inter-ocular)."""
    return bool(expression_measures(lm)["mouth_open"] >= MOUTH_OPEN)


def eyes_closed(lm: np.ndarray) -> bool:
    """Whether (68, 2) landmarks show closed eyes (mean lid gap < EYES_CLOSED inter-ocular)."""
    m = expression_measures(lm)
    return bool((m["eye_open_right"] + m["eye_open_left"]) / 2 < EYES_CLOSED)


def state_agreement(target_lm, output_lm, state: Callable[[np.ndarray], bool]) -> float:
    """Share of the frames with a face in both where ``state`` of the target's landmarks
    equals that of the output's (NaN without such a frame)."""
    both = [(t, o) for t, o in zip(target_lm, output_lm) if t is not None and o is not None]
    return sum(state(t) == state(o) for t, o in both) / len(both) if both else float("nan")


def gaze_difference(target: np.ndarray, output: np.ndarray, target_lm: np.ndarray, output_lm: np.ndarray) -> float:
    """The mean over the eyes with an iris position in both (H, W, 3) uint8 RGB frames of the
    difference of the positions along the eye (eye widths); NaN where no eye has one."""
    a = iris_positions(cv2.cvtColor(target, cv2.COLOR_RGB2GRAY), target_lm)[[0, 2]]
    b = iris_positions(cv2.cvtColor(output, cv2.COLOR_RGB2GRAY), output_lm)[[0, 2]]
    both = ~(np.isnan(a) | np.isnan(b))
    return float(np.abs(a - b)[both].mean()) if both.any() else float("nan")


def pop_rate(target_changes: list[float], output_changes: list[float], levels: float = POP_LEVELS) -> float:
    """Share of frame pairs whose output change exceeds the target's by more than ``levels``."""
    pairs = [(t, o) for t, o in zip(target_changes, output_changes) if not (math.isnan(t) or math.isnan(o))]
    return sum(o - t > levels for t, o in pairs) / len(pairs) if pairs else float("nan")


def track_jitter(lms) -> float:
    track_ = np.array([lm if lm is not None else np.full((68, 2), np.nan) for lm in lms])
    return jitter(track_) if len(track_) >= 3 else float("nan")


def inner_mask(lm: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) bool: the inner face (brows to chin, not the jaw line) of (68, 2) landmarks."""
    return hull(lm[17:68], shape)


def detail_zone(lm: np.ndarray, shape: tuple[int, int], grow: float = DETAIL_GROW) -> np.ndarray:
    """(H, W) bool: the brows and eyes of (68, 2) landmarks (the hull of 17-26 and 36-47),
    grown ``grow`` inter-ocular distances."""
    return hull(np.concatenate([lm[17:27], lm[36:48]]), shape, grow=grow, iod=float(inter_ocular(lm)))


def skin_zone(lm: np.ndarray, shape: tuple[int, int], grow: float = SKIN_ZONE_GROW) -> np.ndarray:
    """(H, W) bool: the inner face of (68, 2) landmarks (:func:`inner_mask`) less the brows,
    eyes, nostrils and lips, each hull grown ``grow`` inter-ocular distances."""
    iod = float(inter_ocular(lm))
    zone = inner_mask(lm, shape)
    for part in FEATURES:
        zone &= ~hull(lm[part], shape, grow=grow, iod=iod)
    return zone


def skin_detail(target: np.ndarray, output: np.ndarray, lm: np.ndarray) -> float:
    """The root-mean-square fine detail (grey less its Gaussian of SKIN_DETAIL_SIGMA px) of the
    (H, W, 3) uint8 RGB ``output`` over the ``target``'s, in the :func:`skin_zone` of the
    target's (68, 2) landmarks ``lm``; NaN where the zone is empty or the target has none."""
    zone = skin_zone(lm, target.shape[:2])
    if not zone.any():
        return float("nan")
    x, y, w, h = cv2.boundingRect(zone.astype(np.uint8))
    pad = int(3 * SKIN_DETAIL_SIGMA) + 1  # the Gaussian's reach: the box's edge does not show
    y0, x0 = max(0, y - pad), max(0, x - pad)
    box = (slice(y0, y + h + pad), slice(x0, x + w + pad))
    energy = []
    for picture in (target, output):
        grey = cv2.cvtColor(np.ascontiguousarray(picture[box]), cv2.COLOR_RGB2GRAY).astype(np.float32)
        fine = (grey - cv2.GaussianBlur(grey, (0, 0), SKIN_DETAIL_SIGMA))[zone[box]]
        energy.append(float(np.mean(fine * fine)))
    return math.sqrt(energy[1] / energy[0]) if energy[0] > 1e-9 else float("nan")


def bright_skin(target: np.ndarray, output: np.ndarray, lm: np.ndarray) -> float:
    """The share of the :func:`skin_zone` of the target's (68, 2) landmarks ``lm`` where the
    (H, W, 3) uint8 RGB ``output`` is brighter, by more than BRIGHT_MARGIN in L*, than the
    brightest of the ``target``'s skin zone within BRIGHT_REACH inter-ocular distances (both
    smoothed over 1.5 px, so that grain does not count); NaN where the zone is empty."""
    zone = skin_zone(lm, target.shape[:2])
    if not zone.any():
        return float("nan")
    reach = max(1, int(round(BRIGHT_REACH * float(inter_ocular(lm)))))
    x, y, w, h = cv2.boundingRect(zone.astype(np.uint8))
    box = (slice(max(0, y - reach), y + h + reach), slice(max(0, x - reach), x + w + reach))
    inside = zone[box]
    t_light, o_light = (cv2.GaussianBlur(cv2.cvtColor(np.ascontiguousarray(p[box]), cv2.COLOR_RGB2LAB)[..., 0].astype(np.float32),
                                         (0, 0), 1.5) for p in (target, output))
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))
    brightest = cv2.dilate(np.where(inside, t_light, 0).astype(np.float32), disk)
    return float(np.mean((o_light - brightest)[inside] > BRIGHT_MARGIN))


def band_pass(gray: np.ndarray, sigmas: tuple[float, float] = DETAIL_BAND) -> np.ndarray:
    """(H, W) float32 difference of Gaussians of an (H, W) grey image: its fine detail."""
    gray = gray.astype(np.float32)
    return cv2.GaussianBlur(gray, (0, 0), sigmas[0]) - cv2.GaussianBlur(gray, (0, 0), sigmas[1])


def detail_correlation(target: np.ndarray, output: np.ndarray, mask: np.ndarray) -> float:
    """Pearson correlation of the band-pass detail of two (H, W) grey images where (H, W)
    bool ``mask`` is set; NaN when either has no detail there."""
    a, b = band_pass(target)[mask], band_pass(output)[mask]
    a, b = a - a.mean(), b - b.mean()
    norm = float(np.sqrt(np.dot(a, a) * np.dot(b, b))) if a.size else 0.0
    return float(np.dot(a, b)) / norm if norm > 1e-6 else float("nan")


def show_through(target: np.ndarray, output: np.ndarray, lm: np.ndarray, rims: np.ndarray | None = None) -> float:
    """:func:`detail_correlation` of two (H, W, 3) uint8 RGB frames in the :func:`detail_zone`
    of the target's (68, 2) landmarks, less ``rims`` ((H, W) bool, the target's glasses
    rims, grown 2 px) where given, computed on the zone's box only."""
    mask = detail_zone(lm, target.shape[:2])
    if rims is not None:
        mask &= cv2.dilate(rims.astype(np.uint8), np.ones((5, 5), np.uint8)) == 0
    x, y, w, h = cv2.boundingRect(mask.astype(np.uint8))
    pad = int(3 * DETAIL_BAND[1]) + 1  # the wider Gaussian's reach: the box's edge does not show
    box = (slice(max(0, y - pad), y + h + pad), slice(max(0, x - pad), x + w + pad))
    gray = [cv2.cvtColor(np.ascontiguousarray(im[box]), cv2.COLOR_RGB2GRAY) for im in (target, output)]
    return detail_correlation(gray[0], gray[1], mask[box])


def target_rims(image: np.ndarray, lm: np.ndarray, before: float | None) -> tuple[np.ndarray | None, float]:
    """The glasses rims of one target frame (H, W, 3) uint8 RGB with (68, 2) landmarks, as
    the warper's ``glasses=auto`` finds them: ((H, W) bool, or None where the running rim
    evidence, ``before`` on the frames before, stays under the threshold; the evidence).
    Found on the face's box only."""
    x0, y0 = np.maximum(np.floor(lm.min(0) - 0.5 * inter_ocular(lm)), 0).astype(int)
    x1, y1 = np.ceil(lm.max(0) + 2).astype(int)
    crop = np.ascontiguousarray(image[y0:y1, x0:x1])
    points = (lm - np.array([x0, y0], np.float32)).astype(np.float32)
    evidence, found = find_rims(cv2.cvtColor(crop, cv2.COLOR_RGB2GRAY), skin_likelihood(crop, points), points, before)
    if found is None:
        return None, evidence
    rims = np.zeros(image.shape[:2], bool)
    rims[y0:y1, x0:x1][: crop.shape[0], : crop.shape[1]] = found
    return rims, evidence


def change(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    """Mean absolute difference of two (H, W, 3) uint8 frames where (H, W) ``mask`` is set."""
    count = int(mask.sum())
    return int(cv2.absdiff(a, b)[mask].sum(dtype=np.int64)) / (3 * count) if count else float("nan")


def moved_changes(before: tuple[np.ndarray, np.ndarray], now: tuple[np.ndarray, np.ndarray], mask: np.ndarray,
                  margin: int = 16, slack: int = 1, field: FlowField | None = None) -> tuple[float, float]:
    """The :func:`change` of the target and of the output from the frames ``before`` to the
    frames ``now`` ((target, output), (H, W, 3) uint8 each) where (H, W) ``mask`` is set,
    after both previous frames are carried onto the current one along the target's dense
    optical flow (``field``, DIS medium at full size when not given, over the mask's box
    grown by ``margin`` px): what is left is change that no motion of the actor's explains."""
    ys, xs = np.nonzero(mask)
    if not len(ys):
        return float("nan"), float("nan")
    h, w = mask.shape
    y0, y1, x0, x1 = max(ys.min() - margin, 0), min(ys.max() + margin + 1, h), max(xs.min() - margin, 0), min(xs.max() + margin + 1, w)
    box = (slice(y0, y1), slice(x0, x1))
    grey = lambda im: cv2.cvtColor(np.ascontiguousarray(im[box]), cv2.COLOR_RGB2GRAY)  # noqa: E731
    field = field or FlowField("medium", size=0)
    flow, _ = field.compute(grey(now[0]), grey(before[0]), (0, 0, x1 - x0, y1 - y0))
    gx, gy = np.meshgrid(np.arange(x1 - x0, dtype=np.float32), np.arange(y1 - y0, dtype=np.float32))
    carried = [cv2.remap(np.ascontiguousarray(im[box]), gx + flow[..., 0], gy + flow[..., 1], cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE) for im in before]
    inside = mask[box]
    return tuple(_nearest_change(c, im[box], inside, slack) for c, im in zip(carried, now))


def _nearest_change(before: np.ndarray, now: np.ndarray, mask: np.ndarray, slack: int) -> float:
    """Mean over (h, w) ``mask`` of each pixel's smallest absolute difference (the mean of its
    three channels) between ``now`` (h, w, 3) uint8 and ``before`` shifted by up to ``slack``
    px each way."""
    if not mask.any():
        return float("nan")
    pad = cv2.copyMakeBorder(before, slack, slack, slack, slack, cv2.BORDER_REPLICATE).astype(np.int16)
    h, w = mask.shape
    now16 = now.astype(np.int16)
    best = None
    for dy in range(2 * slack + 1):
        for dx in range(2 * slack + 1):
            d = np.abs(pad[dy:dy + h, dx:dx + w] - now16).sum(-1)
            best = d if best is None else np.minimum(best, d)
    return float(best[mask].mean()) / 3


def outside_error(target: np.ndarray, output: np.ndarray, target_lm: np.ndarray | None) -> float:
    """Mean squared error of two (H, W, 3) uint8 frames outside the target's dilated face hull
    (summed in integers: the whole frame, less the smaller inside)."""
    squares = np.square(cv2.absdiff(target, output), dtype=np.uint16)
    total, count = int(squares.sum(dtype=np.int64)), squares.shape[0] * squares.shape[1]
    if target_lm is not None:
        inside = hull(target_lm, target.shape[:2], grow=0.3)
        total -= int(squares[inside].sum(dtype=np.int64))
        count -= int(inside.sum())
    return total / (3 * count) if count else float("nan")


def psnr(mse: float) -> float:
    return float("inf") if mse == 0 else float(10 * np.log10(255.0**2 / mse))


def outside_psnr(target, output, target_lm) -> float:
    return psnr(float(np.mean([outside_error(t, o, lm) for t, o, lm in zip(target, output, target_lm)])))


def _mean(values: list[float]) -> float:
    """The mean of the values that are not NaN (NaN when none is)."""
    values = [v for v in values if not math.isnan(v)]
    return float(np.mean(values)) if values else float("nan")


def _ratio(a: float, b: float) -> float:
    """a / b; NaN where b is 0 (a still target has no jitter or flicker to compare with)."""
    return a / b if b else float("nan")


def read_report(path: str | Path) -> list[dict[str, int]]:
    """The clusters of a matcher's JSON report: dicts with int ``start``, ``end`` and
    ``source_frame``. Raises ValueError naming the file when it is not such a report."""
    try:
        clusters = json.loads(Path(path).read_text())["clusters"]
        for c in clusters:
            if not all(isinstance(c[k], int) for k in ("start", "end", "source_frame")):
                raise TypeError
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not a matcher report (JSON with clusters of start, end, source_frame)") from exc
    return clusters


def report_problem(path: str | Path, source: str | Path, target: str | Path) -> str | None:
    """Why the matcher report at ``path`` cannot be of this source and target, or None: it
    names another existing file as either (reports name them from the run's parameters), or
    its clusters reach past the target's last frame."""
    parameters = json.loads(Path(path).read_text()).get("parameters") or {}
    for name, given in (("source", source), ("target", target)):
        made = parameters.get(name)
        if isinstance(made, str) and made and os.path.exists(made) and not os.path.samefile(made, given):
            return f"{path} was made with the {name} {made}, not {given}"
    frames = stated_frames(target)
    last = max((c["end"] for c in read_report(path)), default=-1)
    if frames and last >= frames:
        return f"{path} has clusters up to frame {last}, and the target only {frames} frames"
    return None


def mismatch_rate(report: dict[str, Any]) -> float:
    """Share of the selections outside their cluster; a cluster with its own mouth
    selection (``matcher regions=split``) counts both."""
    selections = [(c, s["source_frame"]) for c in report.get("clusters", []) for s in (c, c.get("mouth")) if s is not None]
    if not selections:
        return float("nan")
    return sum(not c["start"] <= frame <= c["end"] for c, frame in selections) / len(selections)


def face_switches(touched: list[tuple[bool, int]]) -> int:
    """How often ``touched``, (reenacted, shot) per consecutive target frame with a face,
    flips between two frames of the same shot."""
    return sum(a[0] != b[0] and a[1] == b[1] for a, b in zip(touched, touched[1:]))


def stated_frames(path: str | Path) -> int | None:
    """The frame count a video's header states (None when it states none)."""
    with av.open(str(path)) as c:
        return (c.streams.video[0].frames or None) if c.streams.video else None


def evaluate(source: str | Path, target: str | Path, output: str | Path, report: str | Path | None = None,
             progress: Callable[[int, int | None], None] | None = None, embed: int = EMBED_FRAMES) -> dict[str, Any]:
    """Every figure of the module doc as a dict (NaN where it cannot be measured), with
    ``frames`` measured, and ``target_frames`` and ``output_frames`` when the two videos
    differ in length (only the frames both have are measured).

    ``progress(done, total)`` is called after each measured frame pair (``total`` from the
    headers, None when they do not say). ``embed``: how many frames of each video the
    identity figures embed, evenly spaced (dlib's ResNet takes about 0.15 s a frame)."""
    check_videos(source, target, output)
    # frame by frame, so that a long video is never held whole
    t_lm, o_lm, t_changes, o_changes, errors = [], [], [], [], []
    t_moved, o_moved = [], []  # the changes with the actor's motion taken out
    field = FlowField("medium", size=0)
    replaced: list[tuple[bool, int]] = []  # per target frame with a face: touched, shot
    detail: list[float] = []  # per target frame with a face: show-through
    skin: list[float] = []  # per target frame with a face: the output's skin detail over the target's
    bright: list[float] = []  # per target frame with a face: the share of its skin brighter than the actor's light gives
    gaze: list[float] = []  # per frame with a face in both: the irises' difference along the eyes
    shot, thumb = 0, None
    before = None
    rim_track: tuple[int, float | None] = (-1, None)  # (shot, its running rim evidence)
    stated = [stated_frames(target), stated_frames(output)]
    total = min(stated) if all(stated) else None
    # the frames to embed, kept on the way when the headers tell how many there will be
    guess = max(1, total // embed) if total else None
    kept: list[tuple[np.ndarray, np.ndarray]] = []
    fitting = Fitting()
    for (t_im, tl), (o_im, ol) in zip(tracked(frames(target), fitting), tracked(frames(output), fitting)):
        if guess and len(t_lm) % guess == 0 and len(kept) <= 2 * embed:
            kept.append((t_im, o_im))
        if before is not None and tl is not None:
            inner = inner_mask(tl, t_im.shape[:2])
            t_changes.append(change(before[0], t_im, inner))
            o_changes.append(change(before[1], o_im, inner))
            moved = moved_changes(before, (t_im, o_im), inner, field=field)
            t_moved.append(moved[0])
            o_moved.append(moved[1])
        gray_thumb = thumbnail(shrink(cv2.cvtColor(t_im, cv2.COLOR_RGB2GRAY)))
        shot += scene_cut(thumb, gray_thumb, CUT_THRESHOLD)
        thumb = gray_thumb
        if tl is not None:
            replaced.append((change(t_im, o_im, inner_mask(tl, t_im.shape[:2])) > REPLACED, shot))
            rims, evidence = target_rims(t_im, tl, rim_track[1] if rim_track[0] == shot else None)
            rim_track = (shot, evidence)
            detail.append(show_through(t_im, o_im, tl, rims))
            skin.append(skin_detail(t_im, o_im, tl))
            bright.append(bright_skin(t_im, o_im, tl))
            if ol is not None:
                gaze.append(gaze_difference(t_im, o_im, tl, ol))
        errors.append(outside_error(t_im, o_im, tl))
        t_lm.append(tl)
        o_lm.append(ol)
        before = t_im, o_im
        if progress is not None:
            progress(len(t_lm), total)
    n = len(t_lm)
    embedder = Embedder()
    step = max(1, n // embed)
    if step == guess and len(kept) == len(t_lm[::step]):
        t_embed, o_embed = (im for im, _ in kept), (im for _, im in kept)
    else:  # the headers were wrong or silent: read the videos again for those frames
        t_embed, o_embed = frames(target, step, n), frames(output, step, n)
    t_vectors = embedder.vectors(zip(t_embed, t_lm[::step]))
    o_vectors = embedder.vectors(zip(o_embed, o_lm[::step]))
    et, eo = mean_vector(t_vectors), mean_vector(o_vectors)
    s_frames = list(frames(source, max(1, frame_count(source) // embed)))
    es = embedder.mean(list(zip(s_frames, track(s_frames, fitting)))[:: max(1, len(s_frames) // embed)])
    identity = float("nan")
    if es is not None and et is not None and eo is not None and np.linalg.norm(et - es) > 1e-9:
        identity = 1 - float(np.linalg.norm(eo - es) / np.linalg.norm(et - es))
    with_face = [i for i, lm in enumerate(t_lm) if lm is not None]
    figures: dict[str, Any] = {
        "identity_transfer": identity,
        "expr_corr": expression_correlation(t_lm, o_lm),
        "jitter_ratio": _ratio(track_jitter(o_lm), track_jitter(t_lm)),
        "flicker_ratio": _ratio(_mean(o_changes), _mean(t_changes)),
        "outside_psnr": psnr(_mean(errors)),
        "face_rate": (sum(o_lm[i] is not None for i in with_face) / len(with_face)) if with_face else float("nan"),
        "swap_rate": swap_rate(es, t_vectors, o_vectors),
        "source_match_rate": source_match_rate(es, t_vectors, o_vectors),
        "touched_rate": (sum(r for r, _ in replaced) / len(replaced)) if replaced else float("nan"),
        "show_through": _mean(detail),
        "skin_detail": _mean(skin),
        "bright_skin": _mean(bright),
        "face_switches": face_switches(replaced),
        "mouth_agree": state_agreement(t_lm, o_lm, mouth_open),
        "eye_agree": state_agreement(t_lm, o_lm, eyes_closed),
        "gaze_error": _mean(gaze),
        "pop_rate": pop_rate(t_moved, o_moved),
        "frames": n,
    }
    lengths = stated if all(stated) and stated[0] == stated[1] == n else [frame_count(target), frame_count(output)]
    if lengths[0] != lengths[1]:
        figures["target_frames"], figures["output_frames"] = lengths
    if report and Path(source).resolve() == Path(target).resolve():  # only self-reenactment has a right answer
        figures["mismatch"] = mismatch_rate({"clusters": read_report(report)})
    return figures
