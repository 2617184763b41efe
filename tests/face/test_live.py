"""Live pipelines: the load-time latency check, and a file played live end to end."""

import pytest

from conftest import ROOT, probe, run_cli
from streamreen import Pipeline, PipelineError, load_pipeline
from streamreen.testing import run_graph

from .synthetic import moving_clip, write_video

LIVE_FILE = ROOT / "pipelines" / "live-file.yaml"


@pytest.fixture(scope="module")
def clip_and_db(tmp_path_factory):
    folder = tmp_path_factory.mktemp("live")
    video = write_video(folder / "clip.mp4", [f.image for f in moving_clip(30)[0]])
    db = folder / "user.srcdb"
    run_graph(f"decoder location={video} ! tracker ! srcdb location={db}")
    return video, db


def test_budget_that_cannot_fit_is_refused_naming_each_node(clip_and_db, tmp_path):
    video, db = clip_and_db
    r = run_cli("run", str(LIVE_FILE), f"db={db}", f"input={video}", f"output={tmp_path}/o.mp4", "max_latency=200ms")
    assert r.returncode == 2
    assert "does not fit the latency budget of 200 ms" in r.stderr
    assert "cluster 200 ms" in r.stderr and "warp 100 ms" in r.stderr


def test_bad_max_latency_setting(clip_and_db, tmp_path):
    video, db = clip_and_db
    with pytest.raises(PipelineError, match="max_latency: expected milliseconds"):
        load_pipeline(LIVE_FILE, {"db": str(db), "input": str(video), "output": str(tmp_path / "o.mp4"), "max_latency": "soon"})


def test_file_played_live_end_to_end(clip_and_db, tmp_path):
    video, db = clip_and_db
    out = tmp_path / "o.mp4"
    graph = load_pipeline(LIVE_FILE, {"db": str(db), "input": str(video), "output": str(out), "max_latency": "1500ms"})
    assert graph.max_latency_ms == 1500 and graph.live
    report = Pipeline(graph, max_latency_ms=graph.max_latency_ms).run()
    assert report.declared_latency_ms == pytest.approx(300.0)
    assert probe(out)["video"] == 30 - report.dropped
    assert report.latency_ms()[2] < 1500 + 200


def test_live_pipelines_pass_the_camera_size_and_the_detection_scale_on(clip_and_db, tmp_path):
    video, db = clip_and_db
    graph = load_pipeline(LIVE_FILE, {"db": str(db), "input": str(video), "output": str(tmp_path / "o.mp4"), "detect_scale": "0.5"})
    assert graph.nodes["track"].props.detect_scale == 0.5 and graph.nodes["track"].props.detect_width == 640
    graph = load_pipeline(LIVE_FILE, {"db": str(db), "input": str(video), "output": str(tmp_path / "o.mp4"), "detect_width": "0"})
    assert graph.nodes["track"].props.detect_width == 0
    with pytest.raises(PipelineError) as info:
        load_pipeline(ROOT / "pipelines" / "live.yaml", {"db": str(db), "device": "/dev/video-none", "width": "8", "height": "720",
                                                         "detect_scale": "2", "output": str(tmp_path / "o.mp4")})
    problems = [str(p) for p in info.value.problems]
    assert any("'cam'" in p and "width" in p for p in problems), problems
    assert any("'track'" in p and "detect_scale" in p for p in problems), problems
    for name, params in (("camera-view.yaml", {"output": str(tmp_path / "c.mp4")}), ("camera-source-db.yaml", {"db": str(tmp_path / "u.srcdb")})):
        with pytest.raises(PipelineError) as info:
            load_pipeline(ROOT / "pipelines" / name, {**params, "device": "/dev/video-none", "width": "8"})
        problems = [str(p) for p in info.value.problems]
        assert not any("unknown parameter" in p for p in problems) and any("'cam'" in p and "width" in p for p in problems), problems
