"""The face pipelines of ``pipelines/`` run end to end on a synthetic clip, as their headers
show (reenact.yaml and live-file.yaml have their own tests)."""

import json

import av
import pytest

from conftest import ROOT, probe, run_cli

from .synthetic import moving_clip, write_video

PIPELINES = ROOT / "pipelines"


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    frames, _ = moving_clip(24, dx=2.0, dy=0.5, angle=0.5, scale=0.004)
    return write_video(tmp_path_factory.mktemp("clip") / "clip.mp4", [f.image for f in frames])


def run(tmp_path, name, **params):
    r = run_cli("run", str(PIPELINES / name), *[f"{k}={v}" for k, v in params.items()], cwd=tmp_path,
                env={"STREAMREEN_CACHE": str(tmp_path / "cache")})
    assert r.returncode == 0, r.stderr
    return r


def test_self_reenact(clip, tmp_path):
    run(tmp_path, "self-reenact.yaml", video=clip, output=tmp_path / "o.mp4", report=tmp_path / "r.json")
    assert probe(tmp_path / "o.mp4")["video"] == 24
    clusters = json.loads((tmp_path / "r.json").read_text())["clusters"]
    assert clusters[-1]["end"] == 23 and all(c["start"] <= c["source_frame"] <= c["end"] for c in clusters)


def test_run_report_writes_the_matchers_clusters(clip, tmp_path):
    run_cli_ok = run_cli("run", str(PIPELINES / "reenact.yaml"), f"source={clip}", f"target={clip}", f"output={tmp_path / 'o.mp4'}",
                         "--report", str(tmp_path / "r.json"), cwd=tmp_path, env={"STREAMREEN_CACHE": str(tmp_path / "cache")})
    assert run_cli_ok.returncode == 0, run_cli_ok.stderr
    assert json.loads((tmp_path / "r.json").read_text())["clusters"][-1]["end"] == 23


def test_preview_shows_three_pictures_side_by_side(clip, tmp_path):
    run(tmp_path, "preview.yaml", source=clip, target=clip, output=tmp_path / "p.mp4")
    with av.open(str(tmp_path / "p.mp4")) as c, av.open(str(clip)) as original:
        assert c.streams.video[0].codec_context.width == 3 * original.streams.video[0].codec_context.width
    assert probe(tmp_path / "p.mp4")["video"] == 24


def test_track_writes_landmarks_and_a_drawn_video(clip, tmp_path):
    run(tmp_path, "track.yaml", input=clip)
    records = [json.loads(line) for line in (tmp_path / "landmarks.jsonl").read_text().splitlines()]
    assert len(records) == 24 and all(len(r["landmarks"]) == 68 for r in records)
    assert probe(tmp_path / "tracked.mp4")["video"] == 24
