"""The launch grammar, construct by construct, as the gst-launch-1.0 manual describes it:
properties, names, references, pads (always and on request), caps filters, groups, ``:``
links and several chains; each accepted form runs, each refused form names its token
and column."""

import pytest

from streamreen import Pipeline, PipelineError, launch_pipeline
from streamreen._launch import parse_launch

SRC = "testsrc count=4 width=32 height=24"


def links(line):
    """(src, src_pad, dst, dst_pad) of every link of a valid line, as validated."""
    graph = launch_pipeline(line)
    return sorted((lk.src, lk.src_pad, lk.dst, lk.dst_pad) for lk in graph.links)


def runs(line):
    """Run the line; the frames that reached every sink, by sink name."""
    graph = launch_pipeline(line)
    report = Pipeline(graph).run()
    return {n.name: n.frames_in for n in report.nodes if not graph.nodes[n.name].outputs}


def refused(line):
    """Every problem of a refused line, as printed."""
    with pytest.raises(PipelineError) as info:
        launch_pipeline(line)
    return [str(p) for p in info.value.problems]


# -- properties and names ---------------------------------------------------------------

@pytest.mark.parametrize("line", [
    "testsrc name=donald count= 27 live =false ! nullsink",
    "testsrc name = donald count =27 live= false ! nullsink",
    "testsrc live=false count=27 name=donald ! nullsink",
])
def test_properties_take_spaces_around_equals_and_name_anywhere(line):
    node = parse_launch(line).nodes[0]
    assert node.name == "donald" and node.props == {"count": ("27", None), "live": ("false", None)}
    assert runs(line) == {"nullsink0": 27}


def test_quoted_and_escaped_values_keep_spaces_and_specials():
    spec = parse_launch('imagesink location="out dir/f %d!.png" name=\'my sink\' x=a\\ b y="say \\"hi\\""')
    node = spec.nodes[0]
    assert node.name == "my sink"
    assert node.props["location"][0] == "out dir/f %d!.png"
    assert node.props["x"][0] == "a b" and node.props["y"][0] == 'say "hi"'
    assert [t.type for t in spec.nodes] == ["imagesink"]


def test_values_keep_colons_and_equals():
    node = parse_launch("decoder location=rtsp://cam.local:554/a=b ! nullsink").nodes[0]
    assert node.props["location"][0] == "rtsp://cam.local:554/a=b"


def test_names_are_free_and_references_may_come_first():
    assert links(f"{SRC} name=100 nullsink name=101 100. ! 101.") == [("100", "src", "101", "sink")]
    assert links(f"{SRC} ! later. nullsink name=later") == [("testsrc0", "src", "later", "sink")]
    assert links(f"early. ! nullsink {SRC} name=early") == [("early", "src", "nullsink0", "sink")]


def test_several_chains_joined_by_references():
    line = f"{SRC} name=src identity name=id1 identity name = id2 nullsink name =sink src. ! id1. id1.! id2.sink id2.src!sink.sink"
    assert links(line) == [("id1", "src", "id2", "sink"), ("id2", "src", "sink", "sink"), ("src", "src", "id1", "sink")]
    assert runs(line) == {"sink": 4}


# -- pads ---------------------------------------------------------------------------------

def test_anonymous_pads_belong_to_the_neighbouring_node():
    line = f"{SRC} .src ! identity !.sink identity .src ! .sink nullsink"
    assert links(line) == [("identity0", "src", "identity1", "sink"), ("identity1", "src", "nullsink0", "sink"),
                           ("testsrc0", "src", "identity0", "sink")]
    assert runs(line) == {"nullsink0": 4}


def test_request_pads_by_number_and_next_free():
    line = f"{SRC} ! tee name=t  t.src_12 ! queue ! nullsink  t.src_3 ! queue ! nullsink"
    assert [pad for src, pad, _, _ in links(line) if src == "t"] == ["src_12", "src_3"]
    assert runs(line) == {"nullsink0": 4, "nullsink1": 4}
    line = f"{SRC} ! tee name=t .src_%u ! queue ! nullsink t.src_%u ! queue ! nullsink queue name =\"foo\" ! nullsink t.src_%u ! foo."
    assert sorted(pad for src, pad, _, _ in links(line) if src == "t") == ["src_0", "src_1", "src_2"]
    assert runs(line) == {"nullsink0": 4, "nullsink1": 4, "nullsink2": 4}


