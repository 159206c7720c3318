"""Model files: identical round trip; every broken file is one clear ModelFileError."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from uavai import archive
from uavai.errors import ModelFileError
from uavai.learning import model_io
from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.world_model import learn_world_model


@pytest.fixture(scope="module")
def world():
    return learn_world_model(make_demonstrations(200, 3, workers=1, progress=False))


@pytest.fixture
def model_file(tmp_path, world):
    path = tmp_path / "model.npz"
    model_io.save_model(path, world, {"qtable": {"q": np.arange(6.0).reshape(2, 3), "v": np.array(1)}})
    return path


def test_round_trip_identical(model_file, world):
    bundle = model_io.load_model(model_file)
    a, b = world.to_arrays(), bundle.world.to_arrays()
    assert a.keys() == b.keys()
    for name in a:
        assert np.array_equal(a[name], b[name]), name
        assert a[name].dtype.kind == b[name].dtype.kind, name
    assert bundle.world.letters == world.letters
    assert bundle.world.meta == world.meta
    assert np.array_equal(bundle.world.pi, world.pi)
    assert set(bundle.extra) == {"qtable"}
    assert np.array_equal(bundle.extra["qtable"]["q"], np.arange(6.0).reshape(2, 3))


def test_missing_and_directory(tmp_path):
    with pytest.raises(ModelFileError, match="no such file"):
        model_io.load_model(tmp_path / "none.npz")
    with pytest.raises(ModelFileError, match="is a directory"):
        model_io.load_model(tmp_path)


def test_empty_file(tmp_path):
    (tmp_path / "e.npz").write_bytes(b"")
    with pytest.raises(ModelFileError, match="empty file"):
        model_io.load_model(tmp_path / "e.npz")


def test_truncated_file(tmp_path, model_file):
    data = model_file.read_bytes()
    for cut in (10, len(data) // 2, len(data) - 5):
        bad = tmp_path / f"cut{cut}.npz"
        bad.write_bytes(data[:cut])
        with pytest.raises(ModelFileError, match="truncated or corrupt"):
            model_io.load_model(bad)


def test_corrupt_bytes(tmp_path, model_file):
    data = bytearray(model_file.read_bytes())
    rng = np.random.default_rng(0)
    for k in rng.integers(100, len(data) - 100, 40):
        data[k] ^= 0xFF
    bad = tmp_path / "corrupt.npz"
    bad.write_bytes(bytes(data))
    with pytest.raises(ModelFileError):
        model_io.load_model(bad)


def test_foreign_files(tmp_path):
    text = tmp_path / "model.json"
    text.write_text('{"not": "a model"}')
    with pytest.raises(ModelFileError, match="unknown format"):
        model_io.load_model(text)
    plain = tmp_path / "plain.npz"
    np.savez(plain, a=np.arange(3))
    with pytest.raises(ModelFileError, match="no uavai header"):
        model_io.load_model(plain)
    other_zip = tmp_path / "other.npz"
    with zipfile.ZipFile(other_zip, "w") as z:
        z.writestr("readme.txt", "hello")
    with pytest.raises(ModelFileError, match="no uavai header"):
        model_io.load_model(other_zip)


@pytest.mark.parametrize("member, content", [
    ("__header__", b'{"format": "uavai-archive", "kind": "world-model", "version": 1, "meta": {}}'),
    ("__header__.npy", b"not an npy file"),
    ("world/letters.npy", b"not an npy file"),
])
def test_zip_members_that_are_not_arrays(tmp_path, member, content):
    # numpy hands back the raw bytes of a zip member that is not a .npy array: still one clear error
    path = tmp_path / "zipped.npz"
    with zipfile.ZipFile(path, "w") as z:
        if member.startswith("world/"):           # a proper header, then a member that is no array
            buf = io.BytesIO()
            header = b'{"format": "uavai-archive", "kind": "world-model", "version": 1, "meta": {}}'
            np.save(buf, np.frombuffer(header, dtype=np.uint8))
            z.writestr("__header__.npy", buf.getvalue())
        z.writestr(member, content)
    with pytest.raises(ModelFileError, match=r"zipped\.npz"):
        model_io.load_model(path)


def test_wrong_kind_and_version(tmp_path, monkeypatch):
    demos = tmp_path / "demos.npz"
    archive.write_archive(demos, "demonstrations", {"a": np.arange(2)})
    with pytest.raises(ModelFileError, match="is a 'demonstrations' file, expected a 'world-model'"):
        model_io.load_model(demos)
    monkeypatch.setattr(archive, "VERSION", 99)
    future = tmp_path / "future.npz"
    archive.write_archive(future, "world-model", {"a": np.arange(2)})
    monkeypatch.setattr(archive, "VERSION", 1)
    with pytest.raises(ModelFileError, match="version 99 is not supported"):
        model_io.load_model(future)


def test_missing_world_arrays(tmp_path):
    path = tmp_path / "hollow.npz"
    archive.write_archive(path, "world-model", {"world/letters": np.array(["depot"])}, {"world": {}})
    with pytest.raises(ModelFileError, match="corrupt world model"):
        model_io.load_model(path)


def test_cli_bad_model_is_one_line(tmp_path, capsys):
    from uavai.cli import main

    (tmp_path / "m.npz").write_bytes(b"PK\x03\x04garbage")
    (tmp_path / "s.json").write_text(
        '{"depot": {"x": 1000, "y": 1000}, "hotspots": [{"id": "a", "x": 500, "y": 500}]}')
    rc = main(["plan", str(tmp_path / "s.json"), "--model", str(tmp_path / "m.npz")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error: ") and "m.npz" in err and "corrupt" in err
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("name, make, message", [
    ("edge_mean", lambda v: np.full_like(v, np.nan), "edge_mean.*finite"),
    ("letter_cov", lambda v: np.full_like(v, np.inf), "letter_cov.*finite"),
    ("scale", lambda v: np.array([np.nan, 1.0]), "scale.*finite"),
    ("scale", lambda v: np.array([0.0, 1.0]), "scale.*> 0"),
    ("speed_mps", lambda v: np.array(0.0), "speed_mps.*> 0"),
    ("speed_mps", lambda v: np.array(np.nan), "speed_mps.*> 0"),
    ("obs_noise", lambda v: np.array(0.0), "obs_noise.*> 0"),
    ("counts", lambda v: -v, "counts.*>= 0"),
    ("edge_n", lambda v: -v, "edge_n.*>= 0"),
    ("word_counts", lambda v: v[:1], "word_counts has shape"),
    ("letters", lambda v: np.array(["depot", *(["h000"] * (len(v) - 1))]), "letters.*unique"),
    ("letter_cov", lambda v: np.broadcast_to(-np.eye(2), v.shape).copy(), "letter_cov.*covariance"),
    ("edge_cov", lambda v: v + np.array([[0.0, 1.0], [0.0, 0.0]]), "edge_cov.*covariance"),
    ("prior_cov", lambda v: -v, "prior_cov.*covariance"),
])
def test_corrupt_values_are_refused(tmp_path, world, name, make, message):
    # a well-formed archive whose numbers no learned model can have: one ModelFileError, never a
    # silent nonsense plan (NaN), a numpy warning or a crash of the numba kernels (zero speed)
    arrays = {"world/" + k: v for k, v in world.to_arrays().items()}
    arrays["world/" + name] = make(arrays["world/" + name])
    path = tmp_path / "bad.npz"
    archive.write_archive(path, "world-model", arrays, {"world": world.meta})
    with pytest.raises(ModelFileError, match="corrupt world model.*" + message):
        model_io.load_model(path)
