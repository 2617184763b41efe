"""Synthetic face clips with a known answer, made from scikit-image's astronaut portrait."""

from __future__ import annotations

from fractions import Fraction

import cv2
import numpy as np
import skimage.data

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
