"""``uavai scenario`` and ``uavai solve``: files written, docs/model.md §7 JSON, one-line errors (exit 2)."""

from __future__ import annotations

import itertools
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from uavai.cli import main
from uavai.cli._output import RESULT_KEYS, format_result

BROKEN_DIR = Path(__file__).parents[1] / "network" / "data" / "broken"
SPEC_KEYS = {"route", "skipped", "distance_m", "completion_time_s", "sum_rate_mbps", "plan_time_ms"}


def run(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_scenario_then_solve_json(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "s.json"
    code, out, err = run(capsys, "scenario", "--hotspots", "9", "--seed", "3", "--out", str(path))
    # the note of the file written is on stderr: stdout stays the command's data
    assert code == 0 and out == "" and err.startswith(f"wrote {path}: 9 hotspots of the test map (seed 3)")
    code, out, err = run(capsys, "solve", str(path), "--solver", "exact", "--json")
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert len(lines) == 1
    result = json.loads(lines[0])
    assert SPEC_KEYS <= set(result) and set(RESULT_KEYS) <= set(result)
    assert result["solver"] == "exact" and result["n_hotspots"] == 9

    # Cross-check the numbers from the file itself, independently of the package's metrics.
    doc = json.loads(path.read_text())
    hotspots = {h["id"]: h for h in doc["hotspots"]}
    assert sorted(result["route"] + result["skipped"]) == sorted(hotspots)
    points = [(doc["depot"]["x"], doc["depot"]["y"])]
    points += [(hotspots[h]["x"], hotspots[h]["y"]) for h in result["route"]]
    points += [points[0]]
    dist = sum(math.dist(a, b) for a, b in itertools.pairwise(points))
    assert result["distance_m"] == pytest.approx(dist, rel=1e-12)

    from uavai.network.scenario_io import load_scenario

    s = load_scenario(path)
    idx = [s.ids.index(h) for h in result["route"]]
    assert result["sum_rate_mbps"] == pytest.approx(sum(s.sum_rate_mbps[i] for i in idx), rel=1e-12)
    assert result["completion_time_s"] == pytest.approx(dist / 10.0 + sum(s.service_s[i] for i in idx),
                                                        rel=1e-12)
    assert result["objective"] == pytest.approx(0.9 * dist / 1000 - 0.1 * result["sum_rate_mbps"], rel=1e-12)


def test_solve_human_summary(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "s.json"
    run(capsys, "scenario", "--hotspots", "6", "--seed", "1", "--map", "train", "--out", str(path))
    code, out, _ = run(capsys, "solve", str(path), "--solver", "exact")
    assert code == 0
    assert out.splitlines()[0].startswith("6 hotspots: ") and "(exact)" in out.splitlines()[0]
    assert "route: depot -> h0" in out and "-> depot" in out
    assert "distance " in out and " Mbit/s" in out and "planned in " in out


def test_budget_makes_the_optimizer_drop_hotspots(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "s.json"
    run(capsys, "scenario", "--hotspots", "8", "--seed", "2", "--out", str(path))
    _, out, _ = run(capsys, "solve", str(path), "--solver", "exact", "--json")
    full = json.loads(out)
    budget = full["completion_time_s"] / 2
    _, out, _ = run(capsys, "solve", str(path), "--solver", "exact", "--json", "--budget", str(budget))
    cut = json.loads(out)
    assert cut["skipped"] and cut["completion_time_s"] <= budget + 1e-6


def test_scenario_same_seed_same_file(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    a, b, c = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "c.json"
    for path, seed in ((a, "5"), (b, "5"), (c, "6")):
        assert run(capsys, "scenario", "--hotspots", "20", "--seed", seed, "--out", str(path))[0] == 0
    assert a.read_bytes() == b.read_bytes() != c.read_bytes()


def test_empty_scenario_solves_to_an_empty_route(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "empty.json"
    path.write_text('{"depot": {"x": 1000, "y": 1000}, "hotspots": []}')
    code, out, _ = run(capsys, "solve", str(path), "--json")
    result = json.loads(out)
    assert code == 0 and result["route"] == [] and result["skipped"] == [] and result["distance_m"] == 0.0


def test_minimal_user_file_solves(capsys: pytest.CaptureFixture) -> None:
    minimal = Path(__file__).parents[1] / "network" / "data" / "valid" / "minimal.json"
    code, out, _ = run(capsys, "solve", str(minimal), "--json")
    assert code == 0 and sorted(json.loads(out)["route"]) == ["east", "north", "south-west"]


@pytest.mark.parametrize("name", sorted(p.name for p in BROKEN_DIR.iterdir()))
def test_broken_file_exit_2_one_line(name: str, capsys: pytest.CaptureFixture) -> None:
    code, out, err = run(capsys, "solve", str(BROKEN_DIR / name), "--json")
    assert code == 2 and out == ""
    assert err.startswith(f"error: {BROKEN_DIR / name}: ") and err.count("\n") == 1


@pytest.mark.parametrize(("args", "message"), [
    (["solve", "nowhere.json"], r"^error: nowhere\.json: no such file\n$"),
    (["scenario", "--hotspots", "0", "--out", "x.json"],
     r"^error: --hotspots: expected 1\.\.100,000, got 0\n$"),
    (["scenario", "--hotspots", "60", "--map", "train", "--out", "x.json"], r"1\.\.50 for the train map"),
])
def test_user_errors_exit_2_one_line(args, message, tmp_path: Path, capsys: pytest.CaptureFixture,
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, *args)
    assert code == 2 and out == ""
    assert re.search(message, err)
    assert not (tmp_path / "x.json").exists()


def test_unknown_solver_and_bad_budget(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "s.json"
    run(capsys, "scenario", "--hotspots", "3", "--out", str(path))
    code, _, err = run(capsys, "solve", str(path), "--solver", "nope")
    assert code == 2 and err.startswith("error: unknown solver 'nope'") and err.count("\n") == 1
    code, _, err = run(capsys, "solve", str(path), "--budget", "-5")
    assert code == 2 and "budget_s" in err and err.count("\n") == 1


def test_scenario_out_to_a_directory(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    code, _, err = run(capsys, "scenario", "--hotspots", "3", "--out", str(tmp_path))
    assert code == 2 and "cannot write" in err and err.count("\n") == 1


def test_format_result_lists_skipped() -> None:
    text = format_result({"route": ["a"], "skipped": ["b", "c"], "distance_m": 10.0,
                          "completion_time_s": 1.0, "sum_rate_mbps": 2.0, "objective": -0.1,
                          "plan_time_ms": 0.5, "n_hotspots": 3, "method": "ain"})
    assert text.splitlines()[:3] == ["3 hotspots: 1 served, 2 skipped (ain)", "route: depot -> a -> depot",
                                     "skipped: b, c"]


def test_real_entry_point_no_traceback() -> None:
    """The installed console entry point: exit 2, one line on stderr, nothing on stdout."""
    proc = subprocess.run([sys.executable, "-m", "uavai.cli", "solve", str(BROKEN_DIR / "nan_x.json"),
                           "--json"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [
        f"error: {BROKEN_DIR / 'nan_x.json'}: hotspots[3].x: expected a number in [0, 2000] "
        "(the area's width, params.width_m), got NaN"]


def test_help_does_not_import_heavy_modules() -> None:
    code = ("import sys, uavai.cli; heavy = [m for m in ('numpy', 'scipy', 'numba', 'matplotlib', "
            "'jsonschema') if m in sys.modules]; print(','.join(heavy))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == ""


@pytest.mark.parametrize(("args", "message"), [
    (["solve"], "error: Missing argument 'SCENARIO'. (see 'uavai solve --help')"),
    (["solve", "--zzqq", "x"], "error: No such option '--zzqq'. (see 'uavai solve --help')"),
    (["frob"], "error: No such command 'frob'."),
    (["reproduce", "--instances", "0"],
     "error: Invalid value for '--instances': 0 is not in the range x>=1. (see 'uavai reproduce --help')"),
    (["reproduce", "--quick", "--hotspots", "0"],
     "error: --hotspots: expected N in [1, 100] (the test map), got 0"),
    (["reproduce", "--quick", "--methods", "nope"], "error: --methods: unknown method 'nope'"),
])
def test_usage_errors_are_one_line_naming_the_option(capsys: pytest.CaptureFixture, tmp_path: Path,
                                                     args: list[str], message: str) -> None:
    if args[0] == "reproduce":
        args = [*args, "--out", str(tmp_path / "r")]
    code, out, err = run(capsys, *args)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith(message)
