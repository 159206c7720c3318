"""Demonstrations: optimal words, canonical orientation, determinism for any worker count, cache."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uavai.errors import ParameterError
from uavai.learning.demonstrations import CHUNK, canonical, make_demonstrations
from uavai.network.scenario import make_maps
from uavai.params import TSPWPParams


@pytest.fixture(scope="module")
def demos():
    return make_demonstrations(CHUNK + 30, 11, workers=1, progress=False)


def test_words_are_optimal_and_canonical(demos):
    train, _ = make_maps()
    depot = np.array([1000.0, 1000.0])
    w = TSPWPParams()
    assert len(demos.words) == demos.m == CHUNK + 30
    for m in range(0, demos.m, 37):
        word, act = demos.words[m], demos.active[m]
        assert set(word) <= {train.ids[i] for i in act}
        assert len(word) == len(set(word))
        assert word[0] < word[-1] or len(word) == 1                  # canonical orientation
        # brute force over all subsets and orders of the 5 hotspots: eq. 2 objective
        rate = dict(zip(demos.routes[m], demos.rate_mbps[m], strict=True))
        best = np.inf
        for k in range(len(act) + 1):
            for sub in itertools.permutations(act, k):
                if not set(sub) <= set(rate):
                    continue  # a dropped hotspot's rate is not recorded: skip subsets holding it
                pts = np.vstack([depot, train.centres[list(sub)], depot])
                km = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum() / 1000
                best = min(best, w.alpha * km - w.beta * sum(rate[i] for i in sub))
        n = len(word)
        pts = np.vstack([depot, train.centres[demos.routes[m, :n]], depot])
        km = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum() / 1000
        got = w.alpha * km - w.beta * demos.rate_mbps[m, :n].sum()
        assert got == pytest.approx(best, abs=1e-9)


def test_same_for_any_worker_count(demos):
    two = make_demonstrations(CHUNK + 30, 11, workers=2, progress=False)
    assert two.words == demos.words
    for name in ("routes", "rate_mbps", "service_s", "active"):
        assert np.array_equal(getattr(two, name), getattr(demos, name))
    other = make_demonstrations(40, 12, workers=1, progress=False)
    assert other.words != demos.words[:40]


def test_cache(tmp_path, demos):
    first = make_demonstrations(CHUNK + 30, 11, workers=1, progress=False, cache_dir=tmp_path)
    files = list(tmp_path.glob("demonstrations-*.npz"))
    assert len(files) == 1
    again = make_demonstrations(CHUNK + 30, 11, workers=1, progress=False, cache_dir=tmp_path)
    assert again.words == first.words == demos.words
    assert np.array_equal(again.service_s, demos.service_s)
    files[0].write_bytes(b"broken")                        # a damaged cache entry is recomputed
    fixed = make_demonstrations(CHUNK + 30, 11, workers=1, progress=False, cache_dir=tmp_path)
    assert fixed.words == demos.words
    make_demonstrations(30, 11, workers=1, progress=False, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("demonstrations-*.npz"))) == 2   # keyed by every parameter


def test_canonical():
    assert canonical(np.array([4, 1, 2])).tolist() == [2, 1, 4]
    assert canonical(np.array([1, 5, 2])).tolist() == [1, 5, 2]
    assert canonical(np.array([3])).tolist() == [3]


@pytest.mark.parametrize(("kwargs", "match"), [({"m": 0}, "examples"), ({"seed": -1}, "seed"),
                                               ({"workers": 0}, "workers"), ({"hotspots": 13}, "hotspots")])
def test_bad_parameters(kwargs, match):
    args = {"m": 10, "seed": 0, **kwargs}
    with pytest.raises(ParameterError, match=match):
        make_demonstrations(args.pop("m"), args.pop("seed"), progress=False, **args)


@pytest.mark.parametrize("damage", ["missing routes", "fewer rows", "wrong width", "bad index"])
def test_a_cache_entry_that_does_not_fit_its_key_is_recomputed(tmp_path, demos, damage):
    # a readable archive with the right key but arrays that do not belong to it (another version of
    # the code, a hand edit): recomputed, never a KeyError or a training set of the wrong size
    from uavai.archive import read_archive, write_archive

    make_demonstrations(CHUNK + 30, 11, workers=1, progress=False, cache_dir=tmp_path)
    (path,) = tmp_path.glob("demonstrations-*.npz")
    arrays, meta = read_archive(path, "demonstrations")
    if damage == "missing routes":
        del arrays["routes"]
    elif damage == "fewer rows":
        arrays = {k: (v[:10] if k in ("routes", "rate_mbps", "service_s", "active") else v)
                  for k, v in arrays.items()}
    elif damage == "wrong width":
        arrays = {k: (v[:, :3] if k in ("routes", "rate_mbps", "service_s", "active") else v)
                  for k, v in arrays.items()}
    else:
        arrays["routes"] = arrays["routes"] + 100
    write_archive(path, "demonstrations", arrays, meta)
    again = make_demonstrations(CHUNK + 30, 11, workers=1, progress=False, cache_dir=tmp_path)
    assert again.words == demos.words
    assert np.array_equal(again.routes, demos.routes)
