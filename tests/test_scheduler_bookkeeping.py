"""The scheduler's bookkeeping, asserted exactly: drops per node and reason, the bus
messages of a run, the boundaries of the latency checks, and the test deadline."""

import threading
import time
from dataclasses import dataclass

import pytest

from streamreen import Node, NodeError, Pipeline, PipelineError, default_registry, launch_pipeline, prop
from streamreen.testing import PipelineTimeout, list_graph, make_frames, run_graph, run_pipeline

QUICK = 10.0  # seconds any pipeline here may take


def kinds_and_senders(messages):
    return [(m.kind, m.node) for m in messages if m.kind != "progress"]


def run_collecting(pipeline, kinds=None):
    messages = []
    pipeline.bus.subscribe(messages.append, kinds=kinds)
    return run_pipeline(pipeline, timeout=QUICK), messages


def test_late_frames_are_counted_per_node_and_posted_one_message_each():
    frames = make_frames(5, 16, 8)
    for f in frames:
        f.capture_time = time.monotonic() - 10.0  # captured long ago
    graph, collected = list_graph("listsrc ! identity ! listsink", {"src": frames}, live=True)
    # queues long enough for every frame: only the late check drops
    report, messages = run_collecting(Pipeline(graph, max_latency_ms=100, queue_size=8), kinds=["dropped"])
    assert collected == {}
    assert [n.name for n in report.nodes] == ["listsrc0", "identity0", "listsink0"]
    assert dict(report.nodes[1].drops) == {"late": 5} and report.nodes[1].frames_in == 5
    assert report.nodes[1].frames_out == 0 and report.nodes[2].frames_in == 0 and report.dropped == 5
    assert [(m.node, m.text, m.data) for m in messages] == [
        ("identity0", f"dropped frame {i} (late)", {"reason": "late", "frame": i}) for i in range(5)]
    assert "drops: identity0: late x5" in report.table()


@pytest.mark.parametrize("age_ms, dropped", [(100.0, 0), (400.0, 0), (900.0, 3), (5000.0, 3)])
def test_the_late_check_keeps_frames_inside_the_budget_and_drops_those_beyond(age_ms, dropped):
    frames = make_frames(3, 16, 8)
    graph, collected = list_graph("listsrc ! identity ! listsink", {"src": frames}, live=True)
    for f in frames:
        f.capture_time = time.monotonic() - age_ms / 1000.0
    report = run_pipeline(Pipeline(graph, max_latency_ms=600, queue_size=8), timeout=QUICK)
    assert report.nodes[1].drops["late"] == dropped
    assert len(collected.get("out", [])) == 3 - dropped


def test_late_frames_are_not_dropped_in_file_mode_or_by_a_node_that_keeps_every_frame():
    frames = make_frames(3, 16, 8)
    for f in frames:
        f.capture_time = time.monotonic() - 10.0
    assert len(run_graph("listsrc ! identity ! listsink", {"src": frames}, max_latency_ms=100, timeout=QUICK)["out"]) == 3

    class Keeper(Node):
        """Keeps every frame."""

        type_name = "keeper"
        drop_late = False

        def process(self, frame, pad):
            return frame

    reg = default_registry().copy()
    reg.add(Keeper)
    graph, _ = list_graph("listsrc ! keeper ! identity ! listsink", {"src": frames}, registry=reg, live=True)
    report = run_pipeline(Pipeline(graph, max_latency_ms=100, queue_size=8), timeout=QUICK)
    assert [dict(n.drops) for n in report.nodes] == [{}, {}, {"late": 3}, {}]


@dataclass
class GateProps:
    policy: str = prop("drop-oldest", doc="inbox policy")
    size: int = prop(2, doc="inbox size")


class Gate(Node):
    """Holds frame 0 until the source has emitted everything, with a small inbox."""

    type_name = "gate"
    Props = GateProps
    took_first = threading.Event()
    release = threading.Event()

    def inbox_policy(self):
        return self.props.policy, self.props.size

    def process(self, frame, pad):
        if frame.index == 0:
            Gate.took_first.set()
            assert Gate.release.wait(QUICK)
        return frame


