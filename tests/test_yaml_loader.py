"""The YAML loader message by message: every malformed section gives exactly the problems
listed (file, line, node, property, text, hint), and a good file gives exactly the spec
it spells out, parameters substituted as documented."""

import pytest

from streamreen import PipelineError
from streamreen._capsfilter import parse_caps
from streamreen._spec import GroupSpec, LinkSpec, ParamSpec
from streamreen._yaml_loader import MAX_EXPANSION, load_yaml, parse_yaml, substitute

TOP = "description, params, nodes, groups, links, max_latency, record"
TWO = "nodes:\n  a: {type: testsrc}\n  b: {type: nullsink}\n"


def found(text: str) -> list[str]:
    """The problems of ``text`` read as p.yaml, as printed, whether it raises or not."""
    try:
        return [str(p) for p in parse_yaml(text, "p.yaml").problems]
    except PipelineError as exc:
        return ["raises: " + str(p) for p in exc.problems]


@pytest.mark.parametrize("text, expected", [
    ("", ["raises: p.yaml: the pipeline file is empty; it needs 'nodes' and 'links'"]),
    ("- a\n- b\n", ["raises: p.yaml:1: the pipeline file must be a mapping with 'nodes' and 'links', found a list"]),
    ("\nhello\n", ["raises: p.yaml:2: the pipeline file must be a mapping with 'nodes' and 'links', found 'hello'"]),
    ("nodes: [a\n", ["raises: p.yaml:2: not valid YAML: expected ',' or ']', but got '<stream end>'"]),
    ("nodes: !!python/object:os.system {}\n", ["raises: p.yaml:1: not valid YAML: could not determine a constructor for the tag "
                                               "'tag:yaml.org,2002:python/object:os.system'"]),
    ("nodes:\n  a: {type: testsrc}\nlinkz: []\n", [f"p.yaml:3: unknown section 'linkz' (expected {TOP}) (did you mean 'links'?)"]),
    ("nodes:\n  a: {type: testsrc}\n\ndescription: [a, b]\n", ["p.yaml:4: 'description' must be text, found a list"]),
    ("description: x\n", ["p.yaml: the pipeline has no 'nodes' section"]),
    (TWO, ["p.yaml: the pipeline has several nodes but no 'links' section"]),
    ("nodes:\n  a: {type: testsrc}\n", []),  # one node needs no links
    ("links: []\nnodes: {}\n", ["p.yaml:2: 'nodes' is empty: a pipeline needs at least a source and a sink"]),
    ("links: []\nnodes: [a, b]\n", ["p.yaml:2: 'nodes' must be a mapping, found a list"]),
    ("nodes:\n  a: {type: testsrc}\n  a: {type: nullsink}\nlinks: []\n", ["p.yaml:3: duplicate key 'a' in 'nodes'"]),
    ("nodes:\n  a: {type: testsrc}\nnodes:\n  b: {type: nullsink}\n", ["p.yaml:3: duplicate key 'nodes' in the pipeline file"]),
    ("links: []\nnodes:\n  1a: {type: testsrc}\n  B-c_9: {type: nullsink}\n",
     ["p.yaml:3: node name '1a' must start with a letter and hold only letters, digits, _ and -"]),
    ("links: []\nnodes:\n  a: testsrc\n", ["p.yaml:3: node 'a' must be a mapping, found 'testsrc'"]),
    ("links: [a -> b]\nnodes:\n  a: {count: 3}\n  b: {type: nullsink, type: identity}\n",
     ["p.yaml:3: node 'a': has no 'type'", "p.yaml:4: duplicate key 'type' in node 'b'"]),
    ("nodes:\n  a: {type: testsrc}\nparams:\n  1x: {help: h}\n  y: {help: h, defualt: 3}\n  z: {default: 3}\n  w: 5\n", [
        "p.yaml:4: parameter name '1x' must be a plain identifier",
        "p.yaml:5: parameter 'y': unknown key 'defualt' (expected help, default) (did you mean 'default'?)",
        "p.yaml:6: parameter 'z' needs a 'help' text",
        "p.yaml:7: parameter 'w' must be a mapping, found 5"]),
    ("params: [a]\nnodes:\n  a: {type: testsrc}\n", ["p.yaml:1: 'params' must be a mapping, found a list"]),
    (TWO + "links: [a -> b]\ngroups:\n  g: []\n  h: [1, 2]\n  a: [b]\n  k: x\n", [
        "p.yaml:6: group 'g' must list its nodes (or groups), like [a, b], found []",
        "p.yaml:7: group 'h' must list its nodes (or groups), like [a, b], found [1, 2]",
        "p.yaml:8: group 'a' has the name of a node",
        "p.yaml:9: group 'k' must list its nodes (or groups), like [a, b], found 'x'"]),
    (TWO + "links: [a -> b]\ngroups: [a]\n", ["p.yaml:5: 'groups' must be a mapping, found a list"]),
    (TWO + "links: {a: b}\n", ["p.yaml:4: 'links' must be a list"]),
    (TWO + "links:\n  - a\n  - a -> \n  - video/x-raw -> b\n  - a -> b -> video/x-raw\n  - a -> video/x-raw, depth=3 -> b\n", [
        "p.yaml:5: a link reads 'a -> b' (caps filters only between two nodes), found 'a'",
        "p.yaml:6: a link reads 'a -> b' (caps filters only between two nodes), found 'a ->'",
        "p.yaml:7: a link reads 'a -> b' (caps filters only between two nodes), found 'video/x-raw -> b'",
        "p.yaml:8: a link reads 'a -> b' (caps filters only between two nodes), found 'a -> b -> video/x-raw'",
        "p.yaml:9: caps filter 'video/x-raw, depth=3': unknown caps field 'depth' (streamreen caps have width, height, framerate, format)"]),
    (TWO + "links:\n  - {from: a}\n  - {to: b}\n  - {from: a, to: b, polcy: block}\n  - {from: a, to: b, policy: leak, size: 0}\n"
           "  - {from: a, to: b, size: true}\n  - {from: a, to: b, size: 2.5, caps: 'video/x-raw, depth=1'}\n  - [a, b]\n", [
        "p.yaml:5: a link needs 'from' and 'to'",
        "p.yaml:6: a link needs 'from' and 'to'",
        "p.yaml:7: unknown link key 'polcy' (expected from, to, policy, size, caps) (did you mean 'policy'?)",
        "p.yaml:8: link policy must be one of block, drop-oldest, drop-newest, found 'leak'",
        "p.yaml:8: link size must be a whole number of at least 1, found 0",
        "p.yaml:9: link size must be a whole number of at least 1, found True",
        "p.yaml:10: link size must be a whole number of at least 1, found 2.5",
        "p.yaml:10: caps filter 'video/x-raw, depth=1': unknown caps field 'depth' (streamreen caps have width, height, framerate, format)",
        "p.yaml:11: a link must be a mapping, found a list"]),
])
def test_each_malformed_part_gives_exactly_its_problems(text, expected):
    assert found(text) == expected


