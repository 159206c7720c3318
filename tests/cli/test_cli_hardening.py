"""Hostile command lines (docs/limits.md): every one is exit 2 with exactly one ``error:`` line; output
targets that are not regular files are refused untouched; sizes are bounded before work starts."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from uavai import planners
from uavai.cli import main
from uavai.cli._output import check_finite
from uavai.errors import UavaiError

SRC = str(Path(__file__).parents[2] / "src")


def run(capsys, *args) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def one_error(code: int, err: str) -> bool:
    lines = err.splitlines()
    return code == 2 and len(lines) == 1 and lines[0].startswith("error: ")


@pytest.fixture
def scenario_file(tmp_path, capsys):
    path = tmp_path / "s.json"
    assert main(["scenario", "--hotspots", "5", "--seed", "1", "--out", str(path)]) == 0
    capsys.readouterr()                 # its note (wrote ...) is not the tested command's output
    return path


@pytest.mark.parametrize("command", [
    ["scenario", "--hotspots", "3", "--out"],
    ["train", "--examples", "1", "--workers", "1", "--no-progress", "--out"],
    ["mission", "{scenario}", "--method", "optimizer", "--trajectory"],
    ["mission", "{scenario}", "--method", "optimizer", "--animate"],
])
@pytest.mark.parametrize("target", ["device", "fifo", "directory", "empty"])
def test_output_targets_that_are_not_regular_files_are_refused_untouched(
        capsys, tmp_path, scenario_file, command, target):
    if target == "device":
        path = "/dev/null"
    elif target == "fifo":
        path = str(tmp_path / "fifo")
        os.mkfifo(path)
    elif target == "directory":
        path = str(tmp_path / "folder")
        os.mkdir(path)
    else:
        path = ""
    before = os.stat(path) if path else None
    args = [a.replace("{scenario}", str(scenario_file)) for a in command] + [path]
    code, _, err = run(capsys, *args)
    assert one_error(code, err), err
    if before is not None:
        after = os.stat(path)
        assert (after.st_mode, after.st_ino, after.st_rdev) == (before.st_mode, before.st_ino, before.st_rdev)
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


@pytest.mark.parametrize("args", [
    ["mission", "{dir}", "--method", "optimizer"],
    ["mission", "{missing}", "--method", "optimizer"],
    ["plan", "{scenario}", "--model", "{dir}"],
    ["plan", "{scenario}", "--model", "{missing}"],
    ["mission", "{scenario}", "--model", "{dir}"],
    ["solve", "{dir}"],
    ["solve", ""],
    ["train", "--examples", "100000000000000000000", "--out", "{tmp}/m.npz"],
    ["train", "--examples", "10", "--workers", "1000000", "--out", "{tmp}/m.npz"],
    ["reproduce", "--workers", "1000000", "--out", "{tmp}/r"],
    ["reproduce", "--examples", "100000000000000000000", "--out", "{tmp}/r"],
    ["reproduce", "--instances", "100000000000000000000", "--out", "{tmp}/r"],
    ["reproduce", "--quick", "--out", ""],
    ["reproduce", "--quick", "--out", "{scenario}/sub"],
    ["solve", "{scenario}", "--seed", "x"],
    ["solve", "{scenario}", "--no-such-option"],
    ["mission", "{scenario}", "--method", "optimizer", "--slot", "nan"],
    ["mission", "{scenario}", "--method", "optimizer", "--deadline", "inf"],
    ["solve", "{scenario}", "--budget", "nan"],
])
def test_bad_arguments_are_one_error_line(capsys, tmp_path, scenario_file, args):
    (tmp_path / "d").mkdir()
    subst = {"{dir}": str(tmp_path / "d"), "{missing}": str(tmp_path / "nope"),
             "{scenario}": str(scenario_file), "{tmp}": str(tmp_path)}
    for k, v in subst.items():
        args = [a.replace(k, v) for a in args]
    code, _, err = run(capsys, *args)
    assert one_error(code, err), err
    assert "Traceback" not in err and "Usage:" not in err


def test_reproduce_on_a_read_only_folder_is_one_line(capsys, tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root writes anywhere")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    code, _, err = run(capsys, "reproduce", "--quick", "--out", ro / "r", "--no-progress")
    assert one_error(code, err)


def test_ain_on_too_many_hotspots_is_refused_before_planning(capsys, monkeypatch, scenario_file):
    monkeypatch.setitem(planners.MAX_HOTSPOTS_BY_METHOD, "ain", 3)
    code, _, err = run(capsys, "plan", scenario_file, "--method", "ain", "--model", "whatever.npz")
    assert one_error(code, err) and "at most 3" in err
    code, _, err = run(capsys, "mission", scenario_file, "--method", "ain", "--model", "whatever.npz")
    assert one_error(code, err) and "at most 3" in err


def test_non_finite_results_are_an_error_not_output():
    check_finite({"route": ["a"], "distance_m": 1.0})
    with pytest.raises(UavaiError, match=r"distance_m is inf"):
        check_finite({"route": ["a"], "distance_m": float("inf")})
    with pytest.raises(UavaiError, match=r"visits\[1\]\.t is nan"):
        check_finite({"visits": [{"t": 0.0}, {"t": float("nan")}]})


def test_undecodable_names_and_text_are_escaped_not_a_traceback(tmp_path):
    """A file name that is not UTF-8 (a surrogate escape in argv) prints escaped, exit 0."""
    name = os.fsdecode(b"\xff.json")
    env = {**os.environ, "PYTHONPATH": SRC, "PYTHONIOENCODING": "utf-8"}
    r = subprocess.run([sys.executable, "-m", "uavai", "scenario", "--hotspots", "2", "--out", name],
                       cwd=tmp_path, capture_output=True, text=True, env=env, errors="replace", timeout=120)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert r.stderr.startswith("wrote ") and r.stderr.count("\n") == 1     # the file's note, escaped
    assert len(json.loads(Path(tmp_path, name).read_bytes())["hotspots"]) == 2
    # an id holding a lone surrogate: one error line (escaped), not a UnicodeEncodeError traceback
    doc = json.loads(Path(tmp_path, name).read_bytes())
    doc["hotspots"][0]["id"] = "\udc00"
    (tmp_path / "bad.json").write_text(json.dumps(doc), encoding="ascii")
    for command in (["solve", "bad.json"], ["mission", "bad.json", "--method", "optimizer"]):
        r = subprocess.run([sys.executable, "-m", "uavai", *command], cwd=tmp_path, capture_output=True,
                           text=True, env=env, timeout=120)
        assert one_error(r.returncode, r.stderr) and "surrogate" in r.stderr, r.stderr


def test_dense_solvers_past_their_limit_are_one_error_line(capsys, monkeypatch, scenario_file):
    import dataclasses

    from uavai.routing.solvers import registry as solvers

    spec = dataclasses.replace(solvers.solvers()["two-opt"], max_n=3)
    monkeypatch.setitem(solvers._REGISTRY, "two-opt", spec)
    monkeypatch.setattr(solvers, "MAX_DENSE_HOTSPOTS", 3)
    code, _, err = run(capsys, "solve", scenario_file, "--solver", "two-opt")
    assert one_error(code, err) and "at most 3 hotspots, got 5" in err and "ils" in err
    code, _, err = run(capsys, "solve", scenario_file, "--solver", "ils")
    assert code == 0


def test_methods_past_the_dense_bound_are_refused_before_planning(capsys, monkeypatch, scenario_file):
    from uavai import params

    monkeypatch.setattr(params, "MAX_DENSE_HOTSPOTS", 3)
    code, _, err = run(capsys, "plan", scenario_file, "--method", "optimizer")
    assert one_error(code, err) and "at most 3" in err and "uavai solve" in err
    code, _, err = run(capsys, "mission", scenario_file, "--method", "optimizer")
    assert one_error(code, err) and "at most 3" in err
