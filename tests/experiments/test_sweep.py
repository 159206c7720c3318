"""Parameter sweeps: the config format and its errors, the table, resume, serial == Dask."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from uavai.errors import ParameterError, UavaiError
from uavai.experiments.sweep import (
    read_csv_table,
    read_parquet_table,
    run_sweep,
    table_columns,
    timing_columns,
)
from uavai.experiments.sweep_config import parse_sweep_config

SRC = Path(__file__).resolve().parents[2] / "src"
NEAREST = Path(__file__).resolve().parents[2] / "examples" / "nearest_neighbour.py"

TOML = """
[sweep]
hotspots = [4, 6]
instances = 2
seeds = [3]
methods = ["optimizer"]
metrics = ["completion_time_s", "distance_m"]

[base]
channel.los_model = "urban"

[grid]
uav.altitude_m = [100.0, 300.0]
scenario.users_mean = [10.0, 30]
"""


def config_of(text: str):
    import tomllib

    return parse_sweep_config(tomllib.loads(text))


def untimed(run_or_rows, columns, experiment="static"):
    names = [c for c, _ in columns]
    drop = {names.index(c) for c in timing_columns(experiment)}
    return [tuple(v for k, v in enumerate(r) if k not in drop) for r in run_or_rows]


def test_points_are_the_grid_with_base_values_and_typed_columns() -> None:
    config = config_of(TOML)
    points = config.points()
    assert config.swept == ("uav.altitude_m", "scenario.users_mean")
    assert [dict(p.values) for p in points] == [
        {"uav.altitude_m": a, "scenario.users_mean": u} for a in (100.0, 300.0) for u in (10.0, 30.0)]
    assert all(p.channel.los_model == "urban" and p.root_seed == 3 for p in points)
    assert points[3].uav.altitude_m == 300.0 and points[3].scenario.users_mean == 30.0
    assert isinstance(dict(points[0].values)["scenario.users_mean"], float)   # 30 (an int) read as float
    assert config.n_tasks == 4 * 2 * 2
    names = [c for c, _ in table_columns(config)]
    assert names[:4] == ["point", "root_seed", "uav.altitude_m", "scenario.users_mean"]


def test_points_list_crossed_with_grid_and_seeds() -> None:
    config = config_of("""