def test_a_suggestion_is_kept_as_the_problems_hint():
    spec = parse_yaml("nodes:\n  a: {type: testsrc}\nlinkz: []\n", "p.yaml")
    assert [(p.line, p.hint) for p in spec.problems] == [(3, "did you mean 'links'?")]


GOOD = """\
description: |
  Two lines
  of text.
params:
  out: {help: the output, default: o.mp4}
  n: {help: how many}
max_latency: 400ms
record: "${out}"
nodes:
  src: {type: testsrc, count: "${n}"}
  t: {type: tee}
  sink: {type: encoder, location: "take-${n}/${out}"}
groups:
  g: [t, sink]
links:
  - src -> video/x-raw, width=320 -> t
  - {from: t.src_1, to: sink, policy: drop-oldest, size: 3, caps: "video/x-raw"}
"""


def test_a_good_file_gives_exactly_the_spec_it_spells_out():
    spec = parse_yaml(GOOD, "p.yaml")
    assert spec.problems == [] and spec.file == "p.yaml"
    assert spec.description == "Two lines\nof text."
    assert spec.params == {"out": ParamSpec("out", "the output", "o.mp4", False, 5), "n": ParamSpec("n", "how many", None, True, 6)}
    assert (spec.max_latency, spec.record) == (("400ms", 7), ("${out}", 8))
    assert [(n.name, n.type, n.props, n.line) for n in spec.nodes] == [
        ("src", "testsrc", {"count": ("${n}", 10)}, 10), ("t", "tee", {}, 11),
        ("sink", "encoder", {"location": ("take-${n}/${out}", 12)}, 12)]
    assert spec.groups == {"g": GroupSpec("g", ["t", "sink"], 14)}
    assert spec.links == [
        LinkSpec("src", "t", None, None, line=16, caps=(parse_caps("video/x-raw, width=320"),)),
        LinkSpec("t", "sink", "src_1", None, "drop-oldest", 3, 17, (parse_caps("video/x-raw"),))]


def test_parameters_are_substituted_typed_when_whole_and_as_text_inside_a_value():
    spec = substitute(parse_yaml(GOOD, "p.yaml"), {"n": 7})
    assert spec.problems == [] and spec.incomplete == set()
    assert spec.nodes[0].props == {"count": (7, 10)}  # the whole value: the parameter's own value
    assert spec.nodes[2].props == {"location": ("take-7/o.mp4", 12)}  # inside a value: its text, the default for out
    assert spec.record == ("o.mp4", 8) and spec.max_latency == ("400ms", 7)


def test_substitution_problems_are_each_said_once_with_their_place():
    text = GOOD.replace('record: "${out}"', 'record: "${ouput}"').replace("take-${n}", "take-${outt}")
    spec = substitute(parse_yaml(text, "p.yaml"), {"nn": 3})
    assert [(str(p), p.hint) for p in spec.problems] == [
        ("p.yaml: unknown parameter 'nn' (this pipeline takes: out, n) (did you mean 'n'?)", "did you mean 'n'?"),
        ("p.yaml:6: missing required parameter 'n': how many; pass n=VALUE", None),
        ("p.yaml:8: record refers to unknown parameter '${ouput}'", None),
        ("p.yaml:12: node 'sink', property 'location': refers to unknown parameter '${outt}' (did you mean 'out'?)", "did you mean 'out'?"),
    ]
    assert spec.incomplete == {"src", "sink"}  # src needs n, which is missing; sink names outt
    spec = substitute(parse_yaml("nodes:\n  a: {type: testsrc}\n", "p.yaml"), {"x": 1})
    assert [str(p) for p in spec.problems] == ["p.yaml: unknown parameter 'x' (this pipeline takes: none)"]


