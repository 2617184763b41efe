"""The scheduler's figures for live displays, its side of a replay (the recorded drops made
where they happened, the sinks' digests handed over, the verdict on the bus), and the
pipeline a node's ``prepare`` runs first."""

from dataclasses import dataclass

import pytest

from streamreen import Node, Pipeline, default_registry, launch_pipeline, prop
from streamreen._record import digest
from streamreen.testing import list_graph, make_frames, run_pipeline

QUICK = 10.0  # seconds any pipeline here may take


class Evens(Node):
    """Passes the frames with an even index on; notes the figures it saw at frame 0."""

    type_name = "evens"
    seen: list[dict] = []

    def process(self, frame, pad):
        if frame.index == 0:
            Evens.seen.append(self.pipeline_figures())
        return frame if frame.index % 2 == 0 else None


def expected_latency_ms(latencies):
    recent = sorted(latencies[-100:])
    return {"p50": 1000.0 * recent[len(recent) // 2], "p95": 1000.0 * recent[min(len(recent) - 1, int(0.95 * len(recent)))]}


def test_the_figures_before_a_run_are_all_zero():
    graph, _ = list_graph("listsrc ! identity ! listsink", {"src": make_frames(3, 16, 8)})
    assert Pipeline(graph).figures() == {
        "elapsed": 0.0, "produced": 0, "done": 0, "latency_ms": None,
        "nodes": [{"name": "listsrc0", "type": "listsrc", "in": 0, "out": 0, "drops": {}},
                  {"name": "identity0", "type": "identity", "in": 0, "out": 0, "drops": {}},
                  {"name": "listsink0", "type": "listsink", "in": 0, "out": 0, "drops": {}}]}


def test_the_figures_after_a_run_count_the_frames_at_the_busiest_sink_and_the_latency_percentiles():
    Evens.seen = []
    reg = default_registry().copy()
    reg.add(Evens)
    graph, collected = list_graph("listsrc ! tee name=t ! evens ! listsink key=a  t. ! evens ! listsink key=b",
                                  {"src": make_frames(5, 16, 8)}, registry=reg)
    pipeline = Pipeline(graph)
    report = run_pipeline(pipeline, timeout=QUICK)
    figures = pipeline.figures()
    assert [f.index for f in collected["a"]] == [f.index for f in collected["b"]] == [0, 2, 4]
    assert report.elapsed <= figures.pop("elapsed") < report.elapsed + 1.0
    assert len(report.latencies) == 6
    assert figures == {
        "produced": 5, "done": 3, "latency_ms": expected_latency_ms(report.latencies),
        "nodes": [{"name": "listsrc0", "type": "listsrc", "in": 0, "out": 5, "drops": {}},
                  {"name": "t", "type": "tee", "in": 5, "out": 5, "drops": {}},
                  {"name": "evens0", "type": "evens", "in": 5, "out": 3, "drops": {}},
                  {"name": "evens1", "type": "evens", "in": 5, "out": 3, "drops": {}},
                  {"name": "listsink0", "type": "listsink", "in": 3, "out": 0, "drops": {}},
                  {"name": "listsink1", "type": "listsink", "in": 3, "out": 0, "drops": {}}]}
    # a node reads the same figures while the run goes on: the source had emitted frame 0
    assert len(Evens.seen) == 2 and all(seen["produced"] >= 1 for seen in Evens.seen)


def test_the_figures_latency_is_taken_over_the_last_100_frames():
    graph, _ = list_graph("listsrc ! listsink", {"src": make_frames(130, 16, 8)})
    pipeline = Pipeline(graph)
    report = run_pipeline(pipeline, timeout=QUICK)
    assert len(report.latencies) == 130
    latency = pipeline.figures()["latency_ms"]
    assert latency == expected_latency_ms(report.latencies)
    assert latency["p95"] == 1000.0 * sorted(report.latencies[30:])[95]


class Recording:
    """A test double of :class:`streamreen._record.Recording`: says which frames were
    dropped, notes every question and what the run hands over to compare."""

    def __init__(self, drops=(), differs=None):
        self.drops = set(drops)
        self.differs = differs
        self.asked = []
        self.compared = []

    def dropped(self, node, pad, index, late):
        self.asked.append((node, pad, index, late))
        return (node, pad, index, late) in self.drops

    def compare(self, outputs):
        self.compared.append({node: list(got) for node, got in outputs.items()})
        return self.differs


TWO_BRANCHES = "listsrc ! tee name=t ! identity ! listsink key=a  t. ! identity ! listsink key=b"


def asked(node, indices, late):
    return [(node, "sink", i, late) for i in indices]


def test_a_replay_makes_the_recorded_drops_where_they_happened_and_hands_over_the_sinks_digests():
    frames = make_frames(3, 16, 8)
    graph, collected = list_graph(TWO_BRANCHES, {"src": frames})
    # frame 1 was lost in identity0's full queue, frame 2 arrived late at listsink1
    recording = Recording(drops=[("identity0", "sink", 1, False), ("listsink1", "sink", 2, True)])
    pipeline = Pipeline(graph, replay=recording)
    messages = []
    pipeline.bus.subscribe(messages.append, kinds=["dropped", "info", "warning"])
    report = run_pipeline(pipeline, timeout=QUICK)
    assert [f.index for f in collected["a"]] == [0, 2] and [f.index for f in collected["b"]] == [0, 1]
    assert [dict(n.drops) for n in report.nodes] == [{}, {}, {"recorded: queue full": 1}, {}, {}, {"late": 1}]
    assert [(n.frames_in, n.frames_out) for n in report.nodes] == [(0, 3), (3, 3), (2, 2), (3, 3), (2, 0), (3, 0)]
    assert sorted(recording.asked) == sorted(
        asked("t", range(3), False) + asked("t", range(3), True)
        + asked("identity0", range(3), False) + asked("identity0", [0, 2], True)
        + asked("identity1", range(3), False) + asked("identity1", range(3), True)
        + asked("listsink0", [0, 2], False) + asked("listsink0", [0, 2], True)
        + asked("listsink1", range(3), False) + asked("listsink1", range(3), True))
    d = [digest(f.image) for f in frames]
    assert recording.compared == [{"listsink0": [(0, d[0]), (2, d[2])], "listsink1": [(0, d[0]), (1, d[1])]}]
    assert pipeline.replay_differs is None
    assert sorted((m.kind, m.node, m.text, m.data) for m in messages) == [
        ("dropped", "identity0", "dropped frame 1 (recorded: queue full)", {"reason": "recorded: queue full", "frame": 1}),
        ("dropped", "listsink1", "dropped frame 2 (late)", {"reason": "late", "frame": 2}),
        ("info", None, "replay: the 4 frames at the sinks are the recorded ones, bit for bit", {}),
    ]


def test_a_replay_that_differs_says_so_in_a_warning():
    graph, _ = list_graph("listsrc ! identity ! listsink", {"src": make_frames(2, 16, 8)})
    recording = Recording(differs="listsink0: 2 frames reached it, against 3 in the recording")
    pipeline = Pipeline(graph, replay=recording)
    messages = []
    pipeline.bus.subscribe(messages.append, kinds=["info", "warning"])
    run_pipeline(pipeline, timeout=QUICK)
    assert pipeline.replay_differs == "listsink0: 2 frames reached it, against 3 in the recording"
    assert [(m.kind, m.node, m.text) for m in messages] == [
        ("warning", None, "replay differs from the recording: listsink0: 2 frames reached it, against 3 in the recording")]


def test_an_interrupted_replay_that_differs_keeps_the_difference_but_posts_no_warning():
    graph, _ = list_graph("listsrc ! identity ! listsink", {"src": make_frames(2, 16, 8)})
    pipeline = Pipeline(graph, replay=Recording(differs="listsink0: cut short"))
    messages = []
    pipeline.bus.subscribe(messages.append, kinds=["info", "warning"])
    pipeline.request_stop()
    report = run_pipeline(pipeline, timeout=QUICK)
    assert report.interrupted and pipeline.replay_differs == "listsink0: cut short"
    assert messages == []


class Chatty(Node):
    """Posts an info message in flush."""

    type_name = "chatty"

    def process(self, frame, pad):
        return frame

    def flush(self):
        self.post("info", "made it", count=3)


@dataclass
class MakerProps:
    count: int = prop(3, doc="frames of the pipeline prepare runs")


class Maker(Node):
    """Runs a pipeline in prepare (as a node making a missing file does) and keeps its report."""

    type_name = "maker"
    Props = MakerProps
    reports: list = []
    calls: list[str] = []

    def prepare(self, run):
        Maker.calls.append("prepare")
        line = f"testsrc count={self.props.count} width=16 height=8 ! chatty ! stopper ! identity"
        Maker.reports.append(run(launch_pipeline(line, registry=registry())))

    def start(self):
        Maker.calls.append("start")

    def process(self, frame, pad):
        return frame

    def flush(self):
        Maker.calls.append("flush")


class Stopper(Node):
    """Asks ``Stopper.target`` to stop on frame ``Stopper.at``."""

    type_name = "stopper"
    target: Pipeline | None = None
    at = -1

    def process(self, frame, pad):
        if frame.index == Stopper.at:
            Stopper.target.request_stop()
        return frame


def registry():
    reg = default_registry().copy()
    for cls in (Chatty, Maker, Stopper):
        reg.add(cls)
    return reg


@pytest.fixture
def maker():
    Maker.reports, Maker.calls, Stopper.at = [], [], -1
    pipeline = Pipeline(launch_pipeline("testsrc count=4 width=16 height=8 ! maker ! nullsink", registry=registry()))
    Stopper.target = pipeline
    yield pipeline
    Stopper.target = None


def test_the_pipeline_prepare_runs_relays_only_its_information_and_warnings(maker):
    messages = []
    maker.bus.subscribe(messages.append)
    report = run_pipeline(maker, timeout=QUICK)
    (first,) = Maker.reports
    assert [(n.name, n.frames_in, n.frames_out) for n in first.nodes] == [
        ("testsrc0", 0, 3), ("chatty0", 3, 3), ("stopper0", 3, 3), ("identity0", 3, 3)]
    assert not first.interrupted and Maker.calls == ["prepare", "start", "flush"]
    assert [(n.frames_in, n.frames_out) for n in report.nodes] == [(0, 4), (4, 4), (4, 0)] and not report.interrupted
    assert [(m.kind, m.node, m.text) for m in messages if m.kind != "progress"] == [
        ("latency", None, "declared lookahead 0 ms"),
        ("warning", "identity0", "output pad 'src' is not linked: its frames go nowhere (end the chain with a sink such as 'nullsink')"),
        ("info", "chatty0", "made it"),
        ("stats", None, report.table()),
        ("eos", None, "end of stream"),
    ]
    maker.request_stop()  # after the run: nothing left to abort
    maker.abort()
    assert maker.interrupted


def test_a_stop_during_the_pipeline_prepare_runs_aborts_it_and_nothing_more_starts(maker):
    Stopper.at = 1
    report = run_pipeline(maker, timeout=QUICK)
    (first,) = Maker.reports
    assert first.interrupted and first.nodes[-1].frames_in < 3
    assert Maker.calls == ["prepare"]
    assert report.interrupted and [(n.frames_in, n.frames_out) for n in report.nodes] == [(0, 0), (0, 0), (0, 0)]


def test_a_pipeline_stopped_before_it_runs_aborts_what_prepare_runs_before_a_frame_moves(maker):
    maker.request_stop()
    report = run_pipeline(maker, timeout=QUICK)
    (first,) = Maker.reports
    assert first.interrupted and [(n.frames_in, n.frames_out) for n in first.nodes] == [(0, 0)] * 4
    assert Maker.calls == ["prepare"] and report.interrupted

