"""The ``sidebyside`` node: joins several streams by timestamp into one wide image."""

from __future__ import annotations

from collections import deque

import cv2
import numpy as np

from streamreen import Caps, Frame, Node


class SideBySide(Node):
    """Join frames with the same timestamp from every input into one image, left to right.

    Inputs are request pads ``sink_0``, ``sink_1``, ... in that order. Each is scaled to the
    height of ``sink_0``, keeping its aspect ratio. Output timing and metadata come from
    ``sink_0``. A frame with no partner on every other input (a branch dropped it) is skipped.
    """

    type_name = "sidebyside"
    inputs = {"sink_%u": Caps()}

    def configure(self, caps: dict[str, Caps]) -> Caps:
        if len(caps) < 2:
            raise ValueError(f"needs at least two inputs, found {len(caps)}")
        self._pads = sorted(caps, key=lambda p: int(p.rsplit("_", 1)[1]))
        first = caps[self._pads[0]]
        width = None
        if first.height and all(c.width and c.height for c in caps.values()):
            width = sum(round(c.width * first.height / c.height) for c in caps.values())
        return first.replace(width=width)

    def start(self) -> None:
        self._held: dict[str, deque[Frame]] = {pad: deque() for pad in self._pads}
        self.skipped = 0

    def process(self, frame: Frame, pad: str) -> list[Frame]:
        self._held[pad].append(frame)
        out = []
        while all(self._held.values()):
            heads = [self._held[p][0] for p in self._pads]
            latest = max(f.time for f in heads)
            tolerance = 0.5 * float(heads[0].time_base * max(1, self._step(heads[0])))
            if all(latest - f.time <= tolerance for f in heads):
                out.append(self._join([self._held[p].popleft() for p in self._pads]))
                continue
            for p in self._pads:
                if latest - self._held[p][0].time > tolerance:
                    self._held[p].popleft()
                    self.skipped += 1
        return out

    def _step(self, frame: Frame) -> int:
        rate = self.in_caps[self._pads[0]].rate
        return round(1 / (rate * frame.time_base)) if rate else 1

    def _join(self, frames: list[Frame]) -> Frame:
        height = frames[0].image.shape[0]
        parts = []
        for f in frames:
            h, w = f.image.shape[:2]
            if h != height:
                parts.append(cv2.resize(f.image, (max(1, round(w * height / h)), height), interpolation=cv2.INTER_AREA))
            else:
                parts.append(f.image)
        return frames[0].replace(image=np.hstack(parts))

    def flush(self) -> None:
        leftover = sum(len(q) for q in self._held.values())
        if self.skipped or leftover:
            self.post("info", f"{self.skipped + leftover} frames had no partner on every input and were skipped")
        return None