@pytest.mark.parametrize("line, idle, sinks", [
    ("identity name = id2", {"id2"}, {}),
    ("tee name=t t.src_12 ! queue ! nullsink t.src_3 ! queue ! nullsink", {"t", "queue0", "queue1", "nullsink0", "nullsink1"}, {}),
    ("sidebyside", {"sidebyside0"}, {}),
    (f"{SRC} ! tee name=t ! nullsink  identity ! queue ! nullsink", {"identity0", "queue0", "nullsink1"}, {"nullsink0": 4}),
    (f"{SRC} ! sidebyside name=s ! nullsink  identity ! s.sink_1", {"identity0", "s", "nullsink0"}, {}),
])
def test_nodes_with_an_input_linked_nowhere_are_accepted_and_do_not_run(line, idle, sinks):
    graph = launch_pipeline(line)
    assert set(graph.idle) == idle
    pipeline = Pipeline(graph)
    warnings = []
    pipeline.bus.subscribe(lambda m: warnings.append(m.node), kinds=["warning"])
    report = pipeline.run()  # ends: nothing waits for frames that cannot come
    assert {n.name: n.frames_in for n in report.nodes if not graph.nodes[n.name].outputs} == sinks
    first = {name for name in idle if not any(lk.src in idle for lk in graph.inputs_of(name))}
    assert first <= set(warnings), warnings  # one warning where each idle chain begins


def test_request_numbers_named_by_one_link_are_not_handed_to_another():
    line = f"{SRC} ! tee name=t t. ! q0.  t.src_0 ! q1.  queue name=q0 ! nullsink  queue name=q1 ! nullsink"
    assert ("t", "src_0", "q1", "sink") in links(line) and ("t", "src_1", "q0", "sink") in links(line)


def test_request_inputs_of_sidebyside():
    line = f"{SRC} ! tee name=t  t.src_%u ! s.sink_%u  t.src_%u ! s.sink_%u  sidebyside name=s ! nullsink"
    assert [(p, q) for src, p, dst, q in links(line) if dst == "s"] == [("src_0", "sink_0"), ("src_1", "sink_1")]
    line = f"{SRC} ! tee name=t  t.src_0,src_1 ! s.sink_1,sink_0  sidebyside name=s ! nullsink"
    assert [(p, q) for src, p, dst, q in links(line) if dst == "s"] == [("src_0", "sink_1"), ("src_1", "sink_0")]


@pytest.mark.parametrize("line, message", [
    (f"{SRC} ! tee name=t t.src ! nullsink t.out_1 ! nullsink", "node 't': has no output pad 'out_1' (it has src_%u"),
    (f"{SRC} ! tee name=t t.src_1 ! nullsink t.src_1 ! nullsink", "output pad 'src_1' is linked twice"),
    (f"{SRC} .video ! nullsink", "node 'testsrc0': has no output pad 'video' (it has 'src')"),
    (f"{SRC} ! .video nullsink", "node 'nullsink0': has no input pad 'video' (it has sink)"),
    (f"{SRC} ! tee name=t t.src_0,src_1 ! s.sink_0,sink_1,sink_2 sidebyside name=s ! nullsink", "links 2 pads to 3"),
])
def test_bad_pads_are_refused(line, message):
    assert any(message in p for p in refused(line)), refused(line)


# -- caps filters ---------------------------------------------------------------------------

@pytest.mark.parametrize("caps", [
    "video/x-raw",
    "video/rgb24",
    "video/x-raw, width=32, height=24",
    "video/x-raw,width=(int)32,height=[16,  64], framerate=(fraction)30/1",
    "video/x-raw, format=(string)RGB",
    "video/x-raw, width={16, 32, 64}",
    "video/x-raw, width=640; video/x-raw, width=32",
])
def test_caps_filters_that_hold_are_checked_and_pass(caps):
    graph = launch_pipeline(f"{SRC} ! {caps} ! nullsink")
    assert [f.text for f in graph.links[0].caps] == [" ".join(caps.split())]
    assert runs(f"{SRC} ! {caps} ! nullsink") == {"nullsink0": 4}


@pytest.mark.parametrize("caps, message", [
    ("video/x-raw, width=640", "caps filter 'video/x-raw, width=640': expected width 640, found 32"),
    ("audio/x-raw", "expected audio, found video"),
    ("video/gray8", "expected format gray8, found rgb24"),
    ("video/x-raw, height=[100, 200]", "expected height in [100, 200], found 24"),
    ("video/x-raw, framerate=25/1", "expected framerate 25, found 30"),
])
def test_caps_filters_that_fail_are_refused_at_load_time(caps, message):
    found = refused(f"{SRC} ! {caps} ! nullsink")
    assert len(found) == 1 and "node 'nullsink0': cannot link 'testsrc0' to pad 'sink'" in found[0] and message in found[0], found