[sweep]
hotspots = 5
seeds = [0, 1]
methods = ["optimizer"]
[grid]
uav.speed_mps = [5.0, 10.0]
[[points]]
channel.los_model = "suburban"
[[points]]
channel.los_model = "high-rise"
scenario.users_mean = 5.0
""")
    points = config.points()
    assert len(points) == 2 * 2 * 2 == config.n_points
    assert points[0].values == (("channel.los_model", "suburban"), ("scenario.users_mean", 25.0),
                                ("uav.speed_mps", 5.0))
    assert [p.root_seed for p in points] == [0] * 4 + [1] * 4


@pytest.mark.parametrize(("text", "expected"), [
    ("[sweeep]\nhotspots = 5", "sweeep: unknown key; expected one of sweep, model, base, grid, points"),
    ("[sweep]\nhotspot = 5", "sweep.hotspot: unknown key"),
    ("[sweep]\nhotspots = [5, 0]", "sweep.hotspots[1]: expected an integer >= 1, got 0"),
    ("[sweep]\nhotspots = [500]", "sweep.hotspots: expected N <= 100"),
    ("[sweep]\ninstances = 1.5", "sweep.instances: expected an integer >= 1, got 1.5"),
    ("[sweep]\nmethods = ['ain', 'dijkstra']",
     "sweep.methods[1]: unknown method 'dijkstra'; expected one of optimizer"),
    ("[sweep]\nmetrics = ['speed']", "sweep.metrics[0]: expected one of completion_time_s"),
    ("[sweep]\nexperiment = 'fleets'",
     "sweep.experiment: expected one of static, dynamic, fleet, got 'fleets'"),
    ("[grid]\nfleet.uavs = [1, 2]", 'fleet.* needs sweep.experiment = "fleet"'),
    ("[sweep]\nexperiment = 'fleet'\n[grid]\nfleet.uavs = [2, 0]", "grid.fleet.uavs[1] = 0: expected an "
                                                                   "integer in [1, 64], got 0"),
    ("[sweep]\nexperiment = 'fleet'\n[grid]\nfleet.uavs = [2, 1.5]", "grid.fleet.uavs[1]: expected an "
                                                                     "integer, got float"),
    ("[sweep]\nexperiment = 'fleet'\nmethods = ['ain-paper']", "sweep.methods[0]: expected one of "
                                                              "optimizer, ain, ql, got 'ain-paper'"),
    ("[grid]\nuav.altitude_m = 200.0", "grid.uav.altitude_m: expected a non-empty list of values, got"),
    ("[grid]\nuav.altitude_m = []", "grid.uav.altitude_m: expected a non-empty list"),
    ("[grid]\nuav.altitud_m = [1.0]", "grid.uav.altitud_m: unknown parameter; expected one of altitude_m, "
                                     "speed_mps"),
    ("[grid]\nuav.altitude_m = [100.0, 'high']", "grid.uav.altitude_m[1]: expected a number, got a string"),
    ("[grid]\nuav.altitude_m = [100.0, -5.0]", "grid.uav.altitude_m[1] = -5.0: expected a finite number "
                                              "in (0, 1e+06], got -5.0"),
    ("[base]\nscenario.width_m = 4000.0\n[grid]\nscenario.depot_x = [3000.0, 5000.0]",
     "grid.scenario.depot_x[1] = 5000.0: expected a finite number in [0, 4000]"),
    ("[grid]\nscenario.width_m = [500.0, 4000.0]\nscenario.depot_x = [1000.0, 3000.0]",
     "point (scenario.width_m = 500.0, scenario.depot_x = 1000.0): scenario.depot_x: expected"),
    ("[grid]\nuav.altitude_m = [1.0, 1.0]", "grid.uav.altitude_m: values repeat"),
    ("[grid]\nrotor.rpm = [1.0]", "grid.rotor: unknown section; expected one of scenario, uav, channel"),
    ("[grid]\nmission.deadline_s = [1.0]", 'mission.* needs sweep.experiment = "dynamic"'),
    ("[sweep]\nexperiment = 'fleet'\n[grid]\nmission.deadline_s = [1.0]",
     'mission.* needs sweep.experiment = "dynamic"'),
    ("[base]\nchannel.los_model = 'moon'", "base.channel.los_model = 'moon': expected one of mozaffari"),
    ("[grid]\nscenario.width_m = [500.0, 4000.0]\nscenario.depot_x = [100.0, 3000.0]",
     "point (scenario.width_m = 500.0, scenario.depot_x = 3000.0): scenario.depot_x: expected a finite "
     "number in [0, 500]"),
    ("[base]\nscenario.n_new_hotspots = 2.0", "base.scenario.n_new_hotspots: expected an integer, got float"),
    ("[model]\nexamples = 0", "model.examples: expected an integer >= 1, got 0"),
    ("[grid]\nuav.speed_mps = [1.0]\n[[points]]\nuav.speed_mps = 2.0",
     "points[0].uav.speed_mps: also in [grid]"),
    ("[sweep]\nexperiment = 'dynamic'\n[grid]\nmission.appear_frac = [0.5, 2.0]",
     "grid.mission.appear_frac[1] = 2.0: expected a finite number in [0, 1]"),
])
def test_wrong_key_or_value_is_named(text: str, expected: str) -> None:
    with pytest.raises(ParameterError) as err:
        config_of(text)
    assert expected in str(err.value)


def test_cli_bad_config_is_one_error_line(tmp_path: Path) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[grid]\nuav.altitude_m = [100.0, -1.0]\n")
    for args, expected in (([str(cfg)], "bad.toml: grid.uav.altitude_m[1] = -1.0: expected a finite number"),
                           ([str(tmp_path / "missing.toml")], "missing.toml: no such file"),
                           ([str(tmp_path)], "is a folder, expected a TOML file")):
        (tmp_path / "x.toml").write_text("[sweep\n")
        proc = subprocess.run([sys.executable, "-m", "uavai", "sweep", *args, "--out", str(tmp_path / "o")],
                              capture_output=True, text=True, timeout=120,
                              env={"PYTHONPATH": str(SRC), "PATH": "/usr/bin"})
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and expected in lines[0], proc.stderr
    proc = subprocess.run([sys.executable, "-m", "uavai", "sweep", str(tmp_path / "x.toml")],
                          capture_output=True, text=True, env={"PYTHONPATH": str(SRC), "PATH": "/usr/bin"},
                          timeout=120)
    assert proc.returncode == 2 and proc.stderr.startswith("error: ") and "not valid TOML" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_serial_run_table_parquet_equals_csv_and_resume(tmp_path: Path) -> None:
    config = config_of(TOML)
    first = run_sweep(config, tmp_path / "a", cache_dir=tmp_path / "cache")
    columns = table_columns(config)
    assert first.tasks_run == config.n_tasks == 16 and len(first.rows) == 16
    csv_rows = read_csv_table(tmp_path / "a" / "results.csv", columns)
    pq_rows = read_parquet_table(tmp_path / "a" / "results.parquet", columns)
    assert csv_rows == pq_rows == first.rows
    # a point's parameters reach the planner's world: higher altitude, lower sum-rate (paper eq. 1)
    names = [c for c, _ in columns]
    ii, inn, ir = (names.index(c) for c in ("instance", "n_hotspots", "sum_rate_mbps"))
    rate = {(r[2], r[3], r[ii], r[inn]): r[ir] for r in first.rows}
    assert all(rate[(100.0, u, i, n)] > rate[(300.0, u, i, n)] for (a, u, i, n) in rate if a == 100.0)

    # a stopped run: some rows and half a line in the CSV, no Parquet yet
    out = tmp_path / "b"
    run_sweep(config, out, cache_dir=tmp_path / "cache")
    text = (out / "results.csv").read_text().splitlines(keepends=True)
    (out / "results.csv").write_text("".join(text[:6]) + text[6][:20])
    (out / "results.parquet").unlink()
    resumed = run_sweep(config, out, cache_dir=tmp_path / "cache")
    assert resumed.tasks_run == 16 - 5
    assert untimed(resumed.rows, columns) == untimed(first.rows, columns)
    # a duplicated row is dropped on resume
    lines = (out / "results.csv").read_text().splitlines(keepends=True)
    (out / "results.csv").write_text("".join(lines + lines[1:3]))
    again = run_sweep(config, out, cache_dir=tmp_path / "cache")
    assert again.tasks_run == 0 and again.rows == resumed.rows

    # another configuration into the same folder is refused
    other = config_of(TOML.replace("instances = 2", "instances = 3"))
    with pytest.raises(UavaiError, match="another configuration"):
        run_sweep(other, out, cache_dir=tmp_path / "cache")


def test_dynamic_experiment_sweep_runs_mission_parameters(tmp_path: Path) -> None:
    config = config_of("""