class Burst(Node):
    """A live source: frame 0, then (once the gate holds it) frames 1..count-1 at once."""

    type_name = "burst"
    inputs = {}

    def configure(self, caps):
        from streamreen import Caps

        return Caps(width=16, height=8, rate=30, extra={"live": True})

    def generate(self):
        frames = make_frames(10, 16, 8)
        yield frames[0]
        assert Gate.took_first.wait(QUICK)
        yield from frames[1:]
        Gate.release.set()


@pytest.mark.parametrize("policy, kept, lost", [
    ("drop-oldest", [0, 8, 9], list(range(1, 8))),
    ("drop-newest", [0, 1, 2], list(range(3, 10))),
])
def test_a_full_inbox_drops_exactly_the_frames_its_policy_names(policy, kept, lost):
    Gate.took_first.clear()
    Gate.release.clear()
    reg = default_registry().copy()
    reg.add(Gate)
    reg.add(Burst)
    graph, collected = list_graph(f"burst ! gate policy={policy} size=2 ! listsink", registry=reg)
    report, messages = run_collecting(Pipeline(graph), kinds=["dropped"])
    reason = f"queue full ({policy})"
    assert [f.index for f in collected["out"]] == kept
    assert [dict(n.drops) for n in report.nodes] == [{}, {reason: len(lost)}, {}]
    assert [(m.node, m.data) for m in messages] == [("gate0", {"reason": reason, "frame": i}) for i in lost]
    assert report.nodes[1].queue_peak == 2 and report.nodes[1].frames_in == len(kept)


class Chatty(Node):
    """Posts an info message in flush; fails on frame ``fail_at``."""

    type_name = "chatty"

    @dataclass
    class Props:
        fail_at: int = prop(-1, doc="frame that fails")

    def process(self, frame, pad):
        if frame.index == self.props.fail_at:
            raise ValueError("no")
        return frame

    def flush(self):
        self.post("info", "done here", count=3)


def test_the_bus_messages_of_a_run_in_order():
    reg = default_registry().copy()
    reg.add(Chatty)
    pipeline = Pipeline(launch_pipeline("testsrc count=4 width=16 height=8 ! chatty ! nullsink", registry=reg))
    report, messages = run_collecting(pipeline)
    assert kinds_and_senders(messages) == [("latency", None), ("info", "chatty0"), ("stats", None), ("eos", None)]
    latency, info, stats, eos = [m for m in messages if m.kind != "progress"]
    assert latency.data == {"declared_ms": 0.0, "parts": [], "max_latency_ms": None} and latency.text == "declared lookahead 0 ms"
    assert (info.text, info.data) == ("done here", {"count": 3})
    assert stats.data["report"] is report and stats.text == report.table()
    assert eos.text == "end of stream" and report.dropped == 0 and not report.interrupted


def test_the_bus_messages_of_a_failing_run_end_without_end_of_stream():
    reg = default_registry().copy()
    reg.add(Chatty)
    pipeline = Pipeline(launch_pipeline("testsrc count=4 width=16 height=8 ! chatty fail_at=2 ! nullsink", registry=reg))
    messages = []
    pipeline.bus.subscribe(messages.append)
    with pytest.raises(NodeError):
        run_pipeline(pipeline, timeout=QUICK)
    assert kinds_and_senders(messages) == [("latency", None), ("error", "chatty0"), ("stats", None)]
    error = messages[1]
    assert error.data["frame"] == 2 and error.data["during"] == "process" and "ValueError: no" in error.data["traceback"]


class Window(Node):
    """Declares a lookahead of ``frames``."""

    type_name = "window"

    @dataclass
    class Props:
        frames: int = prop(15, doc="lookahead in frames")

    def lookahead(self):
        return self.props.frames

    def process(self, frame, pad):
        return frame


@pytest.mark.parametrize("frames, budget, fits", [
    (15, 500.0, True),       # exactly the budget fits
    (15, 499.99, False),
    (30, 1000.0, True),
    (30, 999.0, False),
    (0, 0.001, True),
])
def test_the_lookahead_check_admits_a_lookahead_equal_to_the_budget(frames, budget, fits):
    reg = default_registry().copy()
    reg.add(Window)
    line = f"testsrc live=true rate=30 ! window frames={frames} ! nullsink"
    if fits:
        graph = launch_pipeline(line, registry=reg, max_latency_ms=budget)
        assert graph.lookahead_ms()[0] == pytest.approx(frames * 1000 / 30)
        assert Pipeline(graph, max_latency_ms=budget).max_latency_ms == budget
    else:
        with pytest.raises(PipelineError, match=f"declared lookahead of {frames * 1000 / 30:.0f} ms"):
            launch_pipeline(line, registry=reg, max_latency_ms=budget)


