"""``uavai train`` on a chosen map, recorded in the model file; a foreign scenario warns once."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from uavai.cli import main
from uavai.learning.model_io import load_model
from uavai.network.scenario_io import load_scenario


def run(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def uniform_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("model") / "uniform.npz"
    assert main(["train", "--examples", "80", "--map", "uniform", "--map-size", "30", "--area", "3000x2500",
                 "--workers", "1", "--no-progress", "--out", str(path)]) == 0
    return path


def test_the_training_map_is_recorded_and_used(uniform_model: Path) -> None:
    bundle = load_model(uniform_model)
    recorded = bundle.meta["training_map"]
    assert recorded["kind"] == "uniform" and recorded["size"] == 30
    assert (recorded["width_m"], recorded["height_m"]) == (3000.0, 2500.0)
    from uavai.network.maps import MapSpec, area_params

    expect = MapSpec("uniform").build(area_params("3000x2500"), 30)
    assert bundle.world.letters[1:] == expect.ids
    np.testing.assert_array_equal(bundle.world.centres[1:], expect.centres)
    np.testing.assert_array_equal(bundle.world.centres[0], [1500.0, 1250.0])   # depot at the centre


def test_a_scenario_of_the_training_map_plans_silently(tmp_path: Path, capsys: pytest.CaptureFixture,
                                                        uniform_model: Path) -> None:
    s = tmp_path / "s.json"
    assert run(capsys, "scenario", "--hotspots", "20", "--map", "uniform", "--map-size", "30",
               "--area", "3000x2500", "--out", str(s))[0] == 0
    code, out, err = run(capsys, "plan", str(s), "--model", str(uniform_model), "--json")
    assert code == 0 and err == ""
    result = json.loads(out)
    known = load_model(uniform_model).world.known(*_ids_centres(s))
    assert result["novel_share"] == pytest.approx(float((~known).mean())) and result["novel_share"] <= 0.5


def _ids_centres(path: Path):
    sc = load_scenario(path)
    return list(sc.ids), sc.centres


def test_a_foreign_scenario_warns_once(tmp_path: Path, capsys: pytest.CaptureFixture,
                                       uniform_model: Path) -> None:
    s = tmp_path / "paper.json"
    assert run(capsys, "scenario", "--hotspots", "15", "--seed", "2", "--out", str(s))[0] == 0
    code, out, err = run(capsys, "plan", str(s), "--model", str(uniform_model), "--json")
    assert code == 0 and json.loads(out)["novel_share"] == 1.0
    assert err.count("\n") == 1 and err.startswith("warning: 15 of 15 hotspots (100 %) are novel")
    assert "area 2000 x 2000 m is not the training map's 3000 x 2500 m" in err
    code, out, err = run(capsys, "mission", str(s), "--model", str(uniform_model), "--json")
    assert code == 0 and json.loads(out)["novel_share"] == 1.0 and err.count("\n") == 1
    assert err.startswith("warning: ")


def test_another_area_alone_warns(tmp_path: Path, capsys: pytest.CaptureFixture, uniform_model: Path) -> None:
    # the training map's own hotspots, on a larger area: nothing novel, but the area differs
    s = tmp_path / "wide.json"
    doc = json.loads(_write(capsys, tmp_path, "--map", "uniform", "--map-size", "30", "--area",
                            "3000x2500").read_text())
    doc["params"]["width_m"] = 6000.0
    doc["depot"]["x"] = 1500.0
    s.write_text(json.dumps(doc))
    code, out, err = run(capsys, "plan", str(s), "--model", str(uniform_model), "--json")
    assert code == 0 and json.loads(out)["novel_share"] < 0.5
    assert err.startswith("warning: the scenario's area 6000 x 2500 m") and err.count("\n") == 1


def _write(capsys: pytest.CaptureFixture, tmp_path: Path, *args: str) -> Path:
    path = tmp_path / "base.json"
    assert run(capsys, "scenario", "--hotspots", "10", *args, "--out", str(path))[0] == 0
    return path


@pytest.mark.parametrize(("args", "message"), [
    (["--map-size", "2000"], "error: --map-size: a training map has 1..1000 hotspots, got 2,000"),
    (["--map", "train", "--map-size", "10"], "error: --map-size: the train map has 50 hotspots"),
    (["--map", "uniform", "--map-size", "3"], "error: --map-size: a training map needs at least 5"),
    (["--area", "5x5"], "error: --area: each side must be in"),
])
def test_train_refuses_bad_maps(tmp_path: Path, capsys: pytest.CaptureFixture, args: list[str],
                                message: str) -> None:
    out = tmp_path / "m.npz"
    code, stdout, err = run(capsys, "train", "--examples", "5", "--workers", "1", "--no-progress", *args,
                            "--out", str(out))
    assert code == 2 and stdout == "" and err.count("\n") == 1 and err.startswith(message), err
    assert not out.exists()
