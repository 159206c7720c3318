"""Atomic writes: all or nothing, usual permissions."""

from __future__ import annotations

import os
import stat

import pytest

from uavai.fileio import atomic_write, write_json


def test_write_json_creates_file_with_umask_permissions(tmp_path) -> None:
    path = tmp_path / "sub" / "a.json"
    write_json(path, {"x": 1})
    assert path.read_text() == '{\n  "x": 1\n}\n'
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask


def test_failed_write_leaves_old_file_and_no_temporary(tmp_path) -> None:
    path = tmp_path / "a.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError), atomic_write(path) as fh:
        fh.write("new, half")
        raise RuntimeError("killed")
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["a.txt"]


def test_nan_is_refused_and_nothing_written(tmp_path) -> None:
    path = tmp_path / "a.json"
    with pytest.raises(ValueError):
        write_json(path, {"x": float("nan")})
    assert not path.exists()


def test_os_errors_become_one_line_uavai_errors(tmp_path) -> None:
    """A target that is a directory, or a disk that fills up, is a UavaiError naming the file."""
    from uavai.errors import UavaiError

    folder = tmp_path / "taken"
    folder.mkdir()
    with pytest.raises(UavaiError, match=r"cannot write .*taken: it is a directory"):
        write_json(folder, {"x": 1})
    path = tmp_path / "a.txt"
    with pytest.raises(UavaiError, match=r"cannot write .*a\.txt: No space left on device"), \
            atomic_write(path) as fh:
        fh.write("half")
        raise OSError(28, "No space left on device")
    assert sorted(os.listdir(tmp_path)) == ["taken"]        # no temporary file left behind