def test_a_live_pipeline_without_a_budget_gets_500_ms_and_a_file_pipeline_none():
    reg = default_registry().copy()
    reg.add(Window)
    assert Pipeline(launch_pipeline("testsrc live=true ! window frames=15 ! nullsink", registry=reg)).max_latency_ms == 500.0
    with pytest.raises(PipelineError, match="does not fit the latency budget of 500 ms"):
        Pipeline(launch_pipeline("testsrc live=true ! window frames=16 ! nullsink", registry=reg))
    assert Pipeline(launch_pipeline("testsrc ! window frames=300 ! nullsink", registry=reg)).max_latency_ms is None


def test_a_lost_end_of_stream_fails_within_a_second_naming_the_pad(monkeypatch):
    def send_to_the_first_only(self, rt):
        for downstream, pad in rt.outputs[:1]:
            downstream.inbox.put(pad, __import__("streamreen").EOS)

    monkeypatch.setattr(Pipeline, "_send_eos", send_to_the_first_only)
    start = time.monotonic()
    with pytest.raises(PipelineTimeout, match=r"cannot finish: (identity0 never got the end of stream on sink from t|"
                                              r"sbs never got the end of stream on sink_0 from queue0)"):
        run_graph("listsrc ! tee name=t ! queue ! sbs.sink_0  t. ! identity ! sbs.sink_1  sidebyside name=sbs ! listsink",
                  {"src": make_frames(5, 16, 8)})
    assert time.monotonic() - start < 5


def test_a_node_that_never_finishes_fails_at_the_deadline_naming_it(monkeypatch):
    monkeypatch.setattr("streamreen._scheduler.JOIN_TIMEOUT", 1.0)  # how long the run waits for a stuck thread
    release = threading.Event()

    class Hang(Node):
        """Hangs on its first frame until released."""

        type_name = "hang"

        def process(self, frame, pad):
            release.wait(30)
            return frame

    reg = default_registry().copy()
    reg.add(Hang)
    start = time.monotonic()
    try:
        with pytest.raises(PipelineTimeout, match=r"did not finish within 1 s; still at work: .*hang0"):
            run_graph("listsrc ! hang ! listsink", {"src": make_frames(3, 16, 8)}, registry=reg, timeout=1.0)
        # 1 s to the deadline, 1 s without a frame moving, 1 s waiting for the stuck thread
        assert time.monotonic() - start < 6
    finally:
        release.set()
    for t in threading.enumerate():
        if t.name.startswith("streamreen:"):
            t.join(2)


