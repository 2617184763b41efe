"""Every shipped pipeline validates with example parameters (and runs where it can here)."""

import re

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


def documented_runs():
    """Every ``streamreen run pipelines/NAME.yaml key=value ...`` in the pipelines' headers,
    the README and docs/, as (where, pipeline file, [keys])."""
    found = []
    for doc in [*sorted(PIPELINES.glob("*.yaml")), ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for number, line in enumerate(doc.read_text().splitlines(), 1):
            for name, args in re.findall(r"streamreen run pipelines/([\w-]+\.yaml)((?: +\[?[\w-]+=[^ `|\]]*\]?)*)", line):
                found.append((f"{doc.name}:{number}", PIPELINES / name, re.findall(r"([\w-]+)=", args)))
    return found


@pytest.mark.parametrize("where, path, keys", documented_runs(), ids=lambda v: v if isinstance(v, str) else "")
def test_documented_commands_name_parameters_the_pipeline_takes(where, path, keys):
    assert path.is_file(), f"{where}: no pipeline {path.name}"
    params = load_yaml(path).params
    assert keys and set(keys) <= set(params), f"{where}: {path.name} takes {sorted(params)}, not {sorted(set(keys) - set(params))}"
