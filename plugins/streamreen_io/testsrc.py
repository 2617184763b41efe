"""The ``testsrc`` node: synthetic frames."""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from streamreen import Caps, Frame, Node, prop


@dataclass
class TestSrcProps:
    width: int = prop(320, min=2, max=8192, doc="frame width in pixels")
    height: int = prop(240, min=2, max=8192, doc="frame height in pixels")
    rate: Fraction = prop(Fraction(30), min=1, max=1000, doc="frames per second")
    count: int = prop(300, min=0, doc="number of frames (0: endless)")
    pattern: str = prop("gradient", choices=("gradient", "noise", "black"), doc="what the frames show")
    live: bool = prop(False, doc="emit at the frame rate with capture times, as a camera would")


def pattern_frame(pattern: str, index: int, width: int, height: int, rng: np.random.Generator) -> np.ndarray:
    """An (height, width, 3) uint8 RGB test image for frame ``index``."""
    if pattern == "black":
        return np.zeros((height, width, 3), np.uint8)
    if pattern == "noise":
        return rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    x = (np.arange(width, dtype=np.int32) * 255 // max(width - 1, 1) + index * 4) % 256
    y = np.arange(height, dtype=np.int32) * 255 // max(height - 1, 1)
    image = np.empty((height, width, 3), np.uint8)
    image[..., 0] = x[None, :]
    image[..., 1] = y[:, None]
    image[..., 2] = 128
    side = max(2, min(width, height) // 6)
    cx = (index * 3) % max(width - side, 1)
    image[height // 2 - side // 2 : height // 2 + side // 2, cx : cx + side] = 255
    return image


class TestSrc(Node):
    """Generate synthetic frames: a moving gradient with a white square, noise, or black."""

    type_name = "testsrc"
    inputs: dict[str, Caps] = {}
    Props = TestSrcProps

    def configure(self, caps: dict[str, Caps]) -> Caps:
        p = self.props
        return Caps(width=p.width, height=p.height, rate=p.rate, extra={"frames": p.count or None, "live": p.live})

    def generate(self) -> Iterator[Frame]:
        p = self.props
        tb = 1 / p.rate
        rng = np.random.default_rng(0)
        start = time.monotonic()
        for i in range(p.count) if p.count else itertools.count():
            capture = None
            if p.live:
                due = start + float(i * tb)
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                capture = time.monotonic()
            yield Frame(pattern_frame(p.pattern, i, p.width, p.height, rng), i, i, tb, capture)
