"""Running a graph: one thread per node, a bounded inbox per input link, a bus.

Threading model. Every node runs in its own thread. numpy, OpenCV and PyAV release the GIL
in their heavy calls, so a chain of nodes uses both cores as a pipeline: while the encoder
compresses frame t, the decoder already decodes t+1. Every link has a bounded queue:

* file mode: ``block`` on every link: nothing is lost, a slow node slows its upstream;
* live mode (any source is live): links out of a live source default to ``drop-oldest``, so
  the source never waits, and a frame older than the latency budget (``max_latency_ms``,
  measured from its capture time) is dropped before a node spends time on it ("late"). So
  is a frame that cannot reach the output in time: its age plus the median time the last
  frames took from this node to a sink is over the budget ("late (expected)"), so that the
  nodes after it spend no time on a frame the output would drop. Every drop is counted per
  node and reason and posted on the bus.

Nodes are started in the calling thread in topological order before any frame moves and
stopped there after every thread has ended, so ``start``/``stop`` never race ``process``.
A failure anywhere closes every inbox at once; threads see it at their next queue operation.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable
from typing import Any

from ._bus import Bus, Message
from ._errors import NodeError, PipelineError, Problem
from ._frame import EOS, Frame
from ._graph import Graph, latency_problem
from ._node import Node, Shared
from ._record import Recorder, Recording, check_record_folder, digest
from ._stats import NodeStats, RunReport, keep_recent

DEFAULT_QUEUE_SIZE = 4
LIVE_QUEUE_SIZE = 2
JOIN_TIMEOUT = 10.0
EXPECT_FRAMES = 15  # recent frames whose time from a node to a sink predicts the next one's
EXPECT_FRESH_S = 1.0  # a prediction older than this is not trusted: the next frame goes through and is timed
STALL_TIMEOUT = 10.0  # after a stop request, seconds without any frame moving before giving up
ABORT_GRACE = 1.0  # after an abort, seconds the nodes get to leave their current call before the run leaves without them


class _Aborted(Exception):
    """The pipeline is shutting down; a thread leaves its loop."""


class Inbox:
    """The bounded input queues of one node, one per linked pad, behind one condition."""

    def __init__(self, limits: dict[str, tuple[str, int]]):
        self._cond = threading.Condition()
        self._queues: dict[str, deque[tuple[int, Any]]] = {pad: deque() for pad in limits}
        self._limits = limits
        self._seq = 0
        self._closed = False
        self.peak = 0

    def put(self, pad: str, item: Any) -> tuple[str, Any] | None:
        """Queue ``item`` on ``pad``; when the policy dropped a frame, returns the reason and
        the frame dropped (``item`` itself, or the oldest one queued)."""
        with self._cond:
            if self._closed:
                raise _Aborted
            q = self._queues[pad]
            policy, size = self._limits[pad]
            dropped = None
            if item is not EOS and len(q) >= size:
                if policy == "block":
                    while len(q) >= size and not self._closed:
                        self._cond.wait()
                    if self._closed:
                        raise _Aborted
                elif policy == "drop-newest":
                    return "queue full (drop-newest)", item
                else:
                    dropped = "queue full (drop-oldest)", q.popleft()[1]
            self._seq += 1
            q.append((self._seq, item))
            if item is not EOS and len(q) > self.peak:
                self.peak = len(q)
            self._cond.notify_all()
            return dropped

    def get(self) -> tuple[str, Any]:
        """The oldest queued item over all pads, waiting for one; raises _Aborted on close."""
        with self._cond:
            while True:
                if self._closed:
                    raise _Aborted
                best: str | None = None
                for pad, q in self._queues.items():
                    if q and (best is None or q[0][0] < self._queues[best][0][0]):
                        best = pad
                if best is not None:
                    item = self._queues[best].popleft()[1]
                    self._cond.notify_all()
                    return best, item
                self._cond.wait()

    def close(self) -> None:
        """Wake every waiter; further puts and gets raise _Aborted."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()


