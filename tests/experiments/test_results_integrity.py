"""Results folders: repeated rows are repaired, contradictory ones and a run.json of the wrong shape
are one clean error; temporary files of a killed run are removed by the next one."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from uavai.errors import UavaiError
from uavai.experiments.reproduce import ReproduceConfig, reproduce
from uavai.experiments.runner import COLUMNS, ExperimentConfig, read_results, run_experiment
from uavai.fileio import atomic_write, remove_stale_temporaries


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    path = tmp_path_factory.mktemp("res") / "results.csv"
    run_experiment(ExperimentConfig((5,), 2, 0, ("optimizer",)), path)
    return path.read_text(encoding="utf-8").splitlines()


def test_a_repeated_row_is_kept_once(tmp_path, results):
    path = tmp_path / "results.csv"
    path.write_text("\n".join([*results, results[1]]) + "\n", encoding="utf-8")
    rows = read_results(path)
    assert len(rows) == len(results) - 1
    again = run_experiment(ExperimentConfig((5,), 2, 0, ("optimizer",)), path)
    assert len(again) == 2
    assert len(path.read_text(encoding="utf-8").splitlines()) == 3      # repaired on disk


def test_a_contradictory_row_is_an_error(tmp_path, results):
    fields = results[1].split(",")
    fields[COLUMNS.index("distance_m")] = "1.5"
    path = tmp_path / "results.csv"
    path.write_text("\n".join([*results, ",".join(fields)]) + "\n", encoding="utf-8")
    with pytest.raises(UavaiError, match=r"lines 2 and 4: .* disagree on distance_m"):
        read_results(path)


def test_a_non_finite_row_is_an_error(tmp_path, results):
    fields = results[1].split(",")
    fields[COLUMNS.index("distance_m")] = "inf"
    path = tmp_path / "results.csv"
    path.write_text("\n".join([results[0], ",".join(fields), results[2]]) + "\n", encoding="utf-8")
    with pytest.raises(UavaiError, match="distance_m is inf"):
        read_results(path)


@pytest.mark.parametrize("content", ["[]", "3", '"x"', "null", "[" * 100_000])
def test_run_json_of_the_wrong_shape_is_one_error(tmp_path, content):
    out = tmp_path / "r"
    out.mkdir()
    (out / "run.json").write_text(content, encoding="utf-8")
    (out / "results.csv").write_text("", encoding="utf-8")
    config = ReproduceConfig.quick(methods=("optimizer",), hotspots=(5,), instances=1)
    with pytest.raises(UavaiError, match=r"run\.json"):
        reproduce(out, config, workers=1, progress=False, log=lambda s: None)


def test_reproduce_out_under_a_regular_file_is_one_error(tmp_path):
    (tmp_path / "file").write_text("x", encoding="utf-8")
    config = ReproduceConfig.quick(methods=("optimizer",), hotspots=(5,), instances=1)
    with pytest.raises(UavaiError, match="--out"):
        reproduce(tmp_path / "file" / "sub", config, workers=1, progress=False, log=lambda s: None)


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_stale_temporaries_of_a_dead_process_are_removed(tmp_path):
    dead = _dead_pid()
    stale = tmp_path / f".trajectories.png.{dead}.abc123_x.tmp"
    other = tmp_path / f".dynamic.png.{dead}.zz9.tmp"
    mine = tmp_path / f".report.md.{os.getpid()}.q1.tmp"      # a live writer's file stays
    for f in (stale, other, mine):
        f.write_text("half", encoding="utf-8")
    with atomic_write(tmp_path / "trajectories.png") as fh:    # the next write of that file removes it
        fh.write("new")
    assert not stale.exists() and other.exists() and mine.exists()
    assert remove_stale_temporaries(tmp_path) == 1             # the folder sweep removes the other one
    assert not other.exists() and mine.exists()


def test_atomic_write_names_its_temporary_with_its_pid(tmp_path):
    with atomic_write(tmp_path / "a.txt") as fh:
        names = os.listdir(tmp_path)
        fh.write("x")
    assert len(names) == 1 and names[0].startswith(f".a.txt.{os.getpid()}.") and names[0].endswith(".tmp")
    assert json.dumps(sorted(os.listdir(tmp_path))) == '["a.txt"]'


def test_no_output_file_holds_a_non_finite_number(tmp_path):
    """Every CSV, JSON and Markdown file of a run is free of nan/inf (a missing value is empty or '-')."""
    import re

    out = tmp_path / "r"
    config = ReproduceConfig.quick(methods=("optimizer",), hotspots=(5,), instances=1)
    reproduce(out, config, workers=1, progress=False, log=lambda s: None)
    pattern = re.compile(r"(?<![A-Za-z_])(nan|NaN|inf|Infinity)(?![A-Za-z_])")
    for f in out.iterdir():
        if f.suffix in (".csv", ".json", ".md"):
            text = f.read_text(encoding="utf-8")
            assert not pattern.search(text), (f.name, pattern.search(text))
    again = reproduce(out, config, workers=1, progress=False, log=lambda s: None)   # reads dynamic.csv back
    assert again.exists()