def test_an_alias_bomb_and_an_alias_inside_itself_are_refused_with_their_line():
    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n" for p, c in zip("abcde", "bcdef"))
    # e, on line 5, holds 10^5 values: past the budget
    assert found(bomb) == [f"raises: p.yaml:5: aliases expand this file beyond {MAX_EXPANSION:,} values more than it holds; "
                           "refused (an alias bomb?)"]
    fits = "a: &a [x, x, x, x, x, x, x, x, x, x]\nb: [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\nnodes:\n  s: {type: testsrc}\n"
    assert found(fits) == [f"p.yaml:1: unknown section 'a' (expected {TOP})", f"p.yaml:2: unknown section 'b' (expected {TOP})"]
    assert found("nodes: &n\n  a: *n\n") == ["raises: p.yaml:1: an alias refers to the value that holds it"]


def test_load_yaml_says_what_is_wrong_with_the_file(tmp_path):
    with pytest.raises(PipelineError) as info:
        load_yaml(tmp_path / "none.yaml")
    assert str(info.value) == f"pipeline file not found: {tmp_path / 'none.yaml'}"
    with pytest.raises(PipelineError) as info:
        load_yaml(tmp_path)
    assert str(info.value) == (f"{tmp_path} is a folder, not a pipeline file; 'streamreen run --list {tmp_path}' "
                               "lists the pipelines in it")
    latin = tmp_path / "latin.yaml"
    latin.write_bytes("description: caf\u00e9\n".encode("latin-1"))
    with pytest.raises(PipelineError) as info:
        load_yaml(latin)
    assert str(info.value).startswith(f"cannot read pipeline file {latin}: 'utf-8' codec can't decode byte 0xe9")
    good = tmp_path / "good.yaml"
    good.write_bytes("description: caf\u00e9 \u2014 cr\u00e8me\nnodes:\n  a: {type: testsrc}\n".encode("utf-8"))
    assert load_yaml(good).description == "caf\u00e9 \u2014 cr\u00e8me" and load_yaml(good).file == str(good)


def test_a_bad_entry_does_not_stop_the_reading_of_those_after_it():
    text = ("params:\n  w: 5\n  1x: {help: h}\n  Out: {help: the output}\n"
            "nodes:\n  a: testsrc\n  1b: {type: x}\n  c: {count: 2}\n  D-e: {type: testsrc, count: 3}\n  f: {type: nullsink}\n"
            "links:\n  - [a, b]\n  - {from: D-e}\n  - {from: D-e, to: f, size: 1}\n")
    spec = parse_yaml(text, "p.yaml")
    assert [str(p) for p in spec.problems] == [
        "p.yaml:2: parameter 'w' must be a mapping, found 5",
        "p.yaml:3: parameter name '1x' must be a plain identifier",
        "p.yaml:6: node 'a' must be a mapping, found 'testsrc'",
        "p.yaml:7: node name '1b' must start with a letter and hold only letters, digits, _ and -",
        "p.yaml:8: node 'c': has no 'type'",
        "p.yaml:12: a link must be a mapping, found a list",
        "p.yaml:13: a link needs 'from' and 'to'",
    ]
    assert list(spec.params) == ["Out"]  # read after the bad ones
    assert [n.name for n in spec.nodes] == ["D-e", "f"]
    assert [(lk.src, lk.dst, lk.size) for lk in spec.links] == [("D-e", "f", 1)]  # size 1 is allowed


def test_substitution_goes_on_past_typed_values_and_incomplete_nodes():
    text = ("params:\n  n: {help: how many}\n  out: {help: o, default: o.mp4}\n"
            "nodes:\n  a: {type: testsrc, count: \"${n}\", width: 64}\n  b: {type: identity, sleep: 2}\n"
            "  c: {type: encoder, location: \"${nope}\"}\n  d: {type: encoder, location: \"x-${out}\"}\n"
            "links: [a -> b -> c]\n")
    spec = substitute(parse_yaml(text, "p.yaml"), {})
    assert [str(p) for p in spec.problems] == [
        "p.yaml:2: missing required parameter 'n': how many; pass n=VALUE",
        "p.yaml:7: node 'c', property 'location': refers to unknown parameter '${nope}'",
    ]
    assert spec.incomplete == {"a", "c"}
    assert spec.nodes[0].props["width"] == (64, 5) and spec.nodes[1].props == {"sleep": (2, 6)}  # numbers pass untouched
    assert spec.nodes[3].props["location"] == ("x-o.mp4", 8)  # after an incomplete node, substitution goes on