@pytest.mark.parametrize("caps, message", [
    ("video/raw,format=(antwerp)monkeys", "unknown caps type '(antwerp)'"),
    ("video/x-raw, depth=16", "unknown caps field 'depth'"),
    ("video/x-raw, width", "a caps field reads name=value"),
    ("video/x-raw, width=wide", "caps field 'width' takes a number"),
    ("video/x-raw, width=[16]", "a range reads [low, high]"),
    ("video/x-raw, width=<16, 32>", "takes a value, a [low, high] range or a {list}"),
])
def test_malformed_caps_are_refused_with_their_column(caps, message):
    found = refused(f"{SRC} ! {caps} ! nullsink")
    assert found == [found[0]] and found[0].startswith(f"<launch>: column {len(SRC) + 4}, '{caps}': ") and message in found[0], found


@pytest.mark.parametrize("line, message", [
    ("video/x-raw ! nullsink", "column 1, 'video/x-raw': a caps filter must stand between two links"),
    (f"{SRC} ! video/x-raw nullsink", "'video/x-raw nullsink' holds a space; a caps filter ends at the next '!', so put '!' after it"),
    (f"{SRC} ! video/x-raw, width=32 nullsink", "'width=32 nullsink' holds a space"),
    (f"{SRC} ! video/x-raw", "a caps filter must be followed by '!' and a node"),
    (f"( {SRC} ! video/x-raw ) ! nullsink", "a caps filter must be followed by '!' and a node"),
])
def test_caps_filters_stand_between_two_links(line, message):
    assert any(message in p for p in refused(line)), refused(line)


# -- groups -----------------------------------------------------------------------------------

@pytest.mark.parametrize("line, expected", [
    (f"( {SRC} ) ! nullsink", [("testsrc0", "src", "nullsink0", "sink")]),
    (f'( {SRC} ) ! identity ! nullsink', [("identity0", "src", "nullsink0", "sink"), ("testsrc0", "src", "identity0", "sink")]),
    (f"( {SRC} name=dasrc ) dasrc. ! nullsink", [("dasrc", "src", "nullsink0", "sink")]),
    (f"{SRC} ! ( queue ! nullsink )", [("queue0", "src", "nullsink0", "sink"), ("testsrc0", "src", "queue0", "sink")]),
    (f"nullsink name = sink identity name=id ( {SRC} ! id. ) id. ! sink.",
     [("id", "src", "sink", "sink"), ("testsrc0", "src", "id", "sink")]),
    (f"deep. ! nullsink {SRC} ! ( identity ! ( identity ! ( identity name=deep ) ) )",
     [("deep", "src", "nullsink0", "sink"), ("identity0", "src", "identity1", "sink"), ("identity1", "src", "deep", "sink"),
      ("testsrc0", "src", "identity0", "sink")]),
    (f"{SRC} ! tee name=t ! ( queue ! nullsink ) ( t. ! queue ! nullsink )",
     [("queue0", "src", "nullsink0", "sink"), ("queue1", "src", "nullsink1", "sink"), ("t", "src_0", "queue0", "sink"),
      ("t", "src_1", "queue1", "sink"), ("testsrc0", "src", "t", "sink")]),  # numbered as written, though the group's link is made last
    (f"{SRC} ! ( name=g queue ) g. ! nullsink", [("queue0", "src", "nullsink0", "sink"), ("testsrc0", "src", "queue0", "sink")]),
])
def test_groups_link_in_and_out(line, expected):
    assert links(line) == expected
    assert all(count == 4 for count in runs(line).values())


@pytest.mark.parametrize("line, expected", [
    (f"( {SRC} ! ) identity ! nullsink", [("identity0", "src", "nullsink0", "sink"), ("testsrc0", "src", "identity0", "sink")]),
    (f"{SRC} ( ! identity ) ! nullsink", [("identity0", "src", "nullsink0", "sink"), ("testsrc0", "src", "identity0", "sink")]),
    (f"{SRC} ( ( ! identity ! ) ) nullsink", [("identity0", "src", "nullsink0", "sink"), ("testsrc0", "src", "identity0", "sink")]),
    (f"( {SRC} ! video/x-raw ! ) nullsink", [("testsrc0", "src", "nullsink0", "sink")]),
])
def test_a_link_at_a_groups_edge_goes_on_to_the_node_beside_the_group(line, expected):
    assert links(line) == expected
    assert all(count == 4 for count in runs(line).values())


