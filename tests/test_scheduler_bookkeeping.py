"""The scheduler's bookkeeping, asserted exactly: drops per node and reason, the bus
messages of a run, the boundaries of the latency checks, and the test deadline."""

import json
import threading
import time
from dataclasses import dataclass

import pytest

from streamreen import Node, NodeError, Pipeline, PipelineError, default_registry, launch_pipeline, prop
from streamreen._record import Recording, digest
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


class Keep(Node):
    """A sink that keeps every frame (a recording's graph is rebuilt from the registry)."""

    type_name = "keep"
    outputs = {}
    got: list = []

    def process(self, frame, pad):
        Keep.got.append(frame)


def test_a_recorded_run_writes_its_source_frames_drops_and_sink_digests_and_replays_them(tmp_path):
    Gate.took_first.clear()
    Gate.release.clear()
    Keep.got = []
    reg = default_registry().copy()
    for cls in (Gate, Burst, Keep):
        reg.add(cls)
    run_pipeline(Pipeline(launch_pipeline("burst ! gate policy=drop-oldest size=2 ! keep", registry=reg), record=str(tmp_path / "rec")),
                 timeout=QUICK)
    kept, Keep.got = Keep.got, []
    assert [f.index for f in kept] == [0, 8, 9]
    lines = {name: [json.loads(x) for x in (tmp_path / "rec" / name).read_text().splitlines()]
             for name in ("burst0.jsonl", "decisions.jsonl", "outputs.jsonl")}
    assert [row["index"] for row in lines["burst0.jsonl"]] == list(range(10))
    assert (tmp_path / "rec" / "burst0.frames").stat().st_size == 10 * 16 * 8 * 3
    assert lines["decisions.jsonl"] == [
        {"node": "gate0", "pad": "sink", "frame": i, "reason": "queue full (drop-oldest)"} for i in range(1, 8)]
    assert lines["outputs.jsonl"] == [{"node": "keep0", "frame": f.index, "sha1": digest(f.image)} for f in kept]

    recording = Recording(tmp_path / "rec")
    pipeline = Pipeline(recording.graph(reg), replay=recording)
    report, messages = run_collecting(pipeline, kinds=["info", "warning"])
    assert [(f.index, f.image.tobytes()) for f in Keep.got] == [(f.index, f.image.tobytes()) for f in kept]
    assert [dict(n.drops) for n in report.nodes] == [{}, {"recorded: queue full": 7}, {}]
    assert pipeline.replay_differs is None
    assert [(m.kind, m.text) for m in messages] == [("info", "replay: the 3 frames at the sinks are the recorded ones, bit for bit")]


def test_latency_runs_from_the_capture_time_when_a_frame_has_one_else_from_its_emission():
    captured = make_frames(3, 16, 8)
    for f in captured:
        f.capture_time = time.monotonic() - 5.0
    for frames, low, high in ((captured, 5.0, 6.0), (make_frames(3, 16, 8), 0.0, 1.0)):
        graph, _ = list_graph("listsrc ! identity ! listsink", {"src": frames})
        report = run_pipeline(Pipeline(graph), timeout=QUICK)
        assert len(report.latencies) == 3 and all(low <= t < high for t in report.latencies), report.latencies


def test_a_frame_keeps_the_birth_time_it_comes_with():
    frames = make_frames(3, 16, 8)
    for f in frames:
        f.born = time.monotonic() - 3.0  # made by an earlier stage, say
    graph, _ = list_graph("listsrc ! listsink", {"src": frames})
    report = run_pipeline(Pipeline(graph), timeout=QUICK)
    assert all(3.0 <= t < 4.0 for t in report.latencies), report.latencies


def test_the_time_per_frame_is_the_time_inside_process():
    report = run_pipeline(Pipeline(launch_pipeline("testsrc count=3 width=16 height=8 ! identity sleep=20 ! nullsink")),
                          timeout=QUICK)
    times = report.nodes[1].times
    assert len(times) == 3 and all(0.02 <= t < 0.5 for t in times), times


