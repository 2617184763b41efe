import dataclasses
import math
import re
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import pytest

from streamreen import prop
from streamreen._props import NoProps, PropInfo, build_props, coerce, prop_infos


@dataclass(kw_only=True)
class P:
    count: int = prop(3, min=1, max=10, doc="a count")
    ratio: float = prop(0.5, min=0, doc="a ratio")
    name: str = prop("a", choices=("a", "b"), doc="a name")
    flag: bool = prop(False, doc="a flag")
    rate: Fraction = prop(Fraction(30), doc="a rate")
    maybe: int | None = prop(None, doc="optional")
    path: str = prop(doc="required")


INFOS = {i.name: i for i in prop_infos(P)}


@pytest.mark.parametrize(
    "name, value, expected",
    [
        ("count", "4", 4),
        ("count", 4.0, 4),
        ("ratio", "0.25", 0.25),
        ("ratio", 2, 2.0),
        ("flag", "yes", True),
        ("flag", "false", False),
        ("flag", True, True),
        ("rate", "30000/1001", Fraction(30000, 1001)),
        ("rate", 25, Fraction(25)),
        ("maybe", "none", None),
        ("maybe", "7", 7),
        ("name", "b", "b"),
    ],
)
def test_coerce_accepts(name, value, expected):
    assert coerce(INFOS[name], value) == expected