[sweep]
experiment = "dynamic"
hotspots = [6]
instances = 2
methods = ["optimizer"]
metrics = ["completion_time_s", "missed_deadline"]
[grid]
mission.deadline_s = [1000.0, 100000.0]
uav.speed_mps = [10.0, 20.0]
""")
    run = run_sweep(config, tmp_path / "d", cache_dir=tmp_path / "cache")
    names = [c for c, _ in run.columns]
    assert len(run.rows) == 4 * 2 and names[2:4] == ["mission.deadline_s", "uav.speed_mps"]
    missed = {(r[2], r[3], r[names.index("instance")]): r[names.index("missed_deadline")] for r in run.rows}
    assert any(missed[(1000.0, v, i)] > 0 for v in (10.0, 20.0) for i in (0, 1))
    assert all(missed[(100000.0, v, i)] == 0 for v in (10.0, 20.0) for i in (0, 1))
    assert read_parquet_table(tmp_path / "d" / "results.parquet", run.columns) == run.rows


FLEET = """
[sweep]
experiment = "fleet"
hotspots = [8]
instances = 2
methods = ["optimizer", "ain", "ql"]
[model]
examples = 60
[grid]
fleet.uavs = [1, 3]
uav.speed_mps = [10.0, 20.0]
"""


def test_fleet_experiment_sweep_runs_the_number_of_uavs(tmp_path: Path) -> None:
    from concurrent.futures import ProcessPoolExecutor

    from uavai.experiments.fleet import FleetConfig, FleetTask, run_fleet_instance
    from uavai.params import UAVParams

    config = config_of(FLEET)
    assert config.metrics == ("makespan_s", "distance_m")
    run = run_sweep(config, tmp_path / "f", cache_dir=tmp_path / "cache")
    names = [c for c, _ in run.columns]
    assert names[2:4] == ["fleet.uavs", "uav.speed_mps"] and "makespan_s" in names
    assert len(run.rows) == 4 * 2 * 3                                 # points x instances x methods
    col = {c: names.index(c) for c in ("fleet.uavs", "uav.speed_mps", "uavs", "method", "instance",
                                       "makespan_s")}
    rows = {(r[col["fleet.uavs"]], r[col["uav.speed_mps"]], r[col["method"]], r[col["instance"]]):
            r[col["makespan_s"]] for r in run.rows}
    assert all(r[col["uavs"]] == r[col["fleet.uavs"]] for r in run.rows)
    for m in ("optimizer", "ain", "ql"):
        for i in (0, 1):
            # three UAVs finish sooner than one; twice the speed, sooner again
            assert rows[(3, 10.0, m, i)] < rows[(1, 10.0, m, i)]
            assert rows[(1, 20.0, m, i)] < rows[(1, 10.0, m, i)]
    # one UAV is the fleet experiment's K = 1 row of the same instance, with the point's UAV
    model = json.loads((tmp_path / "f" / "sweep.json").read_text())["models"][0]
    direct = run_fleet_instance(FleetTask(FleetConfig((8,), (1,), 2, 0, ("optimizer", "ain", "ql"),
                                                      uav=UAVParams(speed_mps=20.0)), 8, 1, model))
    assert {d["method"]: d["makespan_s"] for d in direct} == {m: rows[(1, 20.0, m, 1)]
                                                             for m in ("optimizer", "ain", "ql")}
    # a process pool gives the serial table; a resumed run runs nothing
    with ProcessPoolExecutor(2) as pool:
        par = run_sweep(config, tmp_path / "p", executor=pool, cache_dir=tmp_path / "cache")
    assert untimed(par.rows, run.columns, "fleet") == untimed(run.rows, run.columns, "fleet")
    again = run_sweep(config, tmp_path / "f", cache_dir=tmp_path / "cache")
    assert again.tasks_run == 0 and again.rows == run.rows
    assert read_parquet_table(tmp_path / "f" / "results.parquet", run.columns) == run.rows


def test_local_dask_cluster_gives_the_serial_table(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    # a plug-in planner (docs/plugins.md) rides along: workers load it by file like any method
    methods = f'methods = ["optimizer", "{NEAREST}:factory"]'
    config = config_of(TOML.replace('methods = ["optimizer"]', methods))
    serial = run_sweep(config, tmp_path / "serial", cache_dir=tmp_path / "cache")
    # threads in this process, in-process transport (no network port)
    from uavai.experiments import runner
    from uavai.experiments.executors import ExecutorInfo

    runner._LOADED.clear()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address="127.0.0.1:0",
                                  worker_dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        info = ExecutorInfo(client.get_executor(pure=False), "test", client, 2)
        dask_run = run_sweep(config, tmp_path / "dask", executor=info.executor, cache_dir=tmp_path / "cache",
                             prepare=info.warm_up)
    assert dask_run.tasks_run == 16 and len(dask_run.rows) == 32
    assert untimed(dask_run.rows, serial.columns) == untimed(serial.rows, serial.columns)


def test_workers_are_warmed_up_on_every_point_before_the_first_task(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    from concurrent.futures import ThreadPoolExecutor

    from uavai.experiments import runner
    from uavai.experiments.executors import ExecutorInfo

    config = config_of(TOML)
    events: list[tuple[str, object]] = []

    class Recording(ThreadPoolExecutor):
        def submit(self, fn, *args, **kwargs):
            events.append(("submit", None))
            return super().submit(fn, *args, **kwargs)

    def prepare(contexts, methods):
        events.append(("prepare", (contexts, methods)))

    with Recording(2) as pool:
        run_sweep(config, tmp_path / "o", executor=pool, parallelism=2, cache_dir=tmp_path / "cache",
                  prepare=prepare)
    assert events[0][0] == "prepare" and {e for e, _ in events[1:]} == {"submit"}
    contexts, methods = events[0][1]
    assert methods == ["optimizer"] and len(contexts) == config.n_points == 4
    assert len({c.uav.altitude_m for c in contexts}) == 2         # (no model: the optimizer needs none)

    # on a Dask cluster, warm_up loads each context's model and warms each method in every worker
    runner._LOADED.clear()
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address="127.0.0.1:0",
                                  worker_dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        ExecutorInfo(client.get_executor(pure=False), "test", client, 1).warm_up(contexts, methods)
        warmed = client.run(lambda: {c: sorted(r._warm) for c, r in runner._LOADED.items()})
    assert list(warmed.values()) == [{c: ["optimizer"] for c in contexts}]
    ExecutorInfo(None, "serial").warm_up(contexts, methods)         # nothing to warm: no error


def test_a_dead_worker_pool_is_one_error_and_the_sweep_resumes(tmp_path: Path) -> None:
    from concurrent.futures import Executor, Future
    from concurrent.futures.process import BrokenProcessPool

    class Dying(Executor):
        """Runs the first 3 tasks, then every future fails as a pool whose worker was killed does."""

        def __init__(self) -> None:
            self.n = 0

        def submit(self, fn, *args, **kwargs):
            fut: Future = Future()
            self.n += 1
            if self.n <= 3:
                fut.set_result(fn(*args, **kwargs))
            else:
                fut.set_exception(BrokenProcessPool("A process in the process pool was terminated abruptly"))
            return fut

    config = config_of(TOML)
    with pytest.raises(UavaiError, match=r"a worker process died .* rerun the same command to resume"):
        run_sweep(config, tmp_path / "o", executor=Dying(), cache_dir=tmp_path / "cache")
    columns = table_columns(config)
    written = len(read_csv_table(tmp_path / "o" / "results.csv", columns))   # as_completed's order
    assert written <= 3
    again = run_sweep(config, tmp_path / "o", cache_dir=tmp_path / "cache")
    assert again.tasks_run == 16 - written and len(again.rows) == 16


def test_tasks_go_in_chunks_with_the_serial_rows(tmp_path: Path, monkeypatch) -> None:
    from concurrent.futures import ThreadPoolExecutor

    from uavai.experiments import sweep as sweep_module

    assert sweep_module.chunk_size(16, 2) == 1 and sweep_module.chunk_size(100, 2) == 7
    assert sweep_module.chunk_size(25_000, 2) == 1563
    monkeypatch.setattr(sweep_module, "CHUNKS_PER_WORKER", 2)        # 16 tasks, 2 workers: chunks of 4
    config = config_of(TOML)
    serial = run_sweep(config, tmp_path / "serial", cache_dir=tmp_path / "cache")
    with ThreadPoolExecutor(2) as pool:
        chunked = run_sweep(config, tmp_path / "pool", executor=pool, parallelism=2,
                            cache_dir=tmp_path / "cache")
    assert chunked.tasks_run == 16
    assert untimed(chunked.rows, serial.columns) == untimed(serial.rows, serial.columns)


def test_the_fleet_example_file_is_a_valid_sweep() -> None:
    example = Path(__file__).resolve().parents[2] / "examples" / "sweep_fleet.toml"
    config = config_of(example.read_text())
    assert config.experiment == "fleet" and [p.uavs for p in config.points()] == [1, 2, 3, 4]
    assert config.methods == ("optimizer", "ain", "ql")
