"""The scheduler around the frames: the order of the lifecycle calls, the warnings a run
starts with, how every link is wired, the progress it posts, and how it waits for the
threads at the end."""

import threading
import time
from dataclasses import dataclass

import pytest

from streamreen import Caps, Node, NodeError, Pipeline, PipelineError, default_registry, launch_pipeline, load_pipeline, prop
from streamreen._bus import Bus, Message
from streamreen.testing import list_graph, make_frames, run_pipeline

QUICK = 10.0  # seconds any pipeline here may take


class Tracer(Node):
    """Notes every lifecycle call in ``Tracer.calls``."""

    type_name = "tracer"
    calls: list[tuple[str, str]] = []

    def prepare(self, run):
        Tracer.calls.append((self.name, "prepare"))

    def start(self):
        Tracer.calls.append((self.name, "start"))

    def process(self, frame, pad):
        return frame

    def flush(self):
        Tracer.calls.append((self.name, "flush"))

    def stop(self):
        Tracer.calls.append((self.name, "stop"))


class Mix(Node):
    """Two fixed input pads, ``a`` and ``b``."""

    type_name = "mix"
    inputs = {"a": Caps(), "b": Caps()}

    def configure(self, caps):
        return caps["a"]

    def process(self, frame, pad):
        return frame


def registry():
    reg = default_registry().copy()
    reg.add(Tracer)
    reg.add(Mix)
    return reg


@pytest.mark.parametrize("single_thread", [False, True])
def test_nodes_prepare_and_start_in_order_flush_in_order_and_stop_in_reverse(single_thread):
    Tracer.calls = []
    pipeline = Pipeline(launch_pipeline("testsrc count=3 width=16 height=8 ! tracer ! tracer ! nullsink", registry=registry()),
                        single_thread=single_thread)
    report = run_pipeline(pipeline, timeout=QUICK)
    assert Tracer.calls == [("tracer0", "prepare"), ("tracer0", "start"), ("tracer1", "prepare"), ("tracer1", "start"),
                            ("tracer0", "flush"), ("tracer1", "flush"), ("tracer1", "stop"), ("tracer0", "stop")]
    assert [(n.frames_in, n.frames_out) for n in report.nodes] == [(0, 3), (3, 3), (3, 3), (3, 0)]


@pytest.mark.parametrize("line, warnings", [
    ("testsrc count=2 width=16 height=8 ! nullsink  identity",
     [("identity0", "input pad 'sink' is not linked: this node gets no frames and does not run")]),
    ("testsrc count=2 width=16 height=8 ! nullsink  identity ! nullsink",
     [("identity0", "input pad 'sink' is not linked: this node gets no frames and does not run, nor does 'nullsink1' after it")]),
    ("testsrc count=2 width=16 height=8 ! nullsink  identity ! identity ! nullsink",
     [("identity0", "input pad 'sink' is not linked: this node gets no frames and does not run, "
                    "nor do the 2 after it (identity1, nullsink1)")]),
    ("testsrc count=2 width=16 height=8 ! m.a  mix name=m ! nullsink  testsrc count=2 width=16 height=8 ! nullsink",
     [("m", "input pad 'b' is not linked: this node gets no frames and does not run, nor does 'nullsink0' after it"),
      ("testsrc0", "output pad 'src' feeds only nodes that do not run (m): its frames go nowhere")]),
    ("testsrc count=2 width=16 height=8 ! tee name=t ! m.a  t. ! n.a  mix name=m ! nullsink  mix name=n ! nullsink  "
     "testsrc count=2 width=16 height=8 ! nullsink",
     [("m", "input pad 'b' is not linked: this node gets no frames and does not run, nor does 'nullsink0' after it"),
      ("n", "input pad 'b' is not linked: this node gets no frames and does not run, nor does 'nullsink1' after it"),
      ("t", "output pad 'src_%u' feeds only nodes that do not run (m, n): its frames go nowhere")]),
])
def test_a_run_starts_with_one_warning_per_idle_chain_and_per_output_going_nowhere(line, warnings):
    pipeline = Pipeline(launch_pipeline(line, registry=registry()))
    messages = []
    pipeline.bus.subscribe(messages.append, kinds=["warning"])
    report = run_pipeline(pipeline, timeout=QUICK)
    assert [(m.node, m.text) for m in messages] == warnings
    assert report.nodes[-1].frames_in == 2 and not report.interrupted and pipeline.replay_differs is None


