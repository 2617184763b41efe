"""The core's file helpers."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import exited_pid
from streamreen import check_input_file, check_output_folder, part_path, stale_parts, write_atomic
from streamreen._files import _host


def test_write_atomic_leaves_only_the_finished_file(tmp_path):
    target = tmp_path / "report.json"
    write_atomic(target, '{"a": 1}')
    write_atomic(tmp_path / "blob.bin", b"\x00\x01")
    assert target.read_text() == '{"a": 1}' and (tmp_path / "blob.bin").read_bytes() == b"\x00\x01"
    assert part_path(target) == tmp_path / f".report.json.{_host()}.{os.getpid()}.part" and not list(tmp_path.glob(".*.part"))


def test_write_atomic_removes_what_killed_writers_left(tmp_path):
    left = part_path(tmp_path / "report.json", exited_pid())
    left.write_text('{"half": ')
    write_atomic(tmp_path / "report.json", "{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json"]


def test_a_failed_write_leaves_neither_file(tmp_path, monkeypatch):
    def full_disk(self, data):
        with open(self, "wb") as f:
            f.write(data[:2])
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Path, "write_bytes", full_disk)
    with pytest.raises(OSError, match="No space left on device: '.*/blob.bin'"):
        write_atomic(tmp_path / "blob.bin", b"\x00\x01\x02")
    assert not list(tmp_path.iterdir())


def test_two_processes_never_share_a_temporary_name(tmp_path):
    target = tmp_path / "cache.srcdb"
    other = subprocess.run([sys.executable, "-c", f"from streamreen import part_path; print(part_path({str(target)!r}))"],
                           capture_output=True, text=True, check=True).stdout.strip()
    assert other != str(part_path(target)) and other.startswith(str(tmp_path / ".cache.srcdb."))


@pytest.mark.skipif(os.name != "posix", reason="processes are probed with POSIX signals")
def test_stale_parts_are_those_of_this_hosts_processes_no_longer_running(tmp_path):
    target = tmp_path / "out[1].mp4"
    dead = part_path(target, exited_pid())
    other_host = dead.name.replace(f".{_host()}.", ".another-host.")
    for name in (dead.name, part_path(target).name, dead.with_suffix(".remux").name, other_host,
                 part_path(tmp_path / "other.mp4", exited_pid()).name, ".out[1].mp4.x.part"):
        (tmp_path / name).write_bytes(b"")
    assert stale_parts(target) == [dead]
    assert stale_parts(target, ".remux") == [dead.with_suffix(".remux")]


def test_check_output_folder(tmp_path):
    check_output_folder(tmp_path / "x.mp4")
    (tmp_path / "taken.mp4").mkdir()
    with pytest.raises(ValueError, match="output is a folder, not a file: .*taken.mp4"):
        check_output_folder(tmp_path / "taken.mp4")
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(ValueError, match="output folder is a file, not a folder: .*notes.txt"):
        check_output_folder(tmp_path / "notes.txt" / "o.mp4")
    with pytest.raises(ValueError, match="report folder does not exist"):
        check_output_folder(tmp_path / "missing" / "r.json", "report")


def test_check_input_file_says_folder_or_missing(tmp_path):
    (tmp_path / "m.onnx").write_bytes(b"x")
    check_input_file(tmp_path / "m.onnx", "model", "a model")
    with pytest.raises(ValueError, match=r"^model is a folder, not a model: "):
        check_input_file(tmp_path, "model", "a model")
    with pytest.raises(ValueError, match=r"^model file not found: .*none.onnx; see the docs$"):
        check_input_file(tmp_path / "none.onnx", "model", "a model", missing="model file", hint="; see the docs")
