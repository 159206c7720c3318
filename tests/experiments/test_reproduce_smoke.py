"""Smoke run of ``uavai reproduce`` on a tiny configuration into a temporary folder."""

from __future__ import annotations

import json
import shutil

import pytest

from uavai.cli import main
from uavai.experiments.figures import label
from uavai.experiments.runner import COLUMNS, PAPER_METHODS, read_results
from uavai.planners import PLANNERS

METHODS = [m for m in PAPER_METHODS if m in PLANNERS]   # every paper method registered in this version


def test_pipeline_writes_every_output(tiny_reproduction) -> None:
    """``tiny_reproduction`` (tests/experiments/conftest.py): one finished run of every paper method."""
    out = tiny_reproduction.folder / "out"
    rows = read_results(out / "results.csv")
    assert len(rows) == 2 * 2 * len(METHODS)
    assert (out / "results.csv").read_text().splitlines()[0].split(",") == list(COLUMNS)
    assert {(r["n_hotspots"], r["instance"], r["method"]) for r in rows} == {
        (n, i, m) for n in (4, 7) for i in range(2) for m in METHODS}
    for r in rows:
        assert r["served"] + r["skipped"] == r["n_hotspots"]
        assert 0.0 <= r["similarity_pct"] <= 100.0
        assert len(r["route"].split()) == r["served"]
    pngs = ["trajectories.png", "sum_rate_completion.png"]
    if len(METHODS) > 1:
        pngs.append("similarity.png")
    if "ql" in METHODS:
        pngs.append("ql_learning_curve.png")
        assert (out / "ql_learning_curve.csv").stat().st_size > 0
    for name in pngs:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000, name
    report = (out / "report.md").read_text()
    for m in METHODS:
        assert label(m) in report
    for name in pngs:
        assert f"]({name})" in report
    assert "## Parameters" in report and '"examples": 40' in report
    if (out / "dynamic.csv").exists():
        assert "](dynamic.png)" in report and (out / "dynamic.png").stat().st_size > 5000
        assert "| 7 | ql |" in report or "ql" not in METHODS
    # the tables are the data's: the optimizer's mean completion time at N = 4 appears in the report
    opt4 = [r["completion_time_s"] for r in rows if r["method"] == "optimizer" and r["n_hotspots"] == 4]
    assert f"| 4 | {sum(opt4) / len(opt4):.0f} ± " in report
    run_json = json.loads((out / "run.json").read_text())
    assert run_json["run"]["hotspots"] == [4, 7]


def test_rerun_resumes_and_other_parameters_are_refused(tiny_reproduction, tmp_path, capsys) -> None:
    shutil.copytree(tiny_reproduction.folder, tmp_path, dirs_exist_ok=True)   # a finished run of run()
    run = tiny_reproduction.run
    first = (tmp_path / "out" / "results.csv").read_text()
    dynamic = tmp_path / "out" / "dynamic.csv"
    dyn_first = dynamic.read_text() if dynamic.exists() else None
    assert run(tmp_path) == 0                                   # everything done: nothing recomputed
    assert (tmp_path / "out" / "results.csv").read_text() == first
    if dyn_first is not None:                                   # its timing columns would differ if rerun
        assert dynamic.read_text() == dyn_first
    capsys.readouterr()
    assert run(tmp_path, "--seed", "4") == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "other parameters" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("args, message", [
    (["--hotspots", "4,x"], "--hotspots: expected comma-separated integers"),
    (["--methods", "nope"], "unknown method 'nope'"),
    (["--hotspots", "0"], "expected N in"),
    (["--methods", ","], "--methods: expected at least one method"),
    (["--methods", " "], "--methods: expected at least one method"),
])
def test_bad_options_are_one_line_errors(tmp_path, capsys, args, message) -> None:
    assert main(["reproduce", "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c"), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
