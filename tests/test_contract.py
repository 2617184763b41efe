"""Every registered node goes through configure, start, process/generate, flush and stop."""

import pytest

from conftest import make_clip
from streamreen import default_registry
from streamreen.testing import caps_of, make_frames, run_node

REGISTRY = default_registry()


def cases(tmp_path):
    """Properties and input pads for every node type the project ships."""
    clip = make_clip(tmp_path / "c.mp4", frames=6)
    return {
        "decoder": {"location": str(clip)},
        "webcam": {"device": str(clip), "backend": "opencv"},
        "testsrc": {"count": 4, "width": 16, "height": 12},
        "encoder": {"location": str(tmp_path / "o.mp4")},
        "udpsink": {"port": 59999},
        "imagesink": {"location": str(tmp_path / "f_%03d.png")},
        "metasink": {"location": str(tmp_path / "m.jsonl")},
        "nullsink": {},
        "identity": {},
        "tee": {},
        "queue": {},
        "sidebyside": {},
        "tracker": {},
        "drawlandmarks": {},
    }


def test_every_node_has_a_contract_case(tmp_path):
    assert set(REGISTRY.names()) <= set(cases(tmp_path)), "add new nodes to the contract cases"


@pytest.mark.parametrize("type_name", REGISTRY.names())
def test_node_lifecycle(type_name, tmp_path):
    props = cases(tmp_path)[type_name]
    cls = REGISTRY.get(type_name)
    node = cls(cls.Props(**props), type_name)
    frames = make_frames(4, 16, 12)
    for f in frames:
        f.meta.update(landmarks=None, landmarks_raw=None, faces=[])
    if cls.is_source():
        node.out_caps = node.configure({})
        node.start()
        try:
            out = [f for _, f in zip(range(3), node.generate())]
        finally:
            node.stop()
        assert len(out) == 3 and all(f.image.ndim == 3 and f.image.dtype.name == "uint8" for f in out)
        return
    pads = [p for p in cls.inputs]
    if pads[0].endswith("_%u"):
        prefix = pads[0][:-2]
        pads = [f"{prefix}0", f"{prefix}1"]
    items = [(pad, f) for f in frames for pad in pads]
    out = run_node(node, items, caps={pad: caps_of(frames) for pad in pads})
    if cls.outputs:
        assert len(out) == len(frames)
        assert [f.index for f in out] == [f.index for f in frames]
    else:
        assert out == []
