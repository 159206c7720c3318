"""The experiment runner: instances, rows, serial == parallel, resume after a stop."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from uavai.errors import ParameterError, UavaiError
from uavai.experiments import runner as ex
from uavai.experiments.metrics import similarity
from uavai.experiments.runner import COLUMNS, TIMING_COLUMNS, ExperimentConfig, read_results, run_experiment
from uavai.network.scenario import random_scenario
from uavai.planners import PLANNERS, make_planner
from uavai.routing import Problem, route_metrics, solve


class NearestNeighbour:
    """Greedy planner: always fly to the closest unvisited hotspot (a deterministic second method)."""

    name = "nearest"

    def plan(self, scenario):
        left = list(range(scenario.n))
        here = scenario.depot
        route = []
        while left:
            k = min(left, key=lambda j: float(np.hypot(*(scenario.centres[j] - here))))
            route.append(k)
            left.remove(k)
            here = scenario.centres[k]
        return np.array(route, dtype=np.int64)

    def replan(self, scenario, start_xy, route, added):
        return np.concatenate([route, added]).astype(np.int64)


class RandomOrder:
    """Random tour from the planner's seed: catches planners reused across instances."""

    name = "random"

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def plan(self, scenario):
        return self.rng.permutation(scenario.n)

    def replan(self, scenario, start_xy, route, added):
        return np.concatenate([route, added]).astype(np.int64)


def make_nearest(model=None, *, seed=0):
    return NearestNeighbour()


def make_random(model=None, *, seed=0):
    return RandomOrder(seed)


@pytest.fixture(autouse=True)
def _test_planners(monkeypatch):
    monkeypatch.setitem(PLANNERS, "nearest", f"{__name__}:make_nearest")
    monkeypatch.setitem(PLANNERS, "random", f"{__name__}:make_random")


@pytest.fixture
def config() -> ExperimentConfig:
    return ExperimentConfig(hotspots=(4, 7), instances=3, seed=11, methods=("optimizer", "nearest", "random"))


