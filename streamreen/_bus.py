"""The pipeline bus: messages from nodes and the scheduler, delivered to subscribers.

Messages are posted from any thread and delivered in the thread that runs the pipeline
(like a GStreamer bus watched by the main loop), so subscribers need no locking.
"""

from __future__ import annotations

import queue
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

MESSAGE_KINDS = ("error", "warning", "info", "eos", "latency", "dropped", "progress", "stats")


@dataclass(frozen=True)
class Message:
    """One bus message. ``kind`` is one of :data:`MESSAGE_KINDS`; ``node`` is the sender's
    name, or None for the pipeline itself."""

    kind: str
    text: str
    node: str | None = None
    data: dict[str, Any] = field(default_factory=dict)
    time: float = field(default_factory=time.monotonic)


Subscriber = Callable[[Message], None]


class Bus:
    """Collects messages from any thread; :meth:`dispatch` delivers them to subscribers."""

    def __init__(self) -> None:
        # not SimpleQueue: on CPython 3.11 its get(timeout=...) waits for ever when a signal
        # handler runs during the wait and returns after the deadline (Ctrl-C hung the CLI)
        self._queue: queue.Queue[Message] = queue.Queue()
        self._subscribers: list[tuple[Subscriber, frozenset[str] | None]] = []

    def subscribe(self, callback: Subscriber, kinds: Iterable[str] | None = None) -> None:
        """Call ``callback(message)`` for every message (or only those of ``kinds``)."""
        wanted = frozenset(kinds) if kinds is not None else None
        if wanted is not None and not wanted <= set(MESSAGE_KINDS):
            raise ValueError(f"unknown message kinds {sorted(wanted - set(MESSAGE_KINDS))}; expected {MESSAGE_KINDS}")
        self._subscribers.append((callback, wanted))

    def post(self, message: Message) -> None:
        """Queue a message; safe from any thread."""
        self._queue.put(message)

    def dispatch(self, timeout: float = 0.0) -> list[Message]:
        """Deliver queued messages (waiting up to ``timeout`` for the first) and return them."""
        delivered = []
        try:
            message = self._queue.get(timeout=timeout) if timeout > 0 else self._queue.get_nowait()
            while True:
                delivered.append(message)
                for callback, kinds in self._subscribers:
                    if kinds is None or message.kind in kinds:
                        callback(message)
                message = self._queue.get_nowait()
        except queue.Empty:
            pass
        return delivered