def limits(pipeline):
    return {name: rt.inbox._limits for name, rt in pipeline._runtimes.items() if rt.inbox is not None}


@dataclass
class SmallProps:
    size: int = prop(3, doc="inbox size")


class Small(Node):
    """Asks for a small drop-newest inbox."""

    type_name = "small"
    Props = SmallProps

    def inbox_policy(self):
        return "drop-newest", self.props.size

    def process(self, frame, pad):
        return frame


def test_every_link_is_wired_with_its_policy_and_size(tmp_path):
    reg = registry()
    reg.add(Small)
    file_run = Pipeline(launch_pipeline("testsrc ! identity ! small ! nullsink", registry=reg))
    assert (file_run.live, file_run.queue_size) == (False, 4)
    assert limits(file_run) == {"identity0": {"sink": ("block", 4)}, "small0": {"sink": ("drop-newest", 3)},
                                "nullsink0": {"sink": ("block", 4)}}
    live_run = Pipeline(launch_pipeline("testsrc live=true ! identity ! nullsink  testsrc live=true ! small size=1 ! nullsink",
                                        registry=reg))
    assert (live_run.live, live_run.queue_size) == (True, 2)
    assert limits(live_run) == {"identity0": {"sink": ("drop-oldest", 2)}, "nullsink0": {"sink": ("block", 2)},
                                "small0": {"sink": ("drop-newest", 1)}, "nullsink1": {"sink": ("block", 2)}}
    sized = Pipeline(launch_pipeline("testsrc live=true ! identity ! nullsink", registry=reg), queue_size=1)
    assert limits(sized) == {"identity0": {"sink": ("drop-oldest", 1)}, "nullsink0": {"sink": ("block", 1)}}
    path = tmp_path / "p.yaml"
    path.write_text("nodes:\n  src: {type: testsrc, live: true}\n  mid: {type: identity}\n  out: {type: nullsink}\n"
                    "links:\n  - {from: src, to: mid, policy: drop-newest, size: 7}\n  - {from: mid, to: out, size: 5}\n")
    assert limits(Pipeline(load_pipeline(path, registry=reg))) == {"mid": {"sink": ("drop-newest", 7)}, "out": {"sink": ("block", 5)}}


def test_a_replay_wires_every_link_to_block():
    class NoDrops:
        def dropped(self, node, pad, index, late):
            return False

        def compare(self, outputs):
            return None

    reg = registry()
    reg.add(Small)
    pipeline = Pipeline(launch_pipeline("testsrc live=true ! small size=1 ! nullsink", registry=reg), replay=NoDrops())
    assert limits(pipeline) == {"small0": {"sink": ("block", 1)}, "nullsink0": {"sink": ("block", 2)}}


def test_a_pipeline_refuses_a_recording_without_a_live_source_in_these_words(tmp_path):
    with pytest.raises(PipelineError) as refused:
        Pipeline(launch_pipeline("testsrc count=2 ! nullsink"), record=str(tmp_path / "rec"))
    assert str(refused.value) == ("<launch>: record= records a live run, and this pipeline has no live source "
                                  "(a file run is the same every time)")
    assert not (tmp_path / "rec").exists()
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(PipelineError) as refused:  # when the pipeline is made, not when it runs
        Pipeline(launch_pipeline("testsrc live=true count=2 ! nullsink"), record=str(tmp_path / "full"))
    assert str(refused.value) == f"record folder {tmp_path / 'full'} is not empty; give a new folder for the recording"


