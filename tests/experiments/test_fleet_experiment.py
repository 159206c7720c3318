"""The fleet section of uavai reproduce (docs/fleet.md)."""

from __future__ import annotations

import csv

from uavai.experiments.fleet import FleetConfig, fleet_config, fleet_section, run_fleet
from uavai.params import ScenarioParams


def test_config_follows_the_run() -> None:
    c = fleet_config((10, 20, 50), 5, 0, ("optimizer", "ain", "ain-paper", "ql"), ScenarioParams())
    assert c.hotspots == (20, 50) and c.methods == ("optimizer", "ain", "ql") and c.instances == 2
    c = fleet_config((10, 30), 50, 1, ("ain-paper",), ScenarioParams())
    assert c.hotspots == (30,) and c.methods == () and c.instances == 5


def test_section_writes_rows_figure_and_paragraph(tmp_path) -> None:
    config = FleetConfig(hotspots=(12,), uavs=(1, 2, 3), instances=2, methods=("optimizer",))
    body, figs = fleet_section(tmp_path, config, None)
    rows = list(csv.DictReader((tmp_path / "fleet.csv").open()))
    assert len(rows) == 1 * 2 * 3
    assert (tmp_path / "fleet.png").read_bytes()[:4] == b"\x89PNG" and figs[0][1] == "fleet.png"
    assert "| 12 | optimizer |" in body and "times shorter" in body
    spans = {int(r["uavs"]): float(r["makespan_s"]) for r in rows if r["instance"] == "0"}
    assert spans[1] > spans[2] > spans[3]
    assert fleet_section(tmp_path, FleetConfig(methods=()), None) is None


def test_rows_are_deterministic() -> None:
    config = FleetConfig(hotspots=(15,), uavs=(2,), instances=1, methods=("optimizer",))
    a, b = run_fleet(config), run_fleet(config)
    assert [r["makespan_s"] for r in a] == [r["makespan_s"] for r in b]


def test_serial_and_parallel_rows_agree(tmp_path) -> None:
    """One task per instance on a process pool: the rows (timing apart) equal the serial run's, with
    the model read in the workers and planners made afresh per instance."""
    from concurrent.futures import ProcessPoolExecutor

    from uavai.learning.model_io import load_model
    from uavai.learning.training import train_model

    path = tmp_path / "m.npz"
    train_model(path, 60, 0, workers=1, progress=False)
    config = FleetConfig(hotspots=(8, 12), uavs=(1, 2), instances=2, methods=("optimizer", "ain", "ql"))

    def untimed(rows):
        return [{k: v for k, v in r.items() if k != "plan_ms"} for r in rows]

    serial = run_fleet(config, load_model(path))
    with ProcessPoolExecutor(2) as pool:
        parallel = run_fleet(config, model_path=path, executor=pool)
    assert len(serial) == 2 * 2 * 2 * 3
    assert untimed(serial) == untimed(parallel)
    assert [(r["n_hotspots"], r["instance"], r["uavs"]) for r in parallel] == sorted(
        (r["n_hotspots"], r["instance"], r["uavs"]) for r in parallel)
