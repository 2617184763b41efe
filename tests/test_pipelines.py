"""Every shipped pipeline validates with example parameters (and runs where it can here)."""

import pytest

from conftest import ROOT, probe
from streamreen import Pipeline, PipelineError, load_pipeline
from streamreen._yaml_loader import load_yaml

PIPELINES = ROOT / "pipelines"


def test_transcode_runs(clip_with_audio, tmp_path):
    out = tmp_path / "o.mp4"
    graph = load_pipeline(PIPELINES / "transcode.yaml", {"input": str(clip_with_audio), "output": str(out), "crf": "30"})
    Pipeline(graph).run()
    counts = probe(out)
    assert counts["video"] == 30 and counts["audio"] > 0


def test_camera_view_fails_only_on_the_missing_camera(tmp_path):
    with pytest.raises(PipelineError) as info:
        load_pipeline(PIPELINES / "camera-view.yaml", {"device": "/dev/video-none", "output": str(tmp_path / "c.mp4")})
    assert len(info.value.problems) == 1 and "cannot open camera" in str(info.value.problems[0])


@pytest.mark.parametrize("path", sorted(PIPELINES.glob("*.yaml")), ids=lambda p: p.name)
def test_pipeline_documents_itself(path):
    text = path.read_text()
    assert text.startswith(f"# {path.name}:"), "start with a comment naming the file and its purpose"
    assert "streamreen run pipelines/" in text, "show an example command at the top"


@pytest.mark.parametrize("path", sorted(PIPELINES.glob("*.yaml")), ids=lambda p: p.name)
def test_pipeline_file_is_well_formed(path):
    assert [str(p) for p in load_yaml(path).problems] == []