class Unplug(Node):
    """A source that emits three frames, then fails when stopped."""

    type_name = "unplug"
    inputs = {}

    def configure(self, caps):
        from streamreen import Caps

        return Caps(width=16, height=8, rate=30)

    def generate(self):
        yield from make_frames(3, 16, 8)

    def stop(self):
        raise OSError("device busy")


def test_a_failure_in_stop_names_no_frame_and_is_posted_with_its_traceback():
    reg = default_registry().copy()
    reg.add(Unplug)
    pipeline = Pipeline(launch_pipeline("unplug ! nullsink", registry=reg))
    messages = []
    pipeline.bus.subscribe(messages.append, kinds=["error"])
    with pytest.raises(NodeError) as failed:
        run_pipeline(pipeline, timeout=QUICK)
    assert (failed.value.node, failed.value.frame_index, str(failed.value.cause)) == ("unplug0", None, "device busy")
    (error,) = messages
    assert (error.node, error.text, error.data["frame"], error.data["during"]) == ("unplug0", str(failed.value), None, "stop")
    tb = error.data["traceback"]
    assert tb == failed.value.traceback
    assert tb.startswith("Traceback (most recent call last):\n  File ") and tb.endswith("OSError: device busy\n")
    assert failed.value.report.nodes[0].frames_out == 3


class Twice(Node):
    """Fails on frame 1, and again when stopped, with another type and the same words."""

    type_name = "twice"

    def process(self, frame, pad):
        if frame.index == 1:
            raise ValueError("broken")
        return frame

    def stop(self):
        raise RuntimeError("broken")


def test_a_node_failing_again_with_another_type_is_reported_again():
    reg = default_registry().copy()
    reg.add(Twice)
    pipeline = Pipeline(launch_pipeline("testsrc count=4 width=16 height=8 ! twice ! nullsink", registry=reg))
    messages = []
    pipeline.bus.subscribe(messages.append, kinds=["error"])
    with pytest.raises(NodeError) as failed:
        run_pipeline(pipeline, timeout=QUICK)
    assert type(failed.value.cause) is ValueError and failed.value.frame_index == 1
    assert [(m.node, m.data["during"], m.data["frame"], m.data["traceback"].splitlines()[-1]) for m in messages] == [
        ("twice0", "process", 1, "ValueError: broken"), ("twice0", "stop", None, "RuntimeError: broken")]


class Stuck(Node):
    """Hangs in process until ``Stuck.release`` (at most 8 s)."""

    type_name = "stuck"
    release = threading.Event()
    stopped: list[str] = []

    def process(self, frame, pad):
        Stuck.release.wait(8.0)
        return frame

    def stop(self):
        Stuck.stopped.append(self.name)


class LateFailure(Node):
    """Fails in process once ``LateFailure.go`` is set."""

    type_name = "latefailure"
    go = threading.Event()

    def process(self, frame, pad):
        LateFailure.go.wait(8.0)
        raise ValueError("late failure")


def stuck_registry():
    Stuck.release.clear()
    Stuck.stopped = []
    LateFailure.go.clear()
    reg = default_registry().copy()
    reg.add(Stuck)
    reg.add(LateFailure)
    return reg


def leave_the_stuck_threads():
    Stuck.release.set()
    LateFailure.go.set()
    for thread in threading.enumerate():
        if thread.name.startswith("streamreen:"):
            thread.join(5.0)


def test_an_abort_leaves_the_nodes_still_at_work_after_the_grace_even_when_the_stall_rule_closes_again():
    graph, _ = list_graph("listsrc ! tee name=t ! stuck ! listsink key=a  t. ! stuck ! listsink key=b",
                          {"src": make_frames(1, 16, 8)}, registry=stuck_registry())
    pipeline = Pipeline(graph, stall_timeout=0.3)
    warnings = []
    pipeline.bus.subscribe(warnings.append, kinds=["warning"])
    pipeline.bus.subscribe(lambda m: pipeline.abort() if not pipeline.interrupted else None, kinds=["progress"])
    start = time.monotonic()
    try:
        report = pipeline.run(progress_interval=0.1)  # aborted from the first progress message, in this thread
        took = time.monotonic() - start
        stopped = list(Stuck.stopped)  # the nodes left behind are not stopped
    finally:
        leave_the_stuck_threads()
    assert report.interrupted and 1.0 <= took < 3.0 and stopped == []
    assert [(w.node, w.text, w.data) for w in warnings] == [
        (None, "no frame moved for 0.3 s after the stop; leaving without stuck0, stuck1", {"nodes": ["stuck0", "stuck1"]})]