def untimed(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def test_seeds_are_spawned_per_instance_and_stable() -> None:
    child = np.random.SeedSequence(5).spawn(21)[20].spawn(4)[3]
    scen = child.spawn(2)[0]
    assert ex.instance_seeds(5, 20, 3)[0] == int(scen.generate_state(1, np.uint64)[0] >> np.uint64(1))
    small = ExperimentConfig(hotspots=(10,), instances=2, seed=5, methods=("optimizer",))
    big = ExperimentConfig(hotspots=(10, 20, 30), instances=9, seed=5, methods=("optimizer",))
    assert small.instance_seeds(10, 1) == big.instance_seeds(10, 1)
    seeds = {ex.instance_seeds(0, n, i)[0] for n in range(10, 101, 10) for i in range(50)}
    assert len(seeds) == 500


def test_rows_are_the_metrics_of_each_route(tmp_path, config) -> None:
    rows = run_experiment(config, tmp_path / "r.csv")
    assert len(rows) == 2 * 3 * 3
    assert [tuple(r) for r in rows] == [COLUMNS] * len(rows)
    by = {(r["n_hotspots"], r["instance"], r["method"]): r for r in rows}
    for n in config.hotspots:
        for i in range(config.instances):
            seed = config.instance_seeds(n, i)[0]
            scen = random_scenario(n, seed, which="test")
            problem = Problem.from_scenario(scen)
            opt = solve(problem, "exact").route            # independent: exact solver directly
            nn = NearestNeighbour().plan(scen)
            assert by[(n, i, "optimizer")]["route"] == " ".join(scen.ids[k] for k in opt)
            for method, route in (("optimizer", opt), ("nearest", nn)):
                row = by[(n, i, method)]
                m = route_metrics(problem, route)
                assert row["seed"] == seed
                assert row["completion_time_s"] == pytest.approx(m.completion_time_s)
                assert row["distance_m"] == pytest.approx(m.distance_m)
                assert row["sum_rate_mbps"] == pytest.approx(m.sum_rate_mbps)
                assert row["similarity_pct"] == pytest.approx(similarity(route, opt))
                assert row["plan_time_ms"] >= 0
            # a row replays from its seeds: the random planner made with planner_seed gives its route
            rnd = by[(n, i, "random")]
            assert rnd["planner_seed"] == config.instance_seeds(n, i)[1]
            replay = make_planner("random", seed=rnd["planner_seed"]).plan(scen)
            assert rnd["route"] == " ".join(scen.ids[k] for k in replay)
            # the optimizer is at least as good as the greedy tour on eq. 2
            assert by[(n, i, "optimizer")]["objective"] <= by[(n, i, "nearest")]["objective"] + 1e-9
    assert read_results(tmp_path / "r.csv") == rows       # the file reads back to the same values


def test_serial_equals_parallel(tmp_path, config) -> None:
    serial = run_experiment(config, tmp_path / "serial.csv", workers=1)
    parallel = run_experiment(config, tmp_path / "parallel.csv", workers=2)
    assert untimed(serial) == untimed(parallel)
    with ThreadPoolExecutor(3) as pool:                   # any Executor plugs in
        threaded = run_experiment(config, tmp_path / "threads.csv", executor=pool)
    assert untimed(serial) == untimed(threaded)
    assert (tmp_path / "serial.csv").read_text().count("\n") == len(serial) + 1


def test_resume_after_truncation_gives_the_same_rows(tmp_path, config) -> None:
    full = run_experiment(config, tmp_path / "full.csv")
    text = (tmp_path / "full.csv").read_text()
    cut = tmp_path / "cut.csv"
    cut.write_text(text[: len(text) // 2 + 7])             # a run killed mid-line
    assert not cut.read_text().endswith("\n")
    kept = read_results(cut)
    assert 0 < len(kept) < len(full)
    # mark the kept rows (timing -1): a rerun must keep them, not recompute them
    tail = cut.read_text().rsplit("\n", 1)[1]
    ex.write_results(cut, [{**r, "plan_time_ms": -1.0} for r in kept])
    cut.write_text(cut.read_text() + tail)
    complete = {}
    for r in kept:
        complete[(r["n_hotspots"], r["instance"])] = complete.get((r["n_hotspots"], r["instance"]), 0) + 1
    calls = []
    resumed = run_experiment(config, cut, progress=lambda done, total: calls.append(done))
    assert untimed(resumed) == untimed(full)
    assert calls[0] == sum(1 for v in complete.values() if v == 3)
    assert calls[-1] == 2 * 3
    assert sum(r["plan_time_ms"] == -1.0 for r in resumed) == len(kept)
    assert read_results(cut) == resumed


def test_resume_after_a_stop_and_with_a_new_method(tmp_path, config) -> None:
    path = tmp_path / "r.csv"

    def stop_after_two(done, total):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_experiment(config, path, progress=stop_after_two)
    assert len(read_results(path)) == 2 * 3
    first = ExperimentConfig(hotspots=(4, 7), instances=3, seed=11, methods=("optimizer", "nearest"))
    run_experiment(first, path)
    rows = run_experiment(config, path)                   # "random" added; optimizer word from the CSV
    assert untimed(rows) == untimed(run_experiment(config, tmp_path / "fresh.csv"))


def test_foreign_or_mismatched_results_are_clear_errors(tmp_path, config) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(UavaiError, match="not a results file"):
        run_experiment(config, bad)
    path = tmp_path / "r.csv"
    run_experiment(config, path)
    other = ExperimentConfig(hotspots=(4, 7), instances=3, seed=12, methods=config.methods)
    with pytest.raises(UavaiError, match="other parameters"):
        run_experiment(other, path)
    lines = path.read_text().split("\n")
    lines[2] = lines[2].replace(",nearest,", ",nearest,x,")
    path.write_text("\n".join(lines))
    with pytest.raises(UavaiError, match="line 3: malformed"):
        read_results(path)


def test_config_validation() -> None:
    with pytest.raises(ParameterError, match="hotspots: expected N in"):
        ExperimentConfig(hotspots=(0, 10))
    with pytest.raises(ParameterError, match="instances"):
        ExperimentConfig(instances=0)
    with pytest.raises(ParameterError, match="unknown method 'nope'"):
        ExperimentConfig(methods=("nope",))
    assert ExperimentConfig(methods=("nearest",)).methods == ("optimizer", "nearest")
    with pytest.raises(ParameterError, match="workers"):
        run_experiment(ExperimentConfig(hotspots=(3,), instances=1, methods=()), "x.csv", workers=0)


class Broken:
    name = "broken"

    def plan(self, scenario):
        return np.array([0, 0])

    def replan(self, scenario, start_xy, route, added):
        return route


def make_broken(model=None, *, seed=0):
    return Broken()


def test_a_bad_route_names_the_method_and_instance(tmp_path, monkeypatch) -> None:
    monkeypatch.setitem(PLANNERS, "broken", f"{__name__}:make_broken")
    cfg = ExperimentConfig(hotspots=(4,), instances=1, seed=2, methods=("broken",))
    with pytest.raises(UavaiError, match=r"method 'broken', N = 4, instance 0 \(seed \d+\): .*visited twice"):
        run_experiment(cfg, tmp_path / "r.csv")
    assert [r["method"] for r in read_results(tmp_path / "r.csv")] == []


def test_learned_planners_serial_equals_parallel(tmp_path) -> None:
    # the paper's methods on a trained model file: the same rows with 1 and 2 worker processes
    from uavai.learning.training import train_model

    model = tmp_path / "m.npz"
    train_model(model, 60, 2, workers=1, progress=False)
    cfg = ExperimentConfig(hotspots=(8, 15), instances=2, seed=5,
                           methods=("optimizer", "ain", "ain-paper", "ql"))
    serial = run_experiment(cfg, tmp_path / "s.csv", model_path=model, workers=1)
    parallel = run_experiment(cfg, tmp_path / "p.csv", model_path=model, workers=2)
    assert len(serial) == 2 * 2 * 4
    assert untimed(serial) == untimed(parallel)
