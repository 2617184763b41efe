"""What the CLI shows on stderr while a pipeline runs: progress bar, live status, messages."""

from __future__ import annotations

import sys
from typing import TextIO

from ._bus import Message


class Console:
    """Bus subscriber that renders messages for a person. ``verbosity``: 0 quiet, 1 normal,
    2 verbose (tracebacks and every drop)."""

    def __init__(self, verbosity: int = 1, stream: TextIO | None = None):
        self.verbosity = verbosity
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self._status_shown = False
        self.errors: list[Message] = []

    def _line(self, text: str) -> None:
        if self._status_shown:
            self.stream.write("\r\033[K")
            self._status_shown = False
        self.stream.write(text + "\n")
        self.stream.flush()

    def __call__(self, message: Message) -> None:
        kind = message.kind
        if kind == "error":
            self.errors.append(message)
            self._line(f"error: {message.text}")
            if self.verbosity >= 2 and message.data.get("traceback"):
                self._line(message.data["traceback"].rstrip())
        elif kind == "warning" and self.verbosity >= 1:
            who = f"{message.node}: " if message.node else ""
            self._line(f"warning: {who}{message.text}")
        elif kind == "info" and self.verbosity >= 1:
            who = f"{message.node}: " if message.node else ""
            self._line(f"{who}{message.text}")
        elif kind == "dropped" and self.verbosity >= 2:
            self._line(f"{message.node}: {message.text}")
        elif kind == "latency" and self.verbosity >= 2:
            self._line(message.text)
        elif kind == "progress" and self.verbosity >= 1 and self.tty:
            self._status(message.data)

    def _status(self, d: dict) -> None:
        done, total, elapsed = d["done"], d["total"], max(d["elapsed"], 1e-6)
        fps = done / elapsed
        if d.get("live"):
            lat = d.get("latency_ms")
            text = f"live: {d['produced']} in, {done} out, {fps:5.1f} fps, {d['dropped']} dropped"
            text += f", latency {lat:.0f} ms" if lat is not None else ""
        elif total:
            frac = min(done / total, 1.0)
            bar = "#" * int(frac * 30)
            eta = (total - done) / fps if fps > 0 else 0.0
            text = f"[{bar:<30}] {done}/{total} frames, {fps:5.1f} fps, ETA {eta:4.0f} s"
        else:
            text = f"{done} frames, {fps:5.1f} fps"
        self.stream.write("\r\033[K" + text)
        self.stream.flush()
        self._status_shown = True

    def close(self) -> None:
        """End the status line, if one is shown."""
        if self._status_shown:
            self.stream.write("\n")
            self.stream.flush()
            self._status_shown = False