def test_a_failure_after_an_abort_does_not_put_off_leaving_the_nodes_still_at_work():
    graph, _ = list_graph("listsrc ! tee name=t ! stuck ! listsink key=a  t. ! latefailure ! listsink key=b",
                          {"src": make_frames(1, 16, 8)}, registry=stuck_registry())
    pipeline = Pipeline(graph, stall_timeout=6.0)  # a failure alone would give the nodes 6 s

    def abort_then_fail():
        pipeline.abort()
        LateFailure.go.set()

    threading.Timer(0.2, abort_then_fail).start()
    warnings = []
    pipeline.bus.subscribe(warnings.append, kinds=["warning"])
    start = time.monotonic()
    try:
        with pytest.raises(NodeError, match="late failure"):
            pipeline.run()
        took = time.monotonic() - start
    finally:
        leave_the_stuck_threads()
    assert 1.0 <= took < 3.5
    assert [w.text for w in warnings] == ["still at work 1 s after the abort; leaving without stuck0"]


def test_a_stop_waits_for_a_drain_longer_than_the_stall_timeout_while_frames_move():
    pipeline = Pipeline(launch_pipeline("testsrc count=0 width=16 height=8 ! identity sleep=100 ! nullsink"), stall_timeout=0.4)
    warnings = []
    pipeline.bus.subscribe(warnings.append, kinds=["warning"])
    threading.Timer(0.3, pipeline.request_stop).start()
    report = run_pipeline(pipeline, timeout=QUICK)
    # about 5 frames queued or in hand at the stop: 0.5 s of draining, a frame every 0.1 s
    assert report.interrupted and warnings == []
    assert report.nodes[2].frames_in == report.nodes[1].frames_out == report.nodes[1].frames_in == report.nodes[0].frames_out


def test_a_node_slower_than_the_stall_timeout_is_not_given_up_without_a_stop():
    pipeline = Pipeline(launch_pipeline("testsrc count=2 width=16 height=8 ! identity sleep=350 ! nullsink"), stall_timeout=0.2)
    report = run_pipeline(pipeline, timeout=QUICK)
    assert not report.interrupted and report.nodes[2].frames_in == 2


def test_a_subscriber_may_ask_for_every_kind_but_no_unknown_one():
    from streamreen._bus import MESSAGE_KINDS, Bus, Message

    bus = Bus()
    got = []
    bus.subscribe(got.append, kinds=MESSAGE_KINDS)
    for kind in MESSAGE_KINDS:
        bus.post(Message(kind, kind))
    bus.dispatch()
    assert [m.kind for m in got] == list(MESSAGE_KINDS)
    with pytest.raises(ValueError) as refused:
        bus.subscribe(got.append, kinds=["error", "eos", "bogus", "debug"])
    assert str(refused.value) == (
        "unknown message kinds ['bogus', 'debug']; expected "
        "('error', 'warning', 'info', 'eos', 'latency', 'dropped', 'progress', 'stats')")


def test_the_progress_of_two_sources_has_no_total_and_the_median_of_the_last_30_latencies():
    graph, _ = list_graph("listsrc key=a ! s.sink_0  listsrc key=b ! s.sink_1  sidebyside name=s ! listsink",
                          {"a": make_frames(40, 16, 8), "b": make_frames(40, 16, 8, seed=1)})
    pipeline = Pipeline(graph)
    report = run_pipeline(pipeline, timeout=QUICK)
    pipeline._post_progress(time.monotonic())
    (progress,) = pipeline.bus.dispatch()
    assert len(report.latencies) == 40
    assert {k: progress.data[k] for k in ("done", "total", "produced", "latency_ms", "dropped", "live")} == {
        "done": 40, "total": None, "produced": 80, "latency_ms": 1000.0 * sorted(report.latencies[-30:])[15],
        "dropped": 0, "live": False}


