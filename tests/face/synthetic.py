"""Synthetic face clips with a known answer, made from scikit-image's astronaut portrait."""

from __future__ import annotations

from fractions import Fraction

import cv2
import numpy as np
import skimage.data

from conftest import write_video  # noqa: F401 (the tests' one MP4 writer, used by the face tests from here)
from streamreen import Frame


def portrait() -> np.ndarray:
    """(512, 512, 3) uint8 RGB: a real face (about 90 px wide, eyes 43 px apart)."""
    return skimage.data.astronaut()


def affine(t: int, *, dx: float = 1.5, dy: float = 0.7, angle: float = 0.4, scale: float = 0.004) -> np.ndarray:
    """The (2, 3) affine transform of frame t: a slow drift, turn and zoom about the face."""
    m = cv2.getRotationMatrix2D((222.0, 128.0), angle * t, 1.0 + scale * t)
    m[:, 2] += (dx * t, dy * t)
    return m


def moving_clip(n: int = 20, image: np.ndarray | None = None, **motion: float) -> tuple[list[Frame], list[np.ndarray]]:
    """Frames of the portrait moved by :func:`affine`, and the transforms."""
    image = portrait() if image is None else image
    h, w = image.shape[:2]
    frames, transforms = [], []
    for t in range(n):
        m = affine(t, **motion)
        frames.append(Frame(cv2.warpAffine(image, m, (w, h), borderMode=cv2.BORDER_REFLECT), t, t, Fraction(1, 30)))
        transforms.append(m)
    return frames, transforms


def apply(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N, 2) points through a (2, 3) affine transform."""
    return points @ m[:, :2].T + m[:, 2]


def frames_of(images: list[np.ndarray]) -> list[Frame]:
    """Frames at 30 fps from images."""
    return [Frame(im, i, i, Fraction(1, 30)) for i, im in enumerate(images)]


_LANDMARKS: np.ndarray | None = None


def portrait_landmarks() -> np.ndarray:
    """(68, 2) float32 dlib landmarks of :func:`portrait` (computed once)."""
    global _LANDMARKS
    if _LANDMARKS is None:
        from streamreen_face.track.backends import make_backend
        from streamreen_face.track.detection import HogDetector

        image = portrait()
        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
        box = HogDetector().detect(gray)[0].box
        _LANDMARKS = make_backend("dlib").fit(gray, image, box)
    return _LANDMARKS


def portrait_seam(margin: int = 30) -> tuple[np.ndarray, tuple[int, int, int, int], np.ndarray]:
    """:func:`portrait`, the box (x0, y0, x1, y1) around its paper seam grown by ``margin``
    px, and that seam (y1 - y0, x1 - x0) uint8 cut to the box."""
    from streamreen_face.transfer.masks import seam_mask

    image = portrait()
    seam = seam_mask(portrait_landmarks(), image.shape[:2])
    ys, xs = np.nonzero(seam)
    x0, y0, x1, y1 = xs.min() - margin, ys.min() - margin, xs.max() + margin, ys.max() + margin
    return image, (x0, y0, x1, y1), seam[y0:y1, x0:x1]


def expression_images(noise_frames: bool = False):
    """Four synthetic "expressions" of the portrait: the mouth and eye regions painted with a
    different texture each (horizontal stripes; vertical stripes with the eyes painted over;
    a fixed random dot pattern; dark, eyes painted over). Without ``noise_frames``: one image per expression (a list); with it, a dict of
    16 images per expression, each shifted by up to 0.15 px."""
    base = portrait()
    pts = portrait_landmarks()
    ys, xs = np.mgrid[0 : base.shape[0], 0 : base.shape[1]]
    dots = np.random.default_rng(4).integers(0, 2, ys.shape) * 170 + 40
    textures = [((ys // 3) % 2) * 160 + 40, ((xs // 3) % 2) * 160 + 40, dots, np.full(ys.shape, 35)]
    variants = []
    for label, texture in enumerate(textures):
        im = base.copy()
        mask = np.zeros(base.shape[:2], np.uint8)
        cv2.fillConvexPoly(mask, cv2.convexHull(pts[48:60].astype(np.int32)), 1)
        if label in (1, 3):
            for eye in (pts[36:42], pts[42:48]):
                cv2.fillConvexPoly(mask, cv2.convexHull(eye.astype(np.int32)), 1)
        im[mask > 0] = np.repeat(texture[mask > 0, None], 3, axis=1).astype(np.uint8)
        variants.append(im)
    if not noise_frames:
        return variants
    rng = np.random.default_rng(11)

    def jittered(image: np.ndarray) -> np.ndarray:
        m = np.float32([[1, 0, rng.uniform(-0.15, 0.15)], [0, 1, rng.uniform(-0.15, 0.15)]])
        return cv2.warpAffine(image, m, (image.shape[1], image.shape[0]), borderMode=cv2.BORDER_REFLECT)

    return {label: [jittered(v) for _ in range(16)] for label, v in enumerate(variants)}
