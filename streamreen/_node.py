"""The node API: what a plugin author writes.

A node is a class with a ``type_name``, a docstring, declared pads with caps, a ``Props``
dataclass, and a small lifecycle::

    prepare(run)                  once, just before start: run(graph) runs another
                                  pipeline first (to build a file this node reads)
    start()                       once, before the first frame
    process(frame, pad) -> out    per input frame; returns None, a Frame, or an iterable
    flush() -> out                once, when every input reached end of stream
    stop()                        always, once start() succeeded, even after an error

A source (a node with no input pads) implements ``generate()`` instead of ``process``.
State lives on the instance. Heavy imports belong in ``start``, so listing nodes stays fast.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Hashable, Iterable, Iterator
from typing import TYPE_CHECKING, Any, Callable, ClassVar, TypeVar

if TYPE_CHECKING:
    from ._graph import Graph
    from ._stats import RunReport

from ._caps import Caps
from ._frame import Frame
from ._props import NoProps

Output = Frame | Iterable[Frame] | None
T = TypeVar("T")


class Shared:
    """Values the nodes of one pipeline share, each made once: a file several nodes read,
    loaded by the first that asks. The pipeline owns it (``node.shared``); a node built on
    its own has a store of its own."""

    def __init__(self) -> None:
        self._values: dict[Hashable, Any] = {}
        self._lock = threading.Lock()

    def get(self, key: Hashable, make: Callable[[], T]) -> T:
        """The value under ``key``, made by ``make()`` the first time it is asked for."""
        with self._lock:
            if key not in self._values:
                self._values[key] = make()
            return self._values[key]


class Node:
    """Base class of every node.

    Class attributes
    ----------------
    type_name : the name pipelines use (``type: decoder``).
    inputs : input pad template name -> caps. A name ending in ``_%u`` is a request pad
        template: each link to it gets its own pad, ``sink_0``, ``sink_1``, ... (the others
        are always there). ``streamreen inspect`` lists them as pad templates.
    outputs : at most one output pad template, name -> caps. An always pad (``src``) feeds
        one link, unless ``fan_out`` is true; a request template (``src_%u``, see ``tee``)
        gives every link its own pad, each carrying every frame the node emits.
    Props : a dataclass of properties declared with :func:`streamreen.prop`.
    provides : metadata keys this node adds to every frame it emits.
    """

    type_name: ClassVar[str] = ""
    inputs: ClassVar[dict[str, Caps]] = {"sink": Caps()}
    outputs: ClassVar[dict[str, Caps]] = {"src": Caps()}
    Props: ClassVar[type] = NoProps
    provides: ClassVar[frozenset[str]] = frozenset()
    fan_out: ClassVar[bool] = False
    drop_late: ClassVar[bool] = True
    """In live mode, frames older than the latency budget are dropped before ``process``.
    A node whose every frame matters (a recorder, a window that must see each frame) sets
    this to False."""

    def __init__(self, props: Any = None, name: str | None = None):
        self.props = props if props is not None else self.Props()
        self.name = name or self.type_name
        self.in_caps: dict[str, Caps] = {}
        self.out_caps: Caps | None = None
        self.log = logging.getLogger(f"streamreen.node.{self.type_name}")
        self._post: Callable[[str, str, dict[str, Any]], None] | None = None
        self.shared = Shared()
        """What this node shares with the other nodes of its pipeline (the pipeline's own)."""
        self._figures: Callable[[], dict[str, Any]] | None = None
        self.reporting = False
        """Whether :meth:`report` will be asked for (``streamreen run --report``): a node whose
        report grows with the run keeps it only then, so that a long live run stays bounded."""

    # -- negotiation -------------------------------------------------------------
    def check(self) -> None:
        """Check the properties on their own, before any caps are known: combinations of
        values, files to read or folders to write into. Raise ValueError with a clear message.

        Runs for every node when the pipeline loads, even one whose upstream cannot be
        configured (a missing camera), so that one report lists every problem; what depends
        on the input belongs in :meth:`configure`. The default checks nothing.
        """

    def configure(self, caps: dict[str, Caps]) -> Caps | None:
        """Given the caps on every linked input pad, return the output caps (None: no output).

        Raise ValueError (or :class:`MediaError`) with a clear message when the input cannot
        be handled; it is reported against this node before any frame moves. The default
        passes the first input's caps through, adding ``provides`` to the metadata keys.
        """
        if not self.outputs:
            return None
        if not caps:
            raise ValueError("a node without inputs must implement configure()")
        first = next(iter(caps.values()))
        return first.with_meta(*self.provides)

    def lookahead(self) -> int:
        """How many future frames this node needs before it can emit frame t (default 0)."""
        return 0

    def inbox_policy(self) -> tuple[str, int] | None:
        """(policy, size) for this node's input links, or None for the pipeline default."""
        return None

    # -- lifecycle ---------------------------------------------------------------
    def prepare(self, run: Callable[[Graph], RunReport]) -> None:
        """Make what this node needs before it starts, such as a file it reads that is
        missing or stale. ``run(graph)`` runs another validated pipeline to the end and
        returns its report: its progress, information and warnings appear with this
        pipeline's, and a stop request (Ctrl-C) aborts it, so a file it was writing is not
        kept (``report.interrupted``; nothing of this pipeline starts after that). Called
        in topological order just before this node's :meth:`start`, so a second node
        reading the same file finds it made. Raise to fail the pipeline as a failing
        ``start`` does. The default does nothing.
        """

    def start(self) -> None:
        """Acquire resources. Called once, in the pipeline's thread, before any frame."""

    def process(self, frame: Frame, pad: str) -> Output:
        """Handle one frame that arrived on ``pad``; return 0..n output frames."""
        raise NotImplementedError

    def generate(self) -> Iterator[Frame]:
        """Sources only: yield frames until the stream ends."""
        raise NotImplementedError

    def flush(self) -> Output:
        """End of stream on every input: emit whatever is still held back."""
        return None

    def stop(self) -> None:
        """Release resources. Always called once ``start`` succeeded, even after an error."""

    def report(self) -> dict[str, Any] | None:
        """A JSON-ready summary of the run, written by ``streamreen run --report`` (None: none).
        Asked for only where ``self.reporting`` was set before the run."""
        return None

    # -- services ----------------------------------------------------------------
    def post(self, kind: str, text: str, **data: Any) -> None:
        """Post a message (``warning``, ``info``, ...) on the pipeline bus."""
        if self._post is not None:
            self._post(kind, text, data)
        else:
            self.log.warning("%s", text) if kind == "warning" else self.log.info("%s", text)

    def pipeline_figures(self) -> dict[str, Any] | None:
        """While a pipeline runs this node: a snapshot of its figures (see
        :meth:`streamreen.Pipeline.figures`), for nodes that show them; None outside a run."""
        return self._figures() if self._figures is not None else None

    @classmethod
    def summary(cls) -> str:
        """The first line of the docstring."""
        return (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""

    @classmethod
    def is_source(cls) -> bool:
        """True for nodes without input pads."""
        return not cls.inputs