def test_single_thread_mode_reports_the_exception_a_node_raised_in_process():
    reg = default_registry().copy()
    reg.add(Chatty)
    with pytest.raises(NodeError) as failed:
        Pipeline(launch_pipeline("testsrc count=4 width=16 height=8 ! chatty fail_at=2 ! nullsink", registry=reg),
                 single_thread=True).run()
    assert (failed.value.node, failed.value.frame_index, type(failed.value.cause), str(failed.value.cause)) == (
        "chatty0", 2, ValueError, "no")


@pytest.mark.parametrize("single_thread", [True, False])
def test_a_stopped_run_still_flushes_every_node(single_thread):
    graph, collected = list_graph("listsrc ! identity ! holder ! listsink", {"src": make_frames(20, 16, 8)},
                                  registry=single_thread_registry())
    pipeline = Pipeline(graph, single_thread=single_thread, stall_timeout=2.0)
    identity = pipeline._runtimes["identity0"].node
    original = identity.process

    def process(frame, pad):
        if frame.index == 2:
            pipeline.request_stop()
        return original(frame, pad)

    identity.process = process
    report = run_pipeline(pipeline, timeout=QUICK)
    held = report.nodes[2].frames_in
    assert report.interrupted and 3 <= held < 20
    assert [f.index for f in collected["out"]] == list(range(held))  # what the holder held, emitted in its flush


class Camera(Node):
    """A live source that never ends by itself and notes when its generator is closed."""

    type_name = "camera"
    inputs = {}
    closed: list[str] = []

    def configure(self, caps):
        from streamreen import Caps

        return Caps(width=16, height=8, rate=30, extra={"live": True})

    def generate(self):
        self.frames = self._frames()  # kept, so only an explicit close runs its finally
        return self.frames

    def _frames(self):
        try:
            i = 0
            while True:
                frame = make_frames(1, 16, 8)[0]
                frame.index = frame.pts = i
                yield frame
                i += 1
                time.sleep(0.005)
        finally:
            Camera.closed.append("closed")


def test_a_stopped_source_closes_its_generator_before_the_end_of_stream():
    Camera.closed = []
    reg = default_registry().copy()
    reg.add(Camera)
    pipeline = Pipeline(launch_pipeline("camera ! nullsink", registry=reg), stall_timeout=2.0)
    threading.Timer(0.2, pipeline.request_stop).start()
    start = time.monotonic()
    report = run_pipeline(pipeline, timeout=QUICK)
    assert time.monotonic() - start < 1.5  # the sink got the end of stream: the stall rule did not end the run
    sink = report.nodes[1]
    assert report.interrupted and Camera.closed == ["closed"] and sink.frames_in + sink.dropped == report.nodes[0].frames_out > 0


def test_the_stats_table_and_figures_of_a_report_exactly():
    from collections import Counter

    from streamreen._stats import NodeStats, RunReport

    src = NodeStats("src", "testsrc", 0, 4)
    slow = NodeStats("slow", "identity", 4, 3, Counter({"late": 1}), [0.001, 0.002, 0.003, 0.010], 2)
    out = NodeStats("out", "nullsink", 3, 0, Counter({"queue full (drop-oldest)": 2, "late": 1}), [0.0005] * 3, 1)
    report = RunReport([src, slow, out], [0.010, 0.020, 0.030, 0.100], 1.5, declared_latency_ms=33.3)
    assert src.time_ms() == (0.0, 0.0) and slow.time_ms() == pytest.approx((4.0, 8.95)) and out.time_ms() == pytest.approx((0.5, 0.5))
    assert report.latency_ms() == pytest.approx((25.0, 89.5, 100.0)) and RunReport([], [], 0.0).latency_ms() == (0.0, 0.0, 0.0)
    assert (src.dropped, slow.dropped, out.dropped, report.dropped) == (0, 1, 3, 4)
    assert report.table().splitlines() == [
        "node             type              in     out  drops  mean ms   p95 ms queue",
        "----------------------------------------------------------------------------",
        "src              testsrc            0       4      0     0.00     0.00     0",
        "slow             identity           4       3      1     4.00     8.95     2",
        "out              nullsink           3       0      3     0.50     0.50     1",
        "end-to-end latency: p50 25.0 ms, p95 89.5 ms, max 100.0 ms over 4 frames; declared lookahead 33 ms",
        "drops: out: late x1, out: queue full (drop-oldest) x2, slow: late x1",
    ]
    assert RunReport([src], [], 0.0).table().splitlines()[-1] == (
        "end-to-end latency: p50 0.0 ms, p95 0.0 ms, max 0.0 ms over 0 frames; declared lookahead 0 ms")
    assert (report.interrupted, report.error, RunReport([], [], 0.0).declared_latency_ms) == (False, None, 0.0)