def test_a_run_posts_progress_at_every_interval_and_not_before():
    pipeline = Pipeline(launch_pipeline("testsrc count=12 width=16 height=8 ! identity sleep=30 ! nullsink"))
    progress = []
    pipeline.bus.subscribe(progress.append, kinds=["progress"])
    report = pipeline.run(progress_interval=0.1)
    # 12 frames of 30 ms: about 0.36 s, a message every 0.1 s
    assert 2 <= len(progress) <= int(report.elapsed / 0.1) + 1, (len(progress), report.elapsed)
    assert [m.data["done"] for m in progress] == sorted(m.data["done"] for m in progress)
    assert all(m.data["total"] == 12 and m.text == f"{m.data['done']} frames" for m in progress)
    gaps = [b.time - a.time for a, b in zip(progress, progress[1:])]
    assert all(0.05 <= g < 0.3 for g in gaps), gaps
    quiet = Pipeline(launch_pipeline("testsrc count=3 width=16 height=8 ! nullsink"))
    got = []
    quiet.bus.subscribe(got.append, kinds=["progress"])
    quiet.run(progress_interval=30.0)
    assert got == []


class SlowExit(threading.Event):
    """A thread's 'work done' flag whose thread then takes ``delay`` s to exit, as one
    tearing down a native library does."""

    def __init__(self, delay):
        super().__init__()
        self.delay = delay

    def set(self):
        super().set()
        if threading.current_thread() is not threading.main_thread():
            time.sleep(self.delay)


def test_a_thread_that_does_not_exit_in_time_is_left_behind_with_a_warning(monkeypatch):
    monkeypatch.setattr("streamreen._scheduler.JOIN_TIMEOUT", 0.6)
    pipeline = Pipeline(launch_pipeline("testsrc count=2 width=16 height=8 ! identity ! nullsink"))
    pipeline._runtimes["identity0"].finished = SlowExit(1.0)
    warnings = []
    pipeline.bus.subscribe(warnings.append, kinds=["warning"])
    start = time.monotonic()
    report = pipeline.run()
    took = time.monotonic() - start
    assert [(w.node, w.text) for w in warnings] == [
        ("identity0", "node 'identity0' finished, but its thread did not exit within 1 s; left behind")]
    assert 0.6 <= took < 1.4 and report.nodes[2].frames_in == 2
    pipeline._runtimes["identity0"].thread.join(3.0)


def test_a_thread_that_exits_a_little_late_is_waited_for():
    pipeline = Pipeline(launch_pipeline("testsrc count=2 width=16 height=8 ! identity ! nullsink"))
    pipeline._runtimes["identity0"].finished = SlowExit(0.3)
    warnings = []
    pipeline.bus.subscribe(warnings.append, kinds=["warning"])
    pipeline.run()
    assert warnings == [] and not pipeline._runtimes["identity0"].thread.is_alive()


def test_a_recording_cut_short_is_said_at_the_end_of_the_run(tmp_path, monkeypatch):
    from streamreen import _scheduler

    class FullDisk(_scheduler.Recorder):
        def close(self):
            super().close()
            self.error = OSError(28, "No space left on device")

    monkeypatch.setattr(_scheduler, "Recorder", FullDisk)
    folder = tmp_path / "rec"
    pipeline = Pipeline(launch_pipeline("testsrc live=true count=3 width=16 height=8 ! nullsink"), record=str(folder))
    warnings = []
    pipeline.bus.subscribe(warnings.append, kinds=["warning"])
    pipeline.run()
    assert [(w.node, w.text) for w in warnings] == [
        (None, f"the recording in {folder} is cut short: [Errno 28] No space left on device")]


def test_the_report_of_a_failed_run_carries_the_error_and_is_not_interrupted():
    with pytest.raises(NodeError) as failed:
        Pipeline(launch_pipeline("testsrc count=5 width=16 height=8 ! identity error_after=2 ! nullsink")).run()
    report = failed.value.report
    assert report.error is failed.value and not report.interrupted
    assert [(n.name, n.frames_in, n.frames_out) for n in report.nodes][1][:2] == ("identity0", 3)