def test_bin_types_bin_and_pipeline_are_groups():
    line = f'pipeline.(name="john" {SRC} ! ( bin. (  queue ! identity !( queue ! nullsink )) ))'
    assert links(line) == [("identity0", "src", "queue1", "sink"), ("queue0", "src", "identity0", "sink"),
                           ("queue1", "src", "nullsink0", "sink"), ("testsrc0", "src", "queue0", "sink")]
    assert launch_pipeline(line).groups["john"] == ["testsrc0", "group0"]
    assert runs(line) == {"nullsink0": 4}
    line = f'pipeline.(name="john" {SRC} ( bin. ( ! queue ! identity !( queue ! nullsink )) ))'  # gst's own test line
    assert ("testsrc0", "src", "queue0", "sink") in links(line) and runs(line) == {"nullsink0": 4}


@pytest.mark.parametrize("line, message", [
    ("coffeebin.( testsrc ! identity ! nullsink )", "column 1, 'coffeebin.(': unknown bin type 'coffeebin'"),
    (f"{SRC} ! coffeebin.( identity ) ! nullsink", "column 38, 'coffeebin.(': unknown bin type 'coffeebin'"),
    ("bin.( )", "column 1, 'bin.(': the group is empty"),
    ("bin.( no_such_node )", "column 7, 'no_such_node': node 'no_such_node0': unknown node type 'no_such_node'"),
])
def test_bad_bins_are_refused(line, message):
    assert any(message in p for p in refused(line)), refused(line)


def test_groups_are_kept_for_drawing():
    graph = launch_pipeline(f"{SRC} ! ( identity ! ( name=inner queue ) ) ! nullsink")
    assert graph.groups == {"group0": ["identity0", "inner"], "inner": ["queue0"]}


@pytest.mark.parametrize("line, message", [
    (f"( {SRC} ! )", "column 38, '!': the launch line ends with '!'"),
    ("( ! identity ) ! nullsink", "column 3, '!': '!' must stand between two nodes"),
    (f"{SRC} ! ( ! identity ) ! nullsink", "column 40, '!': '!' must stand between two nodes"),
    ("(", "column 1, '(': '(' is never closed"),
    (")", "column 1, ')': ')' without a '(' before it"),
    (")  (", "column 4, '(': '(' is never closed"),
    (f"{SRC} ! ( ) ! nullsink", "the group is empty"),
    (f"{SRC} ! ( {SRC} ) ! nullsink", "group 'group0' has no node with a free input for the link from 'testsrc0'"),
    (f"( name=g colour=red {SRC} ) ! nullsink", "a group takes only 'name', found property 'colour'"),
    (f"( name=testsrc0 {SRC} ) ! nullsink", "the group's name 'testsrc0' is already a node's or group's"),
])
def test_bad_groups_are_refused(line, message):
    assert any(message in p for p in refused(line)), refused(line)


# -- linking all matching pads ----------------------------------------------------------------

@pytest.mark.parametrize("line", [
    f"{SRC} : nullsink",
    f"{SRC} : video/x-raw : nullsink",
    f"{SRC} ! video/x-raw : nullsink",
    f"{SRC} : video/x-raw ! nullsink",
])
def test_colon_links_like_bang(line):
    assert links(line) == [("testsrc0", "src", "nullsink0", "sink")]
    assert runs(line) == {"nullsink0": 4}


# -- references and links that go nowhere -------------------------------------------------------

@pytest.mark.parametrize("line, message", [
    (f"s.ch1 {SRC} ! nullsink", "column 1, 's.ch1': reference 's.ch1' stands alone"),
    (f"{SRC} ! nullsink s.ch1", "column 47, 's.ch1': reference 's.ch1' stands alone"),
    (f"{SRC} ! nullsink s.ch1", "node 's' does not exist"),
    (f"({SRC} name=s  s.ch1) ! nullsink", "reference 's.ch1' stands alone"),
    (f"{SRC} name=src nullsink name=sink noexiste. ! sink.", "'noexiste.': node 'noexiste' does not exist"),
    (f"{SRC} name=src nullsink name=sink src. ! noexiste.", "'noexiste.': node 'noexiste' does not exist"),
    (f"{SRC} name=src ! nullsink srd. ! nullsink", "node 'srd' does not exist (did you mean 'src'?)"),
    (f'{SRC} name="a=b"  a=b. ! nullsink', "node 'a=b', property 'a': unknown property"),
    (f"{SRC} ! .ch0 .ch1 nullsink", "'.ch1': unexpected pad reference"),
    (f"{SRC} .ch0 .ch1 ! nullsink", "'.ch1': unexpected pad reference"),
    (f"({SRC} .ch1) ! nullsink", "'.ch1': pad reference '.ch1' must be followed by '!'"),
    (f"{SRC} ! .sink", "column 38, '.sink': a pad reference must be followed by a node"),
])
def test_references_must_be_linked_and_exist(line, message):
    assert any(message in p for p in refused(line)), refused(line)


