"""Per-node counters and timings collected while a pipeline runs."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

KEPT = 10_000
"""Timings kept per record: a long live run keeps its most recent ones, between ``KEPT`` and
``2 * KEPT`` of them, so its memory stays bounded."""


def keep_recent(values: list[float], value: float, kept: int = KEPT) -> None:
    """Append ``value`` to ``values``; past ``2 * kept`` entries, drop all but the last ``kept``
    (once in ``kept`` calls, so each call costs the same on average)."""
    values.append(value)
    if len(values) > 2 * kept:
        del values[:-kept]


@dataclass
class NodeStats:
    """What one node did: frames in and out, drops by reason, time per frame (in seconds, of
    the most recent frames: see ``KEPT``), queue peak."""

    name: str
    type_name: str
    frames_in: int = 0
    frames_out: int = 0
    drops: Counter[str] = field(default_factory=Counter)
    times: list[float] = field(default_factory=list)
    queue_peak: int = 0

    @property
    def dropped(self) -> int:
        """Frames dropped on the way into this node, for any reason."""
        return sum(self.drops.values())

    def time_ms(self) -> tuple[float, float]:
        """(mean, p95) processing time per frame in milliseconds; (0, 0) before any frame."""
        if not self.times:
            return 0.0, 0.0
        t = np.asarray(self.times) * 1000.0
        return float(t.mean()), float(np.percentile(t, 95))


@dataclass
class RunReport:
    """The outcome of a pipeline run."""

    nodes: list[NodeStats]
    latencies: list[float]
    """End-to-end latency of the frames that reached a sink, in seconds (capture or source
    emission to the end of the sink's processing); of the most recent ones in a run of more
    than ``KEPT`` frames."""
    elapsed: float
    interrupted: bool = False
    error: BaseException | None = None
    declared_latency_ms: float = 0.0

    @property
    def dropped(self) -> int:
        """Frames dropped anywhere in the pipeline."""
        return sum(n.dropped for n in self.nodes)

    def latency_ms(self) -> tuple[float, float, float]:
        """(p50, p95, max) end-to-end latency in milliseconds; zeros before any frame."""
        if not self.latencies:
            return 0.0, 0.0, 0.0
        t = np.asarray(self.latencies) * 1000.0
        return float(np.percentile(t, 50)), float(np.percentile(t, 95)), float(t.max())

    def table(self) -> str:
        """The per-node table that ``--stats`` prints."""
        head = f"{'node':<16} {'type':<12} {'in':>7} {'out':>7} {'drops':>6} {'mean ms':>8} {'p95 ms':>8} {'queue':>5}"
        rows = [head, "-" * len(head)]
        for n in self.nodes:
            mean, p95 = n.time_ms()
            rows.append(f"{n.name:<16} {n.type_name:<12} {n.frames_in:>7} {n.frames_out:>7} {n.dropped:>6} {mean:>8.2f} {p95:>8.2f} {n.queue_peak:>5}")
        p50, p95, mx = self.latency_ms()
        rows.append(f"end-to-end latency: p50 {p50:.1f} ms, p95 {p95:.1f} ms, max {mx:.1f} ms over {len(self.latencies)}{' most recent' if len(self.latencies) >= KEPT else ''} frames; declared lookahead {self.declared_latency_ms:.0f} ms")
        reasons: Counter[str] = Counter()
        for n in self.nodes:
            for reason, count in n.drops.items():
                reasons[f"{n.name}: {reason}"] += count
        if reasons:
            rows.append("drops: " + ", ".join(f"{k} x{v}" for k, v in sorted(reasons.items())))
        return "\n".join(rows)