def test_the_live_stats_fill_in_each_inbox_peak():
    pipeline = Pipeline(launch_pipeline("testsrc count=3 width=16 height=8 ! identity ! nullsink"))
    assert [(s.name, s.queue_peak) for s in pipeline.stats()] == [("testsrc0", 0), ("identity0", 0), ("nullsink0", 0)]
    pipeline._runtimes["identity0"].inbox.put("sink", make_frames(1, 16, 8)[0])
    assert [s.queue_peak for s in pipeline.stats()] == [0, 1, 0]


def test_the_bus_delivers_what_is_queued_to_the_subscribers_of_its_kind_and_returns_it():
    bus = Bus()
    everything, warnings = [], []
    bus.subscribe(everything.append)
    bus.subscribe(warnings.append, kinds=["warning"])
    assert bus.dispatch() == []
    first, second = Message("info", "one", "a", {"k": 1}), Message("warning", "two")
    bus.post(first)
    bus.post(second)
    assert bus.dispatch() == [first, second] and everything == [first, second] and warnings == [second]
    assert bus.dispatch() == [] and (second.node, second.data) == (None, {})
    late = Message("eos", "three")
    threading.Timer(0.05, bus.post, (late,)).start()
    start = time.monotonic()
    assert bus.dispatch(timeout=2.0) == [late] and time.monotonic() - start < 1.0
    start = time.monotonic()
    assert bus.dispatch(timeout=0.1) == [] and 0.09 <= time.monotonic() - start < 1.0


def test_a_pipeline_whose_every_node_is_idle_runs_no_node_and_counts_nothing():
    pipeline = Pipeline(launch_pipeline("identity ! nullsink"))
    assert pipeline.figures() == {"elapsed": 0.0, "produced": 0, "done": 0, "nodes": [], "latency_ms": None}
    messages = []
    pipeline.bus.subscribe(messages.append)
    report = run_pipeline(pipeline, timeout=QUICK)
    assert report.nodes == [] and not report.interrupted
    assert [(m.kind, m.node) for m in messages if m.kind != "progress"] == [
        ("latency", None), ("warning", "identity0"), ("stats", None), ("eos", None)]
    assert {k: v for k, v in pipeline.figures().items() if k != "elapsed"} == {
        "produced": 0, "done": 0, "nodes": [], "latency_ms": None}
    pipeline._post_progress(time.monotonic())
    (progress,) = pipeline.bus.dispatch()
    assert {k: v for k, v in progress.data.items() if k != "elapsed"} == {
        "done": 0, "total": None, "produced": 0, "latency_ms": None, "dropped": 0, "live": False}


def test_a_pipeline_runs_once_and_says_so():
    pipeline = Pipeline(launch_pipeline("testsrc count=1 width=16 height=8 ! nullsink"))
    pipeline.run()
    with pytest.raises(RuntimeError) as refused:
        pipeline.run()
    assert str(refused.value) == "a Pipeline runs once; load it again to run again"


class Where(Node):
    """Notes the thread each frame is processed in."""

    type_name = "where"
    threads: list[tuple[str, bool]] = []

    def process(self, frame, pad):
        Where.threads.append((threading.current_thread().name, threading.current_thread().daemon))
        return frame


def test_every_node_runs_in_a_daemon_thread_named_after_it():
    Where.threads = []
    reg = registry()
    reg.add(Where)
    run_pipeline(Pipeline(launch_pipeline("testsrc count=2 width=16 height=8 ! where name=w ! nullsink", registry=reg)),
                 timeout=QUICK)
    assert Where.threads == [("streamreen:w", True), ("streamreen:w", True)]


def test_a_run_posts_progress_every_half_second_unless_told_otherwise():
    pipeline = Pipeline(launch_pipeline("testsrc count=9 width=16 height=8 ! identity sleep=80 ! nullsink"))
    progress = []
    pipeline.bus.subscribe(progress.append, kinds=["progress"])
    start = time.monotonic()
    report = pipeline.run()
    assert report.elapsed > 0.7 and 1 <= len(progress) <= int(report.elapsed / 0.5) + 1
    assert 0.45 <= progress[0].time - start < 0.9


