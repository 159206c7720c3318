"""Damaged model files (docs/limits.md): bounded parsing, values and consistency of words, letters and
Q-table checked; one ModelFileError line, no numpy warning, never a plan on a damaged model."""

from __future__ import annotations

import io
import json
import warnings
import zipfile

import numpy as np
import pytest

from uavai import archive
from uavai.errors import ModelFileError
from uavai.learning import model_io
from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.qlearning import train_qtable
from uavai.learning.world_model import learn_world_model
from uavai.planners import make_planner


@pytest.fixture(scope="module")
def trained():
    demos = make_demonstrations(200, 4, workers=1, progress=False)
    world = learn_world_model(demos)
    qtable = train_qtable(demos.words, np.random.default_rng(0), letters=world.letters)
    return world, qtable


def _write(path, world, qtable, change=None, qchange=None):
    arrays = {"world/" + k: v for k, v in world.to_arrays().items()}
    q = qtable.to_arrays()
    if change:
        name, fn = change
        arrays["world/" + name] = fn(arrays["world/" + name])
    if qchange:
        name, fn = qchange
        q[name] = fn(q[name])
    arrays.update({"extra/qtable/" + k: v for k, v in q.items()})
    archive.write_archive(path, "world-model", arrays, {"world": world.meta, "sections": ["qtable"]})
    return path


def _load_and_plan(path):
    bundle = model_io.load_model(path)
    return make_planner("ql", bundle, seed=0)


def test_the_undamaged_file_loads_and_plans(tmp_path, trained):
    _load_and_plan(_write(tmp_path / "ok.npz", *trained))


def _pad_inside(words):
    w = words.copy()
    row = int(np.argmax((w >= 0).sum(axis=1)))
    w[row, 2] = -1
    return w


def _rename(letters):
    out = letters.copy()
    out[3] = "h999"
    return out


@pytest.mark.parametrize("change, message", [
    (("words", _pad_inside), "padding|depot"),
    (("letters", _rename), "renamed"),
    (("centres", lambda c: c + np.array([[0.0, 0.0]] + [[5.0, 0.0]] * (len(c) - 1))), "moved"),
    (("counts", lambda c: c * 2), "counts do not match"),
    (("obs_noise", lambda v: np.array(1e300)), "obs_noise"),
    (("scale", lambda v: np.array([1e-320, 1.0])), "scale"),
    (("edge_mean", lambda v: v.astype(complex)), "edge_mean must hold real numbers"),
    (("speed_mps", lambda v: np.array(1e-320)), "speed_mps"),
    (("edge_mean", lambda v: np.full_like(v, 1e300)), "edge_mean"),
])
def test_damaged_world_models_are_refused(tmp_path, trained, change, message):
    path = _write(tmp_path / "bad.npz", *trained, change=change)
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # a numpy warning before the error is a failure too
        with pytest.raises(ModelFileError, match=message):
            model_io.load_model(path)


@pytest.mark.parametrize("qchange, message", [
    (("q", lambda q: np.full_like(q, 1e308)), r"\|Q\|"),
    (("letters", _rename), "letters differ"),
])
def test_damaged_q_tables_are_refused_when_planning(tmp_path, trained, qchange, message):
    path = _write(tmp_path / "bad.npz", *trained, qchange=qchange)
    with pytest.raises(ModelFileError, match=message):
        _load_and_plan(path)


def _with_header(tmp_path, header_bytes: bytes):
    path = tmp_path / "h.npz"
    buf = io.BytesIO()
    np.save(buf, np.frombuffer(header_bytes, dtype=np.uint8))
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("__header__.npy", buf.getvalue())
    return path


def test_deep_and_huge_headers_are_one_error(tmp_path, monkeypatch):
    deep = _with_header(tmp_path, b"[" * 100_000 + b"]" * 100_000)
    with pytest.raises(ModelFileError, match="corrupt uavai header"):
        model_io.load_model(deep)
    monkeypatch.setattr(archive, "MAX_HEADER_BYTES", 1000)
    big = _with_header(tmp_path, json.dumps({"format": "uavai-archive", "x": "a" * 5000}).encode())
    with pytest.raises(ModelFileError, match="header larger than"):
        model_io.load_model(big)


def test_archives_that_unpack_too_large_are_refused_before_unpacking(tmp_path, monkeypatch, trained):
    path = _write(tmp_path / "ok.npz", *trained)
    monkeypatch.setattr(archive, "MAX_ARCHIVE_BYTES", 1000)
    with pytest.raises(ModelFileError, match="GiB of arrays"):
        model_io.load_model(path)
