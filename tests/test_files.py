"""The core's output-file helpers."""

import pytest

from streamreen import check_output_folder, part_path, write_atomic


def test_write_atomic_leaves_only_the_finished_file(tmp_path):
    target = tmp_path / "report.json"
    write_atomic(target, '{"a": 1}')
    write_atomic(tmp_path / "blob.bin", b"\x00\x01")
    assert target.read_text() == '{"a": 1}' and (tmp_path / "blob.bin").read_bytes() == b"\x00\x01"
    assert part_path(target) == tmp_path / ".report.json.part" and not list(tmp_path.glob(".*.part"))


def test_check_output_folder(tmp_path):
    check_output_folder(tmp_path / "x.mp4")
    with pytest.raises(ValueError, match="report folder does not exist"):
        check_output_folder(tmp_path / "missing" / "r.json", "report")