class Refuses(Node):
    """Fails in prepare or in start, as its ``step`` property says."""

    type_name = "refuses"

    @dataclass
    class Props:
        step: str = prop("start", doc="prepare or start")

    def prepare(self, run):
        if self.props.step == "prepare":
            raise OSError("cannot make the model")

    def start(self):
        if self.props.step == "start":
            raise OSError("cannot open the model")

    def process(self, frame, pad):
        return frame


@pytest.mark.parametrize("step, words", [("prepare", "cannot make the model"), ("start", "cannot open the model")])
def test_a_failure_before_the_first_frame_says_in_which_step(step, words):
    reg = registry()
    reg.add(Refuses)
    pipeline = Pipeline(launch_pipeline(f"testsrc count=2 width=16 height=8 ! refuses step={step} ! nullsink", registry=reg))
    errors = []
    pipeline.bus.subscribe(errors.append, kinds=["error"])
    with pytest.raises(NodeError) as failed:
        pipeline.run()
    assert (failed.value.node, failed.value.frame_index, str(failed.value.cause)) == ("refuses0", None, words)
    assert [(m.node, m.data["during"], m.data["frame"]) for m in errors] == [("refuses0", step, None)]


def test_dispatching_an_empty_bus_does_not_wait_unless_asked():
    bus = Bus()
    t0 = time.monotonic()
    assert bus.dispatch() == []
    assert time.monotonic() - t0 < 0.2
    t0 = time.monotonic()
    assert bus.dispatch(timeout=0.3) == []
    assert time.monotonic() - t0 >= 0.25


class Wide(Node):
    """Declares 400 ms of lookahead (12 frames at 30 fps)."""

    type_name = "wide"

    def lookahead(self):
        return 12

    def process(self, frame, pad):
        return frame


def test_a_budget_too_small_for_a_pipeline_file_names_the_file(tmp_path):
    reg = registry()
    reg.add(Wide)
    path = tmp_path / "live.yaml"
    path.write_text("nodes:\n  src: {type: testsrc, live: true, rate: 30}\n  w: {type: wide}\n  out: {type: nullsink}\n"
                    "links:\n  - {from: src, to: w}\n  - {from: w, to: out}\n")
    graph = load_pipeline(path, registry=reg, max_latency_ms=1000)
    with pytest.raises(PipelineError) as refused:
        Pipeline(graph, max_latency_ms=300)
    [problem] = refused.value.problems
    assert problem.file == str(path) and "does not fit the latency budget of 300 ms" in problem.message


class Reader(Node):
    """Keeps the store its pipeline gave it."""

    type_name = "reader"
    seen: list = []

    def start(self):
        Reader.seen.append(self.shared)

    def process(self, frame, pad):
        return frame


def test_the_nodes_of_one_pipeline_share_one_store_and_another_pipeline_has_its_own():
    from streamreen._node import Shared

    reg = registry()
    reg.add(Reader)
    Reader.seen = []
    first = Pipeline(launch_pipeline("testsrc count=2 ! reader ! reader ! nullsink", registry=reg))
    first.run()
    second = Pipeline(launch_pipeline("testsrc count=2 ! reader ! nullsink", registry=reg))
    second.run()
    a, b, c = Reader.seen
    assert isinstance(a, Shared) and a is b is first.shared and c is second.shared and c is not a


def test_when_a_start_fails_the_nodes_started_before_it_are_stopped_and_those_after_it_are_not():
    reg = registry()
    reg.add(Refuses)
    Tracer.calls = []
    pipeline = Pipeline(launch_pipeline("testsrc count=2 width=16 height=8 ! tracer ! refuses step=start ! tracer ! nullsink",
                                        registry=reg))
    with pytest.raises(NodeError):
        pipeline.run()
    assert Tracer.calls == [("tracer0", "prepare"), ("tracer0", "start"), ("tracer0", "stop")]
