"""``uavai reproduce --config run.json`` re-runs a recorded run; ``reproduce`` writes results.parquet."""

from __future__ import annotations

import json
import shutil

import pytest

from uavai.cli import main
from uavai.experiments.runner import TIMING_COLUMNS, read_results
from uavai.experiments.tables import experiment_columns, read_parquet_table


def untimed(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def test_parquet_beside_csv_and_rerun_from_run_json(tiny_reproduction, tmp_path, capsys) -> None:
    """``tiny_reproduction`` (tests/experiments/conftest.py): a finished run with seed 3."""
    shutil.copytree(tiny_reproduction.folder / "cache", tmp_path / "cache")
    first = tiny_reproduction.folder / "out"
    args = ["--cache", str(tmp_path / "cache"), "--workers", "1", "--no-progress"]
    rows = read_results(first / "results.csv")
    columns = experiment_columns("static")
    names = [c for c, _ in columns]
    table = read_parquet_table(first / "results.parquet", columns)
    assert table == [tuple(r[c] for c in names) for r in rows]

    again = tmp_path / "again"
    assert main(["reproduce", "--config", str(first / "run.json"), "--out", str(again), *args]) == 0
    assert untimed(read_results(again / "results.csv")) == untimed(rows)
    a, b = (json.loads((d / "run.json").read_text()) for d in (first, again))
    assert a["run"] == b["run"] and a["run"]["seed"] == 3 and a["model"] == b["model"]
    loops = a["parameters"]["machine"]["numpy_float64_loops"]   # what can differ between hosts
    assert set(loops) == {"exp", "log", "log10", "log2", "power", "sqrt"} and all(loops.values())


@pytest.mark.parametrize(("extra", "expected"), [
    (["--quick"], "error: --quick: not used with --config"),
    (["--seed", "2"], "error: --seed: not used with --config"),
])
def test_config_with_other_options_is_one_error(tmp_path, capsys, extra, expected) -> None:
    (tmp_path / "run.json").write_text(json.dumps({"run": {"hotspots": [4], "instances": 1}}))
    run_json = str(tmp_path / "run.json")
    assert main(["reproduce", "--config", run_json, "--out", str(tmp_path / "o"), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(expected), err


@pytest.mark.parametrize(("content", "expected"), [
    (None, "no such file"),
    ("[]", "expected the run.json of a reproduction"),
    ("{not json", "not a readable JSON file"),
    ('{"run": {"hotspots": [4], "instance": 2}}', "run.instance: unknown key"),
    ('{"run": {"hotspots": [4], "scenario": {"width": 5}}}', "run.scenario: unknown key(s) width"),
    ('{"run": {"hotspots": [400]}}', "expected N in [1, 100]"),
])
def test_bad_run_json_is_one_error(tmp_path, capsys, content, expected) -> None:
    path = tmp_path / "run.json"
    if content is not None:
        path.write_text(content)
    assert main(["reproduce", "--config", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --config ") and expected in err[0], err
