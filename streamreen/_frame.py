"""The value that flows between nodes, and the in-band end-of-stream marker."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np

CHANNEL_ORDER = "rgb24"
"""Every image in a :class:`Frame` is (H, W, 3) uint8 in R, G, B order."""


@dataclass(slots=True)
class Frame:
    """One video frame and what nodes have learned about it.

    Attributes
    ----------
    image : (H, W, 3) uint8 array, RGB order (:data:`CHANNEL_ORDER`).
    index : 0-based position of the frame in its source stream.
    pts : presentation timestamp in units of ``time_base``.
    time_base : seconds per pts unit.
    capture_time : ``time.monotonic()`` when a live source captured the frame, else None.
    meta : metadata that nodes add (landmarks, cluster ids, ...). Values are plain Python
        values or numpy arrays.

    Treat frames as immutable: a node that changes a frame emits ``frame.replace(...)``.
    """

    image: np.ndarray
    index: int
    pts: int
    time_base: Fraction = Fraction(1, 30)
    capture_time: float | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    born: float = 0.0
    """``time.monotonic()`` when a source emitted the frame; used for end-to-end latency."""

    @property
    def time(self) -> float:
        """Presentation time in seconds."""
        return float(self.pts * self.time_base)

    def replace(self, **changes: Any) -> Frame:
        """A copy with some fields changed; ``meta`` is copied shallowly unless given."""
        if "meta" not in changes:
            changes["meta"] = dict(self.meta)
        return dataclasses.replace(self, **changes)


class _EndOfStream:
    """The in-band end-of-stream marker; there is exactly one, :data:`EOS`."""

    _instance: _EndOfStream | None = None

    def __new__(cls) -> _EndOfStream:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "EOS"


EOS = _EndOfStream()
