"""Every reenactment pipeline lets the two compositors be compared on the same frames."""

from pathlib import Path

import pytest
import yaml

PIPELINES = Path(__file__).resolve().parents[3] / "pipelines"
REENACTING = [p for p in sorted(PIPELINES.glob("*.yaml")) if "type: blender" in p.read_text()]


def test_there_are_reenactment_pipelines():
    assert {"reenact.yaml", "live.yaml"} <= {p.name for p in REENACTING}


@pytest.mark.parametrize("path", REENACTING, ids=lambda p: p.name)
def test_blend_seam_shading_sockets_detail_and_highlights_are_parameters(path):
    spec = yaml.safe_load(path.read_text())
    for name in ("blend", "seam", "shading", "sockets", "detail", "highlights"):
        assert spec["params"][name].get("help"), f"{path.name}: no help for {name}"
    nodes = {n["type"]: n for n in spec["nodes"].values()}
    assert nodes["blender"]["blend"] == "${blend}" and nodes["blender"]["shading"] == "${shading}"
    assert nodes["blender"]["sockets"] == "${sockets}" and nodes["blender"]["detail"] == "${detail}"
    assert nodes["blender"]["highlights"] == "${highlights}"
    assert nodes["warper"]["seam"] == "${seam}"


@pytest.mark.parametrize("path", REENACTING, ids=lambda p: p.name)
def test_the_warpers_face_options_are_parameters(path):
    spec = yaml.safe_load(path.read_text())
    warper = next(n for n in spec["nodes"].values() if n["type"] == "warper")
    for name in ("glasses", "lips", "eyelids", "irises", "align"):
        assert spec["params"][name].get("help"), f"{path.name}: no help for {name}"
        assert warper[name] == f"${{{name}}}"
