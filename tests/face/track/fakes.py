"""A scripted world for the tracker's logic: faces placed by the test, a detector that finds
the detectable ones, a landmark backend that fits a face its box overlaps (and, on no face,
points that follow the box, so that two boxes disagree), and an embedder of identities.
Nothing here runs a model, so the tests that use it are fast."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from streamreen_face.layout import box_of, iou
from streamreen_face.track.detection import Detection


def face_shape(x: float = 100.0, y: float = 100.0, scale: float = 1.0) -> np.ndarray:
    """(68, 2) float32 points on a 10 x 7 grid 72 x 48 px at scale 1, top left at (x, y),
    the eyes small rings exactly 40 px apart."""
    grid = np.stack(np.meshgrid(np.arange(10) * 8.0, np.arange(7) * 8.0), -1).reshape(-1, 2)[:68]
    shape = grid.astype(np.float64)
    ring = np.array([[4, 0], [2, 3], [-2, 3], [-4, 0], [-2, -3], [2, -3]], np.float64)  # centred exactly
    shape[36:42] = ring + (20, 10)
    shape[42:48] = ring + (60, 10)
    return (shape * scale + (x, y)).astype(np.float32)


@dataclass
class Face:
    """A face in the world: its true landmarks, the detector's score for it, whether the
    detector sees it, ``wobble`` (how much a fit follows its box: 0 fits exactly, whatever
    the box), its identity vector and the box the detector reports (default: the landmarks'
    box grown by 10 %)."""

    landmarks: np.ndarray
    score: float = 1.0
    detectable: bool = True
    wobble: float = 0.0
    identity: np.ndarray = field(default_factory=lambda: np.zeros(4, np.float32))
    box: np.ndarray | None = None

    def detector_box(self) -> np.ndarray:
        if self.box is not None:
            return np.asarray(self.box, np.float32)
        lb = box_of(self.landmarks)
        grow = (lb[2:] - lb[:2]) * 0.1
        return np.concatenate([lb[:2] - grow, lb[2:] + grow]).astype(np.float32)


@dataclass
class World:
    """What the fakes see: the faces of the current frame, and what was asked of them."""

    faces: list[Face] = field(default_factory=list)
    fits: list[np.ndarray] = field(default_factory=list)  # the boxes the backend was given
    detections: int = 0
    embedded: list[np.ndarray] = field(default_factory=list)

    def face_at(self, box: np.ndarray) -> Face | None:
        best = max(self.faces, key=lambda f: iou(f.detector_box(), box), default=None)
        return best if best is not None and iou(best.detector_box(), box) > 0.3 else None


def check_gray(gray: object) -> None:
    """What the tracker must hand the detector and the backend: the frame's (H, W) uint8 gray."""
    assert isinstance(gray, np.ndarray) and gray.ndim == 2 and gray.dtype == np.uint8, f"gray (H, W) uint8, found {gray!r}"


def check_rgb(rgb: object) -> None:
    """What the tracker must hand the backend and the embedder: the frame's (H, W, 3) uint8 rgb."""
    assert isinstance(rgb, np.ndarray) and rgb.ndim == 3 and rgb.dtype == np.uint8, f"rgb (H, W, 3) uint8, found {rgb!r}"


class Backend:
    """Fits the face the box overlaps, moved by ``wobble`` times the box centre's offset from
    the face's; elsewhere the unit grid stretched over the box."""

    def __init__(self, world: World) -> None:
        self.world = world

    def fit(self, gray: np.ndarray, rgb: np.ndarray, box: np.ndarray) -> np.ndarray:
        check_gray(gray)
        check_rgb(rgb)
        box = np.asarray(box, np.float32).copy()
        self.world.fits.append(box)
        face = self.world.face_at(box)
        if face is None:
            unit = (face_shape(0, 0) / np.array([72.0, 48.0])).astype(np.float32)
            return (box[:2] + unit * (box[2:] - box[:2])).astype(np.float32)
        fb = face.detector_box()
        offset = ((box[:2] + box[2:]) - (fb[:2] + fb[2:])) / 2
        return (face.landmarks + face.wobble * offset).astype(np.float32)


class Detector:
    """Finds the detectable faces of the world, best score first."""

    def __init__(self, world: World) -> None:
        self.world = world

    def detect(self, gray: np.ndarray) -> list[Detection]:
        check_gray(gray)
        self.world.detections += 1
        found = [Detection(f.detector_box(), f.score) for f in self.world.faces if f.detectable]
        return sorted(found, key=lambda d: -d.score)


class Embedder:
    """The identity vector of the face a box overlaps (ones for no face)."""

    def __init__(self, world: World) -> None:
        self.world = world

    def embed(self, rgb: np.ndarray, box: np.ndarray) -> np.ndarray:
        check_rgb(rgb)
        self.world.embedded.append(np.asarray(box, np.float32))
        face = self.world.face_at(np.asarray(box, np.float32))
        return np.ones(4, np.float32) * 9 if face is None else face.identity


def frame(level: int = 100, size: tuple[int, int] = (240, 320)) -> tuple[np.ndarray, np.ndarray]:
    """(gray, rgb) of a flat picture at grey ``level``: a different level is another scene."""
    gray = np.full(size, level, np.uint8)
    return gray, np.dstack([gray] * 3)
