"""What the repository holds: no media from the shared footage or from runs on it."""

import shutil
import subprocess

import pytest

from conftest import ROOT

MEDIA = (".mp4", ".mov", ".mkv", ".avi", ".webm", ".srcdb", ".npz", ".wav", ".aac")


def tracked_files() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stderr
    return out.stdout.splitlines()


def test_no_videos_or_databases_are_tracked():
    media = [name for name in tracked_files() if name.lower().endswith(MEDIA)]
    assert media == [], f"media files in the repository (footage and results stay outside it): {media}"


def test_pictures_are_only_the_docs_images():
    pictures = [name for name in tracked_files() if name.lower().endswith((".png", ".jpg", ".jpeg"))]
    assert pictures and all(name.startswith("docs/images/") for name in pictures), pictures
