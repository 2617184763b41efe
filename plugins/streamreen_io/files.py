"""File sinks: ``imagesink`` (an image sequence), ``metasink`` (JSON lines), ``nullsink``."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from streamreen import Caps, Frame, Node, check_output_folder, part_path, prop, stale_parts, write_atomic


@dataclass
class ImageSinkProps:
    location: str = prop("frame_%05d.png", doc="file name pattern with a printf field for the frame index (.png, .jpg)", file="write")
    quality: int = prop(95, min=1, max=100, doc="JPEG quality")


class ImageSink(Node):
    """Write every frame as a PNG or JPEG file named by its index."""

    type_name = "imagesink"
    outputs: dict[str, Caps] = {}
    Props = ImageSinkProps
    drop_late = False

    def check(self) -> None:
        location = self.props.location
        try:
            sample = location % 0
        except (TypeError, ValueError):
            raise ValueError(f"location needs one printf field for the frame index such as %05d, found {location!r}") from None
        if Path(sample).suffix.lower() not in (".png", ".jpg", ".jpeg"):
            raise ValueError(f"location must end in .png or .jpg, found {Path(sample).suffix.lower() or 'no extension'!r}")
        check_output_folder(sample)

    def configure(self, caps: dict[str, Caps]) -> None:
        self._suffix = Path(self.props.location % 0).suffix.lower()
        return None

    def start(self) -> None:
        self.written = 0

    def process(self, frame: Frame, pad: str) -> None:
        params = [cv2.IMWRITE_JPEG_QUALITY, self.props.quality] if self._suffix != ".png" else []
        ok, data = cv2.imencode(self._suffix, cv2.cvtColor(frame.image, cv2.COLOR_RGB2BGR), params)
        if not ok:
            raise OSError(f"cannot encode frame {frame.index} as {self._suffix}")
        write_atomic(self.props.location % frame.index, data.tobytes())
        self.written += 1


def to_json(value: Any) -> Any:
    """A JSON-ready form of a metadata value: arrays become (nested) lists."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        return value.item()
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_json(v) for v in value]
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    return str(value)


@dataclass
class MetaSinkProps:
    location: str = prop(doc="the JSON-lines file to write", file="write")


class MetaSink(Node):
    """Write each frame's metadata as one JSON line: index, pts, time and every key nodes added."""

    type_name = "metasink"
    outputs: dict[str, Caps] = {}
    Props = MetaSinkProps
    drop_late = False

    def check(self) -> None:
        check_output_folder(self.props.location)

    def start(self) -> None:
        for left in stale_parts(self.props.location):  # what killed runs left, as write_atomic does
            left.unlink(missing_ok=True)
        self._part = part_path(self.props.location)
        self._file = open(self._part, "w", encoding="utf-8")
        self.written = 0

    def process(self, frame: Frame, pad: str) -> None:
        record = {"index": frame.index, "pts": frame.pts, "time": frame.time}
        record.update({k: to_json(v) for k, v in frame.meta.items()})
        self._file.write(json.dumps(record) + "\n")
        self.written += 1

    def stop(self) -> None:
        try:
            self._file.close()
        except BaseException:
            self._part.unlink(missing_ok=True)
            raise
        os.replace(self._part, self.props.location)


class NullSink(Node):
    """Discard every frame (the end of a chain whose output is not needed)."""

    type_name = "nullsink"
    outputs: dict[str, Caps] = {}

    def process(self, frame: Frame, pad: str) -> None:
        return None