def test_the_progress_message_counts_what_was_done():
    pipeline = Pipeline(launch_pipeline("testsrc count=12 width=16 height=8 ! identity ! nullsink"))
    report = run_pipeline(pipeline, timeout=QUICK)
    pipeline._post_progress(time.monotonic() - 2.0)  # as the run posts it, now with the final counts
    (progress,) = pipeline.bus.dispatch()
    latencies = sorted(report.latencies[-30:])
    assert progress.kind == "progress" and progress.text == "12 frames" and progress.node is None
    assert progress.data["elapsed"] == pytest.approx(2.0, abs=0.5)
    assert {k: v for k, v in progress.data.items() if k != "elapsed"} == {
        "done": 12, "total": 12, "produced": 12, "latency_ms": 1000.0 * latencies[len(latencies) // 2],
        "dropped": 0, "live": False}


def test_the_progress_of_a_live_run_counts_its_drops():
    frames = make_frames(4, 16, 8)
    for f in frames:
        f.capture_time = time.monotonic() - 10.0
    graph, _ = list_graph("listsrc ! identity ! listsink", {"src": frames}, live=True)
    pipeline = Pipeline(graph, max_latency_ms=100, queue_size=8)
    run_pipeline(pipeline, timeout=QUICK)
    pipeline._post_progress(time.monotonic())
    (progress,) = pipeline.bus.dispatch()
    assert {k: progress.data[k] for k in ("done", "total", "produced", "latency_ms", "dropped", "live")} == {
        "done": 0, "total": 4, "produced": 4, "latency_ms": None, "dropped": 4, "live": True}


def test_a_stalled_stop_names_the_stuck_nodes_in_its_warning_data():
    release = threading.Event()

    class Stuck(Node):
        """Hangs in flush until released."""

        type_name = "stuck"

        def process(self, frame, pad):
            return frame

        def flush(self):
            release.wait(2.0)  # the run gives up on it after 0.3 s, then waits for its thread

    reg = default_registry().copy()
    reg.add(Stuck)
    pipeline = Pipeline(launch_pipeline("testsrc count=0 width=16 height=8 ! stuck ! nullsink", registry=reg), stall_timeout=0.3)
    warnings = []
    pipeline.bus.subscribe(warnings.append, kinds=["warning"])
    threading.Timer(0.2, pipeline.request_stop).start()
    try:
        report = pipeline.run()
    finally:
        release.set()
        for thread in threading.enumerate():  # the run left the stuck node's thread behind, by design
            if thread.name.startswith("streamreen:"):
                thread.join(5.0)
    assert report.interrupted and report.error is None
    assert [(w.node, w.data) for w in warnings][:1] == [(None, {"nodes": ["stuck0"]})]  # the one at work, not the sink waiting on it


class Holder(Node):
    """Holds every frame back and emits them all in flush; fails in flush on request."""

    type_name = "holder"

    @dataclass
    class Props:
        fail: bool = prop(False, doc="fail in flush")

    def start(self):
        self.held = []

    def process(self, frame, pad):
        self.held.append(frame)

    def flush(self):
        if self.props.fail:
            raise RuntimeError("cannot flush")
        return self.held


class Failing(Node):
    """A source that fails after emitting ``count`` frames."""

    type_name = "failing"
    inputs = {}

    @dataclass
    class Props:
        count: int = prop(3, doc="frames before the failure")

    def configure(self, caps):
        from streamreen import Caps

        return Caps(width=16, height=8, rate=30)

    def generate(self):
        yield from make_frames(self.props.count, 16, 8)
        raise OSError("camera unplugged")


def single_thread_registry():
    reg = default_registry().copy()
    reg.add(Holder)
    reg.add(Failing)
    return reg


def test_single_thread_mode_counts_every_node_and_pushes_what_flush_emits():
    graph, collected = list_graph("listsrc ! identity ! holder ! identity ! listsink", {"src": make_frames(5, 16, 8)},
                                  registry=single_thread_registry())
    report = Pipeline(graph, single_thread=True).run()
    assert [f.index for f in collected["out"]] == [0, 1, 2, 3, 4]
    assert [(n.frames_in, n.frames_out) for n in report.nodes] == [(0, 5), (5, 5), (5, 5), (5, 5), (5, 0)]
    assert len(report.latencies) == 5 and report.latency_ms()[2] < 10_000  # measured from each frame's birth


@pytest.mark.parametrize("single_thread", [True, False])
def test_a_failing_source_or_flush_is_reported_with_its_node_and_frame(single_thread):
    reg = single_thread_registry()
    with pytest.raises(NodeError) as failed:
        Pipeline(launch_pipeline("failing count=3 ! identity ! nullsink", registry=reg), single_thread=single_thread).run()
    assert (failed.value.node, failed.value.frame_index, str(failed.value.cause)) == ("failing0", 2, "camera unplugged")
    with pytest.raises(NodeError) as failed:
        Pipeline(launch_pipeline("testsrc count=3 ! holder fail=true ! nullsink", registry=reg), single_thread=single_thread).run()
    assert (failed.value.node, failed.value.frame_index, str(failed.value.cause)) == ("holder0", None, "cannot flush")


def test_single_thread_mode_stops_its_source_on_request():
    pipeline = Pipeline(launch_pipeline("testsrc count=0 width=16 height=8 ! identity ! nullsink"), single_thread=True)
    original = pipeline._runtimes["identity0"].node.process

    def process(frame, pad):
        if frame.index == 4:
            pipeline.request_stop()
        return original(frame, pad)

    pipeline._runtimes["identity0"].node.process = process
    report = pipeline.run()
    assert report.interrupted and [(n.frames_in, n.frames_out) for n in report.nodes] == [(0, 5), (5, 5), (5, 0)]