def test_a_recorded_run_writes_each_late_drop_with_its_node_and_pad(tmp_path):
    frames = make_frames(4, 16, 8)
    for f in frames:
        f.capture_time = time.monotonic() - (10.0 if f.index % 2 else 0.0)  # the odd ones captured long ago
    graph, collected = list_graph("listsrc ! identity ! listsink", {"src": frames}, live=True)
    run_pipeline(Pipeline(graph, max_latency_ms=5000, queue_size=8, record=str(tmp_path / "rec")), timeout=QUICK)
    assert [f.index for f in collected["out"]] == [0, 2]
    decisions = [json.loads(x) for x in (tmp_path / "rec" / "decisions.jsonl").read_text().splitlines()]
    assert decisions == [{"node": "identity0", "pad": "sink", "frame": i, "reason": "late"} for i in (1, 3)]
    assert Recording(tmp_path / "rec").run["budget_ms"] == 5000


def test_the_report_carries_the_declared_lookahead():
    reg = default_registry().copy()
    reg.add(Window)
    report = run_pipeline(Pipeline(launch_pipeline("testsrc count=2 width=16 height=8 rate=30 ! window frames=15 ! nullsink",
                                                   registry=reg)), timeout=QUICK)
    assert report.declared_latency_ms == pytest.approx(500.0)
    assert report.table().splitlines()[-1].endswith("; declared lookahead 500 ms")


def test_a_record_of_timings_keeps_the_most_recent_within_twice_its_bound():
    from streamreen._stats import keep_recent

    values: list[float] = []
    for k in range(1000):
        keep_recent(values, float(k), kept=10)
        assert len(values) <= 20
    assert values[-1] == 999.0 and values == [float(k) for k in range(1000 - len(values), 1000)] and len(values) >= 10


def test_a_frame_that_cannot_reach_the_output_in_time_is_dropped_where_it_comes_in():
    """80 ms of work after the first node, against a 60 ms budget: every frame would be late
    at the sink. Once the first frames have shown it, the first node drops them ("late
    (expected)") and the slow node is spared them, but for one a second that is let through
    to time the way again."""
    graph = launch_pipeline("testsrc live=true count=60 width=16 height=8 ! identity name=first "
                            "! identity name=slow sleep=80 ! nullsink name=out")
    report = run_pipeline(Pipeline(graph, max_latency_ms=60), timeout=QUICK)
    first, slow, out = (next(n for n in report.nodes if n.name == name) for name in ("first", "slow", "out"))
    assert first.drops["late (expected)"] >= 40, report.table()
    assert slow.frames_in <= 10, report.table()  # the first frames, and about one a second after them
    assert out.frames_out == 0 and out.drops["late"] == slow.frames_out


def test_frames_that_reach_the_output_in_time_are_not_dropped_for_what_is_expected():
    graph = launch_pipeline("testsrc live=true count=30 width=16 height=8 ! identity name=first ! identity sleep=10 ! nullsink")
    report = run_pipeline(Pipeline(graph, max_latency_ms=500), timeout=QUICK)
    assert report.dropped == 0, report.table()
    assert len(report.latencies) == 30
