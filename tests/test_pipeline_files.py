"""Loading and validating pipelines: every kind of bad pipeline gets a precise message."""

import textwrap

import pytest

from streamreen import Pipeline, PipelineError, launch_pipeline, load_pipeline
from streamreen._launch import parse_launch


def write(tmp_path, text, name="p.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def problems(tmp_path, text, **params):
    path = write(tmp_path, text)
    with pytest.raises(PipelineError) as info:
        load_pipeline(path, params)
    return [str(p) for p in info.value.problems]


GOOD = """\
description: test
params:
  n: {default: 5, help: how many frames}
  out: {help: where to write}
nodes:
  src: {type: testsrc, count: "${n}", width: 32, height: 24}
  sink:
    type: metasink
    location: ${out}
links:
  - src -> sink
"""


def test_good_pipeline_loads_and_substitutes(tmp_path):
    graph = load_pipeline(write(tmp_path, GOOD), {"out": str(tmp_path / "m.jsonl")})
    assert list(graph.nodes) == ["src", "sink"]
    assert graph.nodes["src"].props.count == 5
    assert graph.nodes["sink"].props.location == str(tmp_path / "m.jsonl")
    assert graph.nodes["src"].out_caps.width == 32


def test_missing_required_parameter_names_it(tmp_path):
    found = problems(tmp_path, GOOD)
    assert any("missing required parameter 'out': where to write; pass out=VALUE" in p for p in found)


def test_unknown_parameter_suggests(tmp_path):
    found = problems(tmp_path, GOOD, out="x.jsonl", outt="3")
    assert any("unknown parameter 'outt' (this pipeline takes: n, out)" in p and "did you mean 'out'?" in p for p in found)


def test_malformed_yaml_gives_file_and_line(tmp_path):
    found = problems(tmp_path, "nodes:\n  a: {type: testsrc\n  b: 1\n")
    assert len(found) == 1 and found[0].startswith(str(tmp_path / "p.yaml") + ":") and "not valid YAML" in found[0]


def test_empty_file(tmp_path):
    assert "empty" in problems(tmp_path, "")[0]


def test_a_tag_the_safe_loader_refuses_is_invalid_yaml_with_its_line(tmp_path):
    found = problems(tmp_path, "nodes:\n  a: {type: testsrc, count: !!python/object/apply:os.system [ls]}\n")
    assert found == [f"{tmp_path / 'p.yaml'}:2: not valid YAML: could not determine a constructor for the tag "
                     "'tag:yaml.org,2002:python/object/apply:os.system'"]


def test_no_nodes(tmp_path):
    assert problems(tmp_path, "nodes: {}\n") == [f"{tmp_path / 'p.yaml'}:1: 'nodes' is empty: a pipeline needs at least a source and a sink"]


def test_all_problems_in_one_pass_with_lines_and_hints(tmp_path):
    text = """\
    nodes:
      src: {type: tstsrc, count: 3}
      mid:
        type: identity
        slep: 5
      mid2:
        type: identity
        sleep: fast
      mid3:
        type: identity
        error_after: -1
      sink: {type: nullsink}
    links:
      - src -> mid -> mid2 -> mid3 -> sink
      - mid3 -> snk
    """
    found = problems(tmp_path, text)
    f = str(tmp_path / "p.yaml")
    assert f"{f}:2: node 'src': unknown node type 'tstsrc'; did you mean 'testsrc'?" in found
    assert any(p.startswith(f"{f}:5: node 'mid', property 'slep': unknown property") and "did you mean 'sleep'?" in p for p in found)
    assert f"{f}:8: node 'mid2', property 'sleep': expected float, found 'fast'" in found
    assert f"{f}:11: node 'mid3', property 'error_after': expected at least 0, found -1" in found
    assert any(p.startswith(f"{f}:15:") and "unknown node 'snk'" in p and "did you mean 'sink'?" in p for p in found)


def test_a_node_fed_by_a_failing_source_still_says_what_is_wrong_with_it(tmp_path):
    found = problems(tmp_path, """\
    nodes:
      sink: {type: metasink, location: /no/such/folder/m.jsonl}
      src: {type: decoder, location: /no/such.mp4}
    links: [src -> sink]
    """)
    path = tmp_path / "p.yaml"
    assert found == [f"{path}:2: node 'sink': output folder does not exist: /no/such/folder",  # in the file's order
                     f"{path}:3: node 'src': input file not found: /no/such.mp4"]


def test_a_node_whose_input_is_linked_nowhere_is_left_out_of_the_run_with_a_warning(tmp_path):
    path = write(tmp_path, """\
    nodes:
      src: {type: testsrc, count: 3}
      mid: {type: identity}
      after: {type: nullsink}
      sink: {type: nullsink}
    links:
      - src -> sink
      - mid -> after
    """)
    graph = load_pipeline(path)
    assert graph.idle == {"mid": "input pad 'sink' is not linked", "after": "input pad 'sink' is not linked"}
    assert graph.nodes["mid"].out_caps is None  # not configured: nothing says what it would get
    pipeline = Pipeline(graph)
    warnings = []
    pipeline.bus.subscribe(lambda m: warnings.append((m.node, m.text)), kinds=["warning"])
    report = pipeline.run()
    assert warnings == [("mid", "input pad 'sink' is not linked: this node gets no frames and does not run, "
                                "nor does 'after' after it")]
    assert {n.name: n.frames_in for n in report.nodes} == {"src": 0, "sink": 3}  # the rest runs


def test_an_idle_node_is_still_checked(tmp_path):
    found = problems(tmp_path, """\
    nodes:
      mid: {type: identity}
      sink: {type: encoder, location: /no/such/folder/out.mp4}
    links:
      - mid -> sink
    """)
    assert found == [f"{tmp_path / 'p.yaml'}:3: node 'sink': output folder does not exist: /no/such/folder"], found


def test_an_output_linked_nowhere_runs_with_a_warning_naming_it():
    pipeline = Pipeline(launch_pipeline("testsrc name=donald count= 27 live =false"))
    warnings = []
    pipeline.bus.subscribe(lambda m: warnings.append((m.node, m.text)), kinds=["warning"])
    report = pipeline.run()
    assert not report.interrupted
    assert warnings == [("donald", "output pad 'src' is not linked: its frames go nowhere (end the chain with a sink such as 'nullsink')")]


def test_cycle_is_refused(tmp_path):
    found = problems(tmp_path, """\
    nodes:
      src: {type: testsrc}
      a: {type: sidebyside}
      b: {type: tee}
      sink: {type: nullsink}
    links:
      - src -> a.sink_0
      - a -> b
      - b -> a.sink_1
      - b -> sink
    """)
    assert any("cycle through a, b" in p for p in found)


def test_output_linked_twice_needs_tee(tmp_path):
    found = problems(tmp_path, """\
    nodes:
      src: {type: testsrc}
      s1: {type: nullsink}
      s2: {type: nullsink}
    links: [src -> s1, src -> s2]
    """)
    assert any("linked more than once; put a 'tee'" in p for p in found)


def test_bad_pads_and_link_keys(tmp_path):
    found = problems(tmp_path, """\
    nodes:
      src: {type: testsrc}
      sink: {type: nullsink}
    links:
      - src.out -> sink
      - {from: src, to: sink.snk, policy: drop-oldst}
      - {from: src, too: sink}
    """)
    assert any("has no output pad 'out'" in p for p in found)
    assert any("policy must be one of" in p and "did you mean 'drop-oldest'?" in p for p in found)
    assert any("unknown link key 'too'" in p for p in found)


def test_incompatible_caps(tmp_path):
    from streamreen import Caps, Node, default_registry

    class NeedsLandmarks(Node):
        """Needs metadata."""

        type_name = "needs-landmarks"
        inputs = {"sink": Caps(meta=frozenset({"landmarks"}))}
        outputs = {}

        def process(self, frame, pad):
            return None

    reg = default_registry().copy()
    reg.add(NeedsLandmarks)
    path = write(tmp_path, "nodes:\n  src: {type: testsrc}\n  n: {type: needs-landmarks}\nlinks: [src -> n]\n")
    with pytest.raises(PipelineError, match=r"p.yaml:4: node 'n': cannot link 'src' to pad 'sink': needs metadata landmarks; upstream provides none"):
        load_pipeline(path, registry=reg)


def test_missing_input_and_output_folder(tmp_path):
    found = problems(tmp_path, f"""\
    nodes:
      src: {{type: decoder, location: {tmp_path}/missing.mp4}}
      enc: {{type: encoder, location: {tmp_path}/no/such/dir/out.mp4}}
    links: [src -> enc]
    """)
    assert any("input file not found" in p and "missing.mp4" in p for p in found)


def test_output_folder_missing(tmp_path, clip):
    found = problems(tmp_path, f"""\
    nodes:
      src: {{type: decoder, location: {clip}}}
      enc: {{type: encoder, location: {tmp_path}/no/such/dir/out.mp4}}
    links: [src -> enc]
    """)
    assert any("node 'enc': output folder does not exist" in p for p in found)


def test_writing_over_an_input_or_one_file_twice_is_refused(tmp_path, clip, monkeypatch):
    monkeypatch.chdir(clip.parent)
    found = problems(tmp_path, f"""\
    nodes:
      src: {{type: decoder, location: {clip}}}
      t: {{type: tee}}
      enc: {{type: encoder, location: ./{clip.name}}}
      meta: {{type: metasink, location: {tmp_path}/m.jsonl}}
      again: {{type: metasink, location: {tmp_path}/m.jsonl}}
    links: [src -> t, t -> enc, t -> meta, t -> again]
    """)
    assert any(p.startswith(f"{tmp_path / 'p.yaml'}:4: node 'enc', property 'location': would write over ./{clip.name}, which node 'src' reads")
               for p in found)
    assert any("node 'again', property 'location': writes" in p and "which node 'meta' writes too" in p for p in found)
    assert len(found) == 2
    assert clip.stat().st_size > 0


def test_streams_and_patterns_are_not_files():
    graph = launch_pipeline("testsrc count=2 ! tee name=t ! udpsink port=5999  t. ! imagesink location=/tmp/never_%05d.png")
    assert graph.files() == [("write", "/tmp/never_%05d.png", "imagesink0", "location")]


def test_not_a_video(tmp_path):
    bad = tmp_path / "notes.mp4"
    bad.write_text("hello")
    with pytest.raises(PipelineError, match="not a video file"):
        launch_pipeline(f"decoder location={bad} ! nullsink")


def test_unknown_section_and_missing_type(tmp_path):
    found = problems(tmp_path, "nodes:\n  a: {count: 3}\nlinkz: []\n")
    assert any("unknown section 'linkz'" in p and "did you mean 'links'?" in p for p in found)
    assert any("node 'a': has no 'type'" in p for p in found)


def test_launch_syntax_builds_dags():
    spec = parse_launch("testsrc count=3 ! tee name=t ! queue ! sbs.sink_0  t. ! identity ! sbs.sink_1  sidebyside name=sbs ! nullsink")
    assert [n.type for n in spec.nodes] == ["testsrc", "tee", "queue", "identity", "sidebyside", "nullsink"]
    pairs = [(link.src, link.dst, link.dst_pad) for link in spec.links]
    assert ("queue0", "sbs", "sink_0") in pairs and ("identity0", "sbs", "sink_1") in pairs and ("t", "identity0", None) in pairs
    graph = launch_pipeline("testsrc count=3 ! tee name=t ! queue ! sbs.sink_0  t. ! identity ! sbs.sink_1  sidebyside name=sbs ! nullsink")
    assert graph.nodes["sbs"].out_caps.width == 640


def test_launch_values_keep_quoted_spaces_and_bangs():
    spec = parse_launch("""testsrc!encoder location="out dir/take 2!.mp4" ! nullsink""")
    assert [n.type for n in spec.nodes] == ["testsrc", "encoder", "nullsink"]
    assert spec.nodes[1].props["location"][0] == "out dir/take 2!.mp4"


@pytest.mark.parametrize("line, message", [
    ("! identity", "'!' must stand between two nodes"),
    ("testsrc !! nullsink", "'!' must stand between two nodes"),
    ("testsrc !", "ends with '!'"),
    ("count=3", "does not follow a node type"),
    ("", "names no node"),
    ("testsrc 'unclosed", "cannot split"),
])
def test_launch_syntax_errors(line, message):
    with pytest.raises(PipelineError, match=message):
        parse_launch(line)


def test_missing_parameter_does_not_cascade(tmp_path):
    found = problems(tmp_path, """\
    params:
      input: {help: the video to read}
    nodes:
      src: {type: decoder, location: "${input}"}
      sink: {type: nullsink}
    links: [src -> sink]
    """)
    assert len(found) == 1 and "missing required parameter 'input'" in found[0]


def test_parse_and_link_problems_come_together(tmp_path):
    found = problems(tmp_path, """\
    nodes:
      src: {type: testsrc}
      sink: {type: nullsink}
    links:
      - src.out -> sink
      - {from: src, to: sink, policy: drop-oldst}
    """)
    assert any("has no output pad 'out'" in p for p in found)
    assert any("did you mean 'drop-oldest'?" in p for p in found)


def test_the_testing_helpers_check_a_node_as_a_pipeline_does():
    from dataclasses import dataclass

    from streamreen import Node, prop
    from streamreen.testing import make_frames, make_node, run_node

    @dataclass
    class RangeProps:
        low: int = prop(0, doc="lowest level")
        high: int = prop(255, doc="highest level")

    class Clamp(Node):
        """Clamps the picture."""

        type_name = "clamp"
        Props = RangeProps

        def check(self):
            if self.props.low > self.props.high:
                raise ValueError("low must not exceed high")

        def process(self, frame, pad):
            return frame

    with pytest.raises(ValueError, match="low must not exceed high"):
        make_node(Clamp, {"low": 9, "high": 3})
    with pytest.raises(ValueError, match="low must not exceed high"):
        run_node(Clamp(RangeProps(low=9, high=3)), make_frames(1))
    assert len(run_node(Clamp, make_frames(2), {"low": 3, "high": 9})) == 2


def test_nodes_with_the_very_same_problem_are_reported_once(tmp_path):
    missing = tmp_path / "none.srcdb"
    with pytest.raises(PipelineError) as info:
        launch_pipeline(f"testsrc ! tracker ! features db={missing} ! clusterer ! matcher db={missing} ! nullsink")
    assert [str(p) for p in info.value.problems] == [
        f"<launch>: nodes 'features0', 'matcher0': source database not found: {missing}; "
        "build it with pipelines/source-db.yaml, or give source=VIDEO to build it here"]


LAYERED = """\
nodes:
  src: {type: testsrc, count: 3, width: 32, height: 24}
  t: {type: tee}
  q: {type: queue}
  id: {type: identity}
  side: {type: sidebyside}
  out: {type: nullsink}
groups:
  left: [q]
  both: [left, id]
links:
  - src -> video/x-raw, width=32 -> t
  - t.src_%u -> left
  - t.src_5 -> id
  - {from: left, to: side.sink_0, caps: "video/rgb24, height=[16, 32]"}
  - id -> side.sink_%u
  - side -> out
"""


def test_yaml_has_request_pads_caps_filters_and_groups(tmp_path):
    graph = load_pipeline(write(tmp_path, LAYERED))
    pairs = sorted((lk.src, lk.src_pad, lk.dst, lk.dst_pad, [f.text for f in lk.caps]) for lk in graph.links)
    assert pairs == [("id", "src", "side", "sink_1", []), ("q", "src", "side", "sink_0", ["video/rgb24, height=[16, 32]"]),
                     ("side", "src", "out", "sink", []), ("src", "src", "t", "sink", ["video/x-raw, width=32"]),
                     ("t", "src_0", "q", "sink", []), ("t", "src_5", "id", "sink", [])]
    assert graph.groups == {"left": ["q"], "both": ["left", "id"]}


@pytest.mark.parametrize("change, message", [
    (("width=32 -> t", "width=64 -> t"), "p.yaml:12: node 't': cannot link 'src' to pad 'sink': caps filter 'video/x-raw, width=64': expected width 64, found 32"),
    (("width=32 -> t", "depth=8 -> t"), "p.yaml:12: caps filter 'video/x-raw, depth=8': unknown caps field 'depth'"),
    (("- src -> video", "- video/x-raw -> src -> video"), "p.yaml:12: a link reads 'a -> b' (caps filters only between two nodes)"),
    (("left: [q]", "left: [q, nosuch]"), "p.yaml:9: group 'left' names unknown node 'nosuch'"),
    (("both: [left, id]", "both: [left, id, q]"), "p.yaml:10: 'q' is in two groups, 'left' and 'both'"),
    (("left: [q]", "left: q"), "p.yaml:9: group 'left' must list its nodes (or groups), like [a, b], found 'q'"),
    (("left: [q]", "out: [q]"), "p.yaml:9: group 'out' has the name of a node"),
    (("t.src_5 -> id", "t.sink_5 -> id"), "node 't': has no output pad 'sink_5' (it has src_%u"),
    (("id -> side.sink_%u", "id -> side.sink_0"), "node 'side': input pad 'sink_0' is linked twice"),
])
def test_yaml_counterparts_are_refused_with_file_and_line(tmp_path, change, message):
    found = problems(tmp_path, LAYERED.replace(*change))
    assert any(message in p for p in found), found


def test_a_tee_output_named_src_still_reads_as_its_next_request_pad(tmp_path):
    graph = load_pipeline(write(tmp_path, "nodes:\n  a: {type: testsrc}\n  t: {type: tee}\n  b: {type: nullsink}\n  c: {type: nullsink}\n"
                                          "links: [a -> t, t.src -> b, t.src -> c]\n"))
    assert sorted(lk.src_pad for lk in graph.links if lk.src == "t") == ["src_0", "src_1"]