@pytest.mark.parametrize("line, message", [
    ("", "the launch line names no node"),
    (f"{SRC} ! ", "column 36, '!': the launch line ends with '!'"),
    (" ! nullsink", "column 2, '!': '!' must stand between two nodes"),
    ("! identity ! identity ! nullsink", "column 1, '!': '!' must stand between two nodes"),
    (f"{SRC} !! nullsink", "column 37, '!': '!' must stand between two nodes"),
    (f"{SRC} ! : nullsink", "column 38, ':': ':' must stand between two nodes"),
    ("nullsink ! nullsink", "node 'nullsink0': is a sink and has no output pad to link to 'nullsink1'"),
    (f"{SRC} ! identity ! sgsdfagfd @ gfdgfdsgfsgSF", "column 49, 'sgsdfagfd': node 'sgsdfagfd0': unknown node type 'sgsdfagfd'"),
    ("error-does-not-exist-src", "unknown node type 'error-does-not-exist-src'"),
    (f"{SRC} count= ! nullsink", "property 'count' has no value after '='"),
    (f"{SRC} = 3 ! nullsink", "'=' without a property name before it"),
    (f"{SRC} location='unclosed ! nullsink", "cannot split the launch line: no closing quotation mark"),
    ("count=3", "property 'count=3' does not follow a node type"),
    ("testsrc name=a ! nullsink name=a", "column 18, 'nullsink': node 'a': node name used twice"),
])
def test_malformed_lines_are_refused(line, message):
    assert any(message in p for p in refused(line)), refused(line)


def test_every_problem_comes_in_one_report_with_its_column():
    found = refused(f"s.x {SRC} !! nullsink ! video/x-raw,depth=1 ! identity )")
    assert found == [
        "<launch>: column 1, 's.x': reference 's.x' stands alone; link it with '!' to or from a node",
        "<launch>: column 1, 's.x': node 's' does not exist",
        "<launch>: column 41, '!': '!' must stand between two nodes",
        "<launch>: column 54, 'video/x-raw,depth=1': unknown caps field 'depth' (streamreen caps have width, height, framerate, format)",
        "<launch>: column 85, ')': ')' without a '(' before it",
    ]


def test_lines_without_the_new_forms_read_as_before():
    spec = parse_launch("testsrc count=3 ! tee name=t ! queue ! sbs.sink_0  t. ! identity ! sbs.sink_1  sidebyside name=sbs ! nullsink")
    assert [(lk.src, lk.dst, lk.src_pad, lk.dst_pad) for lk in spec.links] == [
        ("testsrc0", "t", None, None), ("t", "queue0", None, None), ("queue0", "sbs", None, "sink_0"),
        ("t", "identity0", None, None), ("identity0", "sbs", None, "sink_1"), ("sbs", "nullsink0", None, None)]


def test_problems_found_when_the_line_loads_name_their_token_and_column_too():
    assert refused("testsrc count=abc width = 1 ! nosuch ! nullsink") == [
        "<launch>: column 9, 'count=abc': node 'testsrc0', property 'count': expected int, found 'abc'",
        "<launch>: column 19, 'width = 1': node 'testsrc0', property 'width': expected at least 2, found 1",
        "<launch>: column 31, 'nosuch': node 'nosuch0': unknown node type 'nosuch'",
    ]
    assert refused("testsrc ! video/x-raw, height=99 ! tee name=t t.out ! nullsink") == [
        "<launch>: column 53, '!': node 't': has no output pad 'out' (it has src_%u: name one by number, like src_0)",
    ]
    assert refused("testsrc ! video/x-raw, height=99 ! nullsink") == [
        "<launch>: column 9, '!': node 'nullsink0': cannot link 'testsrc0' to pad 'sink': "
        "caps filter 'video/x-raw, height=99': expected height 99, found 240",
    ]