class _Runtime:
    """A node's running state: inbox, open input pads, stats, current frame."""

    def __init__(self, node: Node, limits: dict[str, tuple[str, int]]):
        self.node = node
        self.inbox = Inbox(limits) if limits else None
        self.open_pads = set(limits)
        self.stats = NodeStats(node.name, node.type_name)
        self.outputs: list[tuple[_Runtime, str]] = []
        self.current: int | None = None
        self.thread: threading.Thread | None = None
        self.finished = threading.Event()  # the thread's work is done (it may still be exiting)
        self.started = False
        self.entered: dict[int, float] = {}  # live: frame index -> when this node began on it
        self.entered_lock = threading.Lock()  # entered, to_sink: this node's thread and the sinks' share them
        self.to_sink: deque[float] = deque(maxlen=EXPECT_FRAMES)  # seconds from here to a sink's end, recent frames
        self.reached = float("-inf")  # when a frame from here last reached a sink


class Pipeline:
    """A validated graph, ready to run once.

    Parameters
    ----------
    graph : the validated graph (see :func:`streamreen.load_pipeline`).
    max_latency_ms : live budget from capture to output, in place of the one the graph was
        checked against when it was built (:attr:`Graph.max_latency_ms`); a declared
        lookahead that does not fit it is refused here with the very message the build gives.
    queue_size : frames per link queue (default 4 in file mode, 2 in live mode).
    single_thread : run every node in the calling thread, frame by frame in topological order
        (for measuring what the threads buy, and for debugging); no queues, so nothing drops.
    stall_timeout : after a stop request, seconds without any frame moving before the run
        gives up on the nodes still at work (a warning names them) and ends.
    record : a new folder to record a live run into: what the live sources emitted and every
        drop (see :mod:`streamreen._record`).
    replay : a recording whose graph this is (:meth:`Recording.graph`): nothing is dropped
        by time; the recorded drops are made where they happened, and the frames reaching
        the sinks are checked against the recording (``replay_differs``).
    """

    def __init__(self, graph: Graph, *, max_latency_ms: float | None = None, queue_size: int | None = None,
                 single_thread: bool = False, stall_timeout: float = STALL_TIMEOUT,
                 record: str | None = None, replay: Recording | None = None):
        self.graph = graph
        self.single_thread = single_thread
        self.stall_timeout = stall_timeout
        self.bus = Bus()
        self.live = graph.live
        self.declared_latency_ms, self.latency_parts = graph.lookahead_ms()
        if max_latency_ms is None:
            max_latency_ms = graph.max_latency_ms
        elif (late := latency_problem(graph.nodes, graph.links, max_latency_ms, graph.file)) is not None:
            raise PipelineError(late)
        self.max_latency_ms = max_latency_ms
        if queue_size is not None and queue_size < 1:
            raise ValueError(f"queue_size must be at least 1, found {queue_size}")
        self.queue_size = queue_size or (LIVE_QUEUE_SIZE if self.live else DEFAULT_QUEUE_SIZE)
        self._stopping = threading.Event()
        self._aborted = threading.Event()
        self._leave_at: float | None = None  # when the run leaves without the nodes still at work
        self._error: NodeError | None = None
        self._error_lock = threading.Lock()
        self._reported: set[tuple[str, str, str]] = set()
        self._latencies: list[float] = []
        self._ran = False
        self.shared = Shared()
        """What the nodes share (``node.shared``): a file several of them read, loaded once."""
        self._first: Pipeline | None = None  # a pipeline a node's prepare() is running
        self._first_aborted = False  # a stop aborted it: nothing more starts
        self._t0: float | None = None
        self._replay = replay
        self.replay_differs: str | None = None
        """After a replay: what differs from the recording, or None when nothing does."""
        self._outputs: dict[str, list[tuple[int, str]]] = {}
        self._runtimes = self._wire()
        if record and not self.live:
            raise PipelineError(Problem("record= records a live run, and this pipeline has no live source (a file run is "
                                        "the same every time)", graph.file))
        if record:
            check_record_folder(record)
        self._record = record if replay is None else None
        self._recorder: Recorder | None = None

    # -- set-up ------------------------------------------------------------------
    def _wire(self) -> dict[str, _Runtime]:
        runtimes: dict[str, _Runtime] = {}
        for name, node in self.graph.nodes.items():
            if name in self.graph.idle:
                continue
            limits = {}
            for link in self.graph.inputs_of(name):
                upstream = self.graph.nodes[link.src]
                default = "block"
                if self.live and upstream.is_source() and upstream.out_caps and upstream.out_caps.extra.get("live"):
                    default = "drop-oldest"
                override = node.inbox_policy()
                policy = link.policy or (override[0] if override else default)
                if self._replay is not None:
                    policy = "block"  # a replay drops only what the recording says
                size = link.size or (override[1] if override else self.queue_size)
                limits[link.dst_pad] = (policy, size)
            runtimes[name] = _Runtime(node, limits)
            node._post = self._poster(name)
            node.shared = self.shared
            node._figures = self.figures
        for link in self.graph.links:
            if link.dst in runtimes:
                runtimes[link.src].outputs.append((runtimes[link.dst], link.dst_pad))
        self._upstream = {name: self._filters_before(runtimes, name) for name, rt in runtimes.items() if not rt.outputs}
        return runtimes

    def _filters_before(self, runtimes: dict[str, _Runtime], sink: str) -> list[_Runtime]:
        """The nodes with an input and an output from which frames flow into ``sink``."""
        seen: set[str] = set()
        todo = [link.src for link in self.graph.inputs_of(sink)]
        while todo:
            name = todo.pop()
            if name in seen or name not in runtimes:
                continue
            seen.add(name)
            todo += [link.src for link in self.graph.inputs_of(name)]
        return [runtimes[n] for n in seen if runtimes[n].inbox is not None]

    def _poster(self, name: str):
        def post(kind: str, text: str, data: dict[str, Any]) -> None:
            self.bus.post(Message(kind, text, name, data))

        return post

    # -- control -----------------------------------------------------------------
    def request_stop(self) -> None:
        """Graceful stop (Ctrl-C): sources end their streams, everything queued drains. A
        pipeline a node's ``prepare`` is running is aborted: what it was making is not kept."""
        self._stopping.set()
        if (first := self._first) is not None:
            first.abort()

    def abort(self) -> None:
        """Immediate stop (a second Ctrl-C): every queue closes, and the run leaves without
        the nodes that are still inside a call after ``ABORT_GRACE`` s; the others are
        stopped as usual, so their outputs are finalized."""
        self._close(ABORT_GRACE)

    def _close(self, grace: float) -> None:
        """Close every queue; the run waits at most ``grace`` s more for the nodes' threads
        (or less, if an earlier close set a nearer time)."""
        self._stopping.set()
        self._aborted.set()
        if (first := self._first) is not None:
            first.abort()
        leave_at = time.monotonic() + grace
        self._leave_at = leave_at if self._leave_at is None else min(self._leave_at, leave_at)
        for rt in self._runtimes.values():
            if rt.inbox is not None:
                rt.inbox.close()

    @property
    def interrupted(self) -> bool:
        """True once :meth:`request_stop` or :meth:`abort` was called."""
        return self._stopping.is_set()

    def stats(self) -> list[NodeStats]:
        """Live per-node statistics (queue peaks filled in)."""
        for rt in self._runtimes.values():
            if rt.inbox is not None:
                rt.stats.queue_peak = rt.inbox.peak
        return [rt.stats for rt in self._runtimes.values()]

    def figures(self) -> dict[str, Any]:
        """A snapshot for live displays, safe to take from any thread: ``elapsed`` seconds,
        ``produced`` (frames the sources emitted), ``done`` (frames at the busiest sink),
        ``nodes`` (name, type, in, out, drops by reason) and ``latency_ms`` (p50, p95 over
        the last 100 frames at the sinks; None before any)."""
        recent = sorted(self._latencies[-100:])
        latency = None
        if recent:
            latency = {"p50": 1000.0 * recent[len(recent) // 2], "p95": 1000.0 * recent[min(len(recent) - 1, int(0.95 * len(recent)))]}
        rts = list(self._runtimes.values())
        return {
            "elapsed": time.monotonic() - self._t0 if self._t0 is not None else 0.0,
            "produced": sum(rt.stats.frames_out for rt in rts if rt.node.is_source()),
            "done": max((rt.stats.frames_in for rt in rts if not rt.outputs), default=0),
            "nodes": [{"name": rt.node.name, "type": rt.node.type_name, "in": rt.stats.frames_in, "out": rt.stats.frames_out,
                       "drops": dict(rt.stats.drops)} for rt in rts],
            "latency_ms": latency,
        }

    # -- running -----------------------------------------------------------------
    def run(self, *, progress_interval: float = 0.5) -> RunReport:
        """Run to the end of every stream. Messages are dispatched to bus subscribers in
        this thread. Raises NodeError (with ``.report``) when a node fails."""
        if self._ran:
            raise RuntimeError("a Pipeline runs once; load it again to run again")
        self._ran = True
        t0 = self._t0 = time.monotonic()
        self.bus.post(Message("latency", f"declared lookahead {self.declared_latency_ms:.0f} ms", None,
                              {"declared_ms": self.declared_latency_ms, "parts": self.latency_parts,
                               "max_latency_ms": self.max_latency_ms}))
        for name, why, after in self.graph.idle_chains():  # accepted, as gst-launch accepts them, but said
            also = f", nor do the {len(after)} after it ({', '.join(after)})" if len(after) > 1 else \
                f", nor does '{after[0]}' after it" if after else ""
            self.bus.post(Message("warning", f"{why}: this node gets no frames and does not run{also}", name))
        for rt in self._runtimes.values():
            if rt.node.outputs and not rt.outputs:
                idle = [link.dst for link in self.graph.outputs_of(rt.node.name)]
                pad = next(iter(rt.node.outputs))
                text = f"output pad '{pad}' feeds only nodes that do not run ({', '.join(idle)}): its frames go nowhere" \
                    if idle else f"output pad '{pad}' is not linked: its frames go nowhere (end the chain with a sink such as 'nullsink')"
                self.bus.post(Message("warning", text, rt.node.name))
        if self._record:
            self._recorder = Recorder(self._record, self.graph, self.max_latency_ms)
        try:
            try:
                ready = self._start_all()
            except NodeError:
                self._stop_all()
                self.bus.dispatch()
                raise
            if self.single_thread and ready:
                self._run_inline()
            for rt in self._runtimes.values():
                if self.single_thread or not ready:  # stopped while a node prepared: no frame moves
                    break
                target = self._run_source if rt.node.is_source() else self._run_filter
                rt.thread = threading.Thread(target=self._thread_main, args=(rt, target), name=f"streamreen:{rt.node.name}", daemon=True)
                rt.thread.start()
            next_progress = time.monotonic() + progress_interval
            moved, last_move, stop_seen, stalled = -1, time.monotonic(), False, False
            # wait on the work, not on the threads: a thread whose work is done can still take
            # a while to exit (native teardown), and nothing needs it any more
            while not all(rt.finished.is_set() for rt in self._runtimes.values() if rt.thread is not None):
                self.bus.dispatch(timeout=0.05)
                now_moved = sum(rt.stats.frames_in + rt.stats.frames_out for rt in self._runtimes.values())
                if now_moved != moved or (self._stopping.is_set() and not stop_seen):  # the clock starts at the stop
                    moved, last_move, stop_seen = now_moved, time.monotonic(), self._stopping.is_set()
                elif self._stopping.is_set() and not stalled and time.monotonic() - last_move > self.stall_timeout:
                    stalled = True
                    self._close(ABORT_GRACE)
                if self._error is not None and not self._aborted.is_set():
                    self._close(self.stall_timeout)
                if self._leave_at is not None and time.monotonic() > self._leave_at:
                    self._leave_stuck(f"no frame moved for {self.stall_timeout:g} s after the stop" if stalled
                                      else f"still at work {ABORT_GRACE:g} s after the abort")
                    break
                if time.monotonic() >= next_progress:
                    self._post_progress(t0)
                    next_progress += progress_interval
            self._join()
        finally:
            self._stop_all()
            if self._recorder is not None:
                self._recorder.close()
                if self._recorder.error is not None:
                    self.bus.post(Message("warning", f"the recording in {self._record} is cut short: {self._recorder.error}", None))
        if self._replay is not None and self._error is None:
            self._check_replay()
        report = RunReport(self.stats(), list(self._latencies), time.monotonic() - t0,
                           interrupted=self.interrupted and self._error is None, error=self._error,
                           declared_latency_ms=self.declared_latency_ms)
        self.bus.post(Message("stats", report.table(), None, {"report": report}))
        if self._error is None:
            self.bus.post(Message("eos", "end of stream", None))
        self.bus.dispatch()
        if self._error is not None:
            self._error.report = report  # type: ignore[attr-defined]
            raise self._error
        return report

    def _check_replay(self) -> None:
        self.replay_differs = self._replay.compare(self._outputs)  # type: ignore[union-attr]
        frames = sum(len(v) for v in self._outputs.values())
        if self.replay_differs is None:
            self.bus.post(Message("info", f"replay: the {frames} frames at the sinks are the recorded ones, bit for bit", None))
        elif not self.interrupted:
            self.bus.post(Message("warning", f"replay differs from the recording: {self.replay_differs}", None))

    def _leave_stuck(self, why: str) -> None:
        """Name the nodes still at work, which the run leaves behind (their threads are not
        waited for, nor are they stopped); the others are stopped as usual."""
        stuck = [rt.node.name for rt in self._runtimes.values() if rt.thread is not None and not rt.finished.is_set()]
        self.bus.post(Message("warning", f"{why}; leaving without {', '.join(stuck)}", None, {"nodes": stuck}))

    def _run_first(self, graph: Graph) -> RunReport:
        """Run ``graph`` to the end for a node's ``prepare``: its information, warnings and
        progress on this bus; a stop of this pipeline aborts it."""
        first = Pipeline(graph)

        def relay(message: Message) -> None:
            self.bus.post(message)
            self.bus.dispatch()

        first.bus.subscribe(relay, ("info", "warning", "progress"))
        self._first = first
        try:
            if self._stopping.is_set():  # stopped before it was reachable
                first.abort()
            report = first.run()
        finally:
            self._first = None
        self._first_aborted = report.interrupted
        return report

    def _start_all(self) -> bool:
        """Prepare and start every node in topological order, each preparing just before it
        starts; False when a stop aborted what a node's ``prepare`` ran (the nodes started
        so far are stopped as usual, and no frame moves)."""
        for rt in self._runtimes.values():
            for during, step in (("prepare", lambda: rt.node.prepare(self._run_first)), ("start", rt.node.start)):
                try:
                    step()
                except Exception as exc:
                    self._fail(rt, exc, during=during)
                    raise self._error from exc  # type: ignore[misc]
                if self._first_aborted:
                    return False
            rt.started = True
        return True

    def _join(self) -> None:
        deadline = time.monotonic() + JOIN_TIMEOUT
        for rt in self._runtimes.values():
            if rt.thread is not None and rt.finished.is_set():  # the others were left behind
                rt.thread.join(max(0.0, deadline - time.monotonic()))
                if rt.thread.is_alive():
                    self.bus.post(Message("warning", f"node '{rt.node.name}' finished, but its thread did not exit within {JOIN_TIMEOUT:.0f} s; left behind", rt.node.name))

    def _stop_all(self) -> None:
        for rt in reversed(list(self._runtimes.values())):
            if not rt.started or (rt.thread is not None and not rt.finished.is_set()):
                continue
            try:
                rt.node.stop()
            except Exception as exc:
                self._fail(rt, exc, during="stop")
            rt.started = False

    def _fail(self, rt: _Runtime, exc: BaseException, during: str = "process") -> None:
        tb = "".join(traceback.format_exception(exc))
        frame = rt.current if during == "process" else None
        error = NodeError(rt.node.name, frame, exc, tb)
        with self._error_lock:
            if self._error is None:
                self._error = error
            said = (rt.node.name, type(exc).__name__, str(exc))
            if said in self._reported:  # a node failing again the same way, e.g. in stop after process
                return
            self._reported.add(said)
        self.bus.post(Message("error", str(error), rt.node.name, {"traceback": tb, "frame": frame, "during": during}))
        self._stopping.set()
        if during == "process":
            self._close(self.stall_timeout)

    def _drop(self, rt: _Runtime, reason: str, frame: Any, pad: str) -> None:
        rt.stats.drops[reason] += 1
        index = frame.index if isinstance(frame, Frame) else None
        if self._recorder is not None:
            self._recorder.drop(rt.node.name, pad, index, reason)
        self.bus.post(Message("dropped", f"dropped frame {index} ({reason})", rt.node.name, {"reason": reason, "frame": index}))

    def _emit(self, rt: _Runtime, out: Any) -> None:
        if out is None:
            return
        frames: Iterable[Frame] = (out,) if isinstance(out, Frame) else out
        for frame in frames:
            rt.stats.frames_out += 1
            for downstream, pad in rt.outputs:
                if self._replay is not None and self._replay.dropped(downstream.node.name, pad, frame.index, late=False):
                    self._drop(downstream, "recorded: queue full", frame, pad)
                    continue
                dropped = downstream.inbox.put(pad, frame)  # type: ignore[union-attr]
                if dropped is not None:
                    self._drop(downstream, dropped[0], dropped[1], pad)

    def _send_eos(self, rt: _Runtime) -> None:
        for downstream, pad in rt.outputs:
            downstream.inbox.put(pad, EOS)  # type: ignore[union-attr]

    @staticmethod
    def _thread_main(rt: _Runtime, target: Callable[[_Runtime], None]) -> None:
        try:
            target(rt)
        finally:
            rt.finished.set()

    def _run_source(self, rt: _Runtime) -> None:
        gen = None
        try:
            gen = rt.node.generate()
            for frame in gen:
                if self._stopping.is_set():
                    break
                rt.current = frame.index
                if not frame.born:
                    frame.born = time.monotonic()
                if self._recorder is not None:
                    self._recorder.frame(rt.node.name, frame)
                self._emit(rt, frame)
            if gen is not None:
                gen.close()
            self._send_eos(rt)
        except _Aborted:
            pass
        except BaseException as exc:
            self._fail(rt, exc)

    def _run_filter(self, rt: _Runtime) -> None:
        node, inbox = rt.node, rt.inbox
        assert inbox is not None
        budget = self.max_latency_ms / 1000.0 if (self.live and self.max_latency_ms) else None
        try:
            while True:
                pad, item = inbox.get()
                if item is EOS:
                    rt.open_pads.discard(pad)
                    if not rt.open_pads:
                        rt.current = None
                        self._emit(rt, node.flush())
                        self._send_eos(rt)
                        return
                    continue
                rt.stats.frames_in += 1
                rt.current = item.index
                late = self._late(rt, pad, item, budget)
                if late is not None:
                    if not rt.outputs:
                        self._reached(rt, item.index)  # late, but it tells how long frames take to get here
                    self._drop(rt, late, item, pad)
                    continue
                if budget is not None and rt.outputs:
                    self._entering(rt, item.index)
                self._emit(rt, self._process(rt, item, pad))
        except _Aborted:
            pass
        except BaseException as exc:
            self._fail(rt, exc)

    def _late(self, rt: _Runtime, pad: str, frame: Frame, budget: float | None) -> str | None:
        """Why a frame is dropped for lateness before ``process`` ("late": older than the
        budget; "late (expected)": it would reach a sink after it, by the recent frames' time
        from here), or, in a replay, because the recording dropped it so; None: it goes on."""
        if self._replay is not None:
            return "late" if self._replay.dropped(rt.node.name, pad, frame.index, late=True) else None
        if budget is None or not rt.node.drop_late or frame.capture_time is None:
            return None
        now = time.monotonic()
        age = now - frame.capture_time
        if age > budget:
            return "late"
        if rt.outputs and now - rt.reached < EXPECT_FRESH_S:
            with rt.entered_lock:
                recent = sorted(rt.to_sink)
            if recent and age + recent[len(recent) // 2] > budget:
                return "late (expected)"
        return None

    @staticmethod
    def _entering(rt: _Runtime, index: int) -> None:
        with rt.entered_lock:
            rt.entered[index] = time.monotonic()
            if len(rt.entered) > 8 * EXPECT_FRAMES:  # frames dropped after this node never reach a sink
                del rt.entered[next(iter(rt.entered))]

    def _reached(self, sink: _Runtime, index: int) -> None:
        """Frame ``index`` reached ``sink``: each node it came through learns how long that took."""
        now = time.monotonic()
        for rt in self._upstream.get(sink.node.name, ()):
            with rt.entered_lock:
                began = rt.entered.pop(index, None)
                if began is not None:
                    rt.to_sink.append(now - began)
                    rt.reached = now

    def _process(self, rt: _Runtime, frame: Frame, pad: str) -> Any:
        """One ``process`` call, timed; at a sink, the frame's end-to-end latency recorded."""
        start = time.perf_counter()
        out = rt.node.process(frame, pad)
        if out is not None and not isinstance(out, Frame):
            out = list(out)
        keep_recent(rt.stats.times, time.perf_counter() - start)
        if not rt.outputs:
            origin = frame.capture_time if frame.capture_time is not None else frame.born
            keep_recent(self._latencies, time.monotonic() - origin)
            if self.live and frame.capture_time is not None:
                self._reached(rt, frame.index)
            if self._recorder is not None:
                self._recorder.output(rt.node.name, frame)
            elif self._replay is not None:
                self._outputs.setdefault(rt.node.name, []).append((frame.index, digest(frame.image)))
        return out

    def _run_inline(self) -> None:
        """Every node in this thread: each source frame is pushed depth-first through the
        graph; at the end, nodes are flushed in topological order."""
        def push(rt: _Runtime, out: Any) -> None:
            if out is None:
                return
            for frame in (out,) if isinstance(out, Frame) else list(out):
                rt.stats.frames_out += 1
                for downstream, pad in rt.outputs:
                    deliver(downstream, pad, frame)

        def deliver(rt: _Runtime, pad: str, frame: Frame) -> None:
            rt.stats.frames_in += 1
            rt.current = frame.index
            try:
                out = self._process(rt, frame, pad)
            except Exception as exc:
                self._fail(rt, exc)
                raise _Aborted from exc
            push(rt, out)

        try:
            for rt in self._runtimes.values():
                if not rt.node.is_source():
                    continue
                try:
                    for frame in rt.node.generate():
                        if self._stopping.is_set():
                            break
                        rt.current = frame.index
                        frame.born = frame.born or time.monotonic()
                        push(rt, frame)
                        self.bus.dispatch()
                except _Aborted:
                    raise
                except Exception as exc:
                    self._fail(rt, exc)
                    raise _Aborted from exc
            for rt in self._runtimes.values():
                if not rt.node.is_source():
                    rt.current = None
                    try:
                        out = rt.node.flush()
                    except Exception as exc:
                        self._fail(rt, exc)
                        raise _Aborted from exc
                    push(rt, out)
        except _Aborted:
            pass

    def _post_progress(self, t0: float) -> None:
        sinks = [rt for rt in self._runtimes.values() if not rt.outputs]
        sources = [rt for rt in self._runtimes.values() if rt.node.is_source()]
        done = max((rt.stats.frames_in for rt in sinks), default=0)
        produced = sum(rt.stats.frames_out for rt in sources)
        totals = [rt.node.out_caps.extra.get("frames") for rt in sources if rt.node.out_caps]
        total = totals[0] if len(totals) == 1 else None
        recent = self._latencies[-30:]
        self.bus.post(Message("progress", f"{done} frames", None, {
            "done": done, "total": total, "produced": produced, "elapsed": time.monotonic() - t0,
            "latency_ms": 1000.0 * sorted(recent)[len(recent) // 2] if recent else None,
            "dropped": sum(rt.stats.dropped for rt in self._runtimes.values()), "live": self.live,
        }))