@pytest.mark.parametrize(
    "name, value, message",
    [
        ("count", "four", "expected int, found 'four'"),
        ("count", 2.5, "expected int, found 2.5"),
        ("count", True, "expected int, found True"),
        ("count", 0, "expected at least 1, found 0"),
        ("count", 11, "expected at most 10, found 11"),
        ("ratio", -1, "expected at least 0"),
        ("flag", "maybe", "expected bool, found 'maybe'"),
        ("name", "c", "expected one of a, b, found 'c'"),
        ("rate", "x/y", "expected a number or a fraction such as 30000/1001, found 'x/y'"),
        ("rate", "1/0", "expected a number or a fraction such as 30000/1001, found '1/0'"),
        ("path", None, "expected str, found nothing"),
        ("path", [1], "expected str, found [1]"),
    ],
)
def test_coerce_rejects(name, value, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        coerce(INFOS[name], value)


def test_a_fraction_out_of_bounds_reads_as_written():
    info = dataclasses.replace(INFOS["rate"], min=1)
    with pytest.raises(ValueError, match=re.escape("expected at least 1, found 0")):
        coerce(info, "0")
    with pytest.raises(ValueError, match=re.escape("found 1/2")):
        coerce(info, "1/2")


def test_build_props_reports_every_problem_with_lines():
    props, problems = build_props(P, {"count": ("x", 3), "colour": ("red", 4)}, node="n", file="f.yaml")
    assert props is None
    texts = [str(p) for p in problems]
    assert "f.yaml:3: node 'n', property 'count': expected int, found 'x'" in texts
    assert any("f.yaml:4" in t and "unknown property" in t for t in texts)
    assert any("property 'path': required property is missing" in t for t in texts)


def test_build_props_suggests_close_names():
    _, problems = build_props(P, {"cuont": (2, 1), "path": ("p", 2)}, node="n")
    assert problems[0].hint == "did you mean 'count'?"


def test_build_props_fills_defaults():
    props, problems = build_props(P, {"path": ("p", 1), "count": ("5", 2)}, node="n")
    assert problems == []
    assert (props.count, props.ratio, props.path) == (5, 0.5, "p")


def test_file_properties_are_read_or_write():
    with pytest.raises(ValueError, match="^file must be 'read' or 'write', found 'append'$"):
        prop("", doc="x", file="append")


def test_mutable_defaults_are_refused():
    with pytest.raises(TypeError, match="^mutable defaults are not allowed for properties$"):
        prop([], doc="x")


def test_prop_declares_everything_that_inspect_shows():
    @dataclass(kw_only=True)
    class Declared:  # declared here, so that prop() runs under the test
        size: int = prop(4, min=2, max=8, doc="a size")
        mode: str = prop("a", choices=["a", "b"], doc="a mode")
        out: str = prop("", file="write", doc="an output")
        src: str = prop("", file="read", doc="an input")
        wait: float = prop(math.inf, finite=False, doc="inf waits for ever")
        gain: float = prop(1.0, doc="a gain")
        need: str = prop(doc="required")

    assert prop_infos(Declared) == [
        PropInfo("size", int, 4, False, "a size", 2, 8, None, None, True),
        PropInfo("mode", str, "a", False, "a mode", None, None, ("a", "b"), None, True),
        PropInfo("out", str, "", False, "an output", None, None, None, "write", True),
        PropInfo("src", str, "", False, "an input", None, None, None, "read", True),
        PropInfo("wait", float, math.inf, False, "inf waits for ever", None, None, None, None, False),
        PropInfo("gain", float, 1.0, False, "a gain", None, None, None, None, True),
        PropInfo("need", str, None, True, "required", None, None, None, None, True),
    ]
    assert Declared(need="x").size == 4
    assert build_props(Declared, {"need": ("x", 1), "wait": ("inf", 2)}, node="n")[0].wait == math.inf
    _, problems = build_props(Declared, {"need": ("x", 1), "gain": ("nan", 2)}, node="n")
    assert [p.message for p in problems] == ["expected a finite number, found nan"]


def test_the_bounds_themselves_are_accepted():
    assert coerce(INFOS["count"], 1) == 1 and coerce(INFOS["count"], 10) == 10
    assert coerce(INFOS["ratio"], 0) == 0.0


@pytest.mark.parametrize("written", ["none", "None", "null", "NULL", ""])
def test_an_optional_property_reads_none_null_and_nothing_as_none(written):
    assert coerce(INFOS["maybe"], written) is None


def test_other_types_are_built_from_the_value():
    info = dataclasses.replace(INFOS["path"], type=Path)
    assert coerce(info, "a/b") == Path("a/b")


def test_a_choice_close_to_an_allowed_one_is_suggested_and_a_far_one_is_not():
    info = dataclasses.replace(INFOS["name"], choices=("poisson", "multiband"))
    with pytest.raises(ValueError) as near:
        coerce(info, "poison")
    assert str(near.value) == "expected one of poisson, multiband, found 'poison'; did you mean 'poisson'?"
    with pytest.raises(ValueError) as far:
        coerce(info, "zzz")
    assert str(far.value) == "expected one of poisson, multiband, found 'zzz'"


def test_build_props_names_every_unknown_property_and_what_the_node_has():
    _, problems = build_props(P, {"colour": ("red", 1), "size": (3, 2), "path": ("p", 3)}, node="n", file="f.yaml")
    assert [(p.prop, p.message, p.file, p.line) for p in problems] == [
        ("colour", "unknown property (this node has: count, ratio, name, flag, rate, maybe, path)", "f.yaml", 1),
        ("size", "unknown property (this node has: count, ratio, name, flag, rate, maybe, path)", "f.yaml", 2),
    ]
    _, problems = build_props(NoProps, {"x": (1, 1)}, node="n")
    assert problems[0].message == "unknown property (this node has: none)"
    _, problems = build_props(P, {}, node="n", file="f.yaml")
    assert [(p.prop, p.message, p.file, p.line) for p in problems] == [("path", "required property is missing: required", "f.yaml", None)]


def test_a_plain_dataclass_field_reads_as_a_property_without_doc_or_bounds():
    @dataclass
    class Plain:
        gain: float = 2.0

    assert prop_infos(Plain) == [PropInfo("gain", float, 2.0, False, "", None, None, None, None, True)]
    _, problems = build_props(Plain, {"gain": ("inf", 1)}, node="n")
    assert [p.message for p in problems] == ["expected a finite number, found inf"]
