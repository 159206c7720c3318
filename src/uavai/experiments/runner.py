"""The experiment runner of the static evaluation (paper §4, Figs. 4-6; docs/model.md §6).

Test instances: for every N in ``config.hotspots`` and every instance i < ``config.instances``, N
hotspots drawn from the test map with users drawn anew, from the seed of
``SeedSequence(root, spawn_key=(N, i))`` (the same as ``SeedSequence(root).spawn(N + 1)[N].spawn(i + 1)[i]``).
Keying the seed by (N, i) rather than by position keeps instance (N, i) the same whatever other N or
instance counts a run has, so a quick run's instances are the first ones of the full run. Every
method plans the same instances.

One task = one instance: the optimizer plans first (its word is the reference for the similarity),
then every other method. A task is a pure function of its description and the model file, so any
:class:`concurrent.futures.Executor` can run the tasks and the rows are those of a serial run (apart
from the timing column). Each worker process loads the world model and makes its planners' shared
parts once (per-process cache, filled by the pool's initializer or on first use); each task makes its
planners with the instance's own seed (a planner costs under 0.2 ms to make from a loaded model), so a
planner's randomness never depends on which tasks the same worker ran before.

Rows are appended to the CSV and flushed as each instance completes; a run that is stopped resumes by
reading the CSV back (a truncated last line is dropped), skipping the (instance, method) pairs already
there and computing the rest. When every task is done the file is rewritten, atomically, sorted by
(N, instance, method).
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, Future, as_completed
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from uavai.errors import ParameterError, UavaiError
from uavai.experiments.metrics import score_route
from uavai.fileio import atomic_write, read_text_if_exists
from uavai.network.scenario import Scenario, make_maps, random_scenario
from uavai.params import (
    MAX_DENSE_HOTSPOTS,
    MAX_INSTANCES,
    MAX_SEED,
    MAX_WORKERS,
    ChannelParams,
    ScenarioParams,
    UAVParams,
    check_int,
)
from uavai.planners import PlannerError, make_planner, planner_info
from uavai.routing import Problem, validate_route

#: The method every other one is compared with (similarity, ratios).
REFERENCE = "optimizer"
#: The methods of the paper's evaluation, in the order they are reported.
PAPER_METHODS = ("optimizer", "ain", "ain-paper", "ql")

#: Columns of ``results.csv``, in order.
COLUMNS = ("n_hotspots", "instance", "seed", "planner_seed", "method", "sum_rate_mbps", "completion_time_s",
           "distance_m", "plan_time_ms", "similarity_pct", "objective", "served", "skipped", "route")
#: Columns that measure time and so differ between two runs of the same configuration.
TIMING_COLUMNS = ("plan_time_ms",)
_INT_COLUMNS = ("n_hotspots", "instance", "seed", "planner_seed", "served", "skipped")
_FLOAT_COLUMNS = ("sum_rate_mbps", "completion_time_s", "distance_m", "plan_time_ms", "similarity_pct",
                  "objective")


@dataclass(frozen=True)
class ExperimentConfig:
    """What to run: the N values, instances per N, the root seed, the methods, the world.

    ``methods`` always holds the reference ``optimizer`` (it is put first if missing).
    """

    hotspots: tuple[int, ...] = tuple(range(10, 101, 10))
    instances: int = 50
    seed: int = 0
    methods: tuple[str, ...] = PAPER_METHODS
    scenario: ScenarioParams = field(default_factory=ScenarioParams)

    def __post_init__(self) -> None:
        hotspots = tuple(int(n) for n in self.hotspots)
        test_size = self.scenario.n_train_hotspots + self.scenario.n_new_hotspots
        if not hotspots:
            raise ParameterError("ExperimentConfig.hotspots: expected at least one N, got none")
        top = min(test_size, MAX_DENSE_HOTSPOTS)          # the planners' bound (uavai.planners)
        bad = [n for n in hotspots if not 1 <= n <= top]
        if bad:
            what = "the test map" if top == test_size else f"the planners' bound, {MAX_DENSE_HOTSPOTS}"
            raise ParameterError(f"ExperimentConfig.hotspots: expected N in [1, {top}] ({what}), "
                                 f"got {bad[0]}")
        if len(set(hotspots)) != len(hotspots):
            raise ParameterError(f"ExperimentConfig.hotspots: N values repeat in {list(hotspots)}")
        object.__setattr__(self, "hotspots", tuple(sorted(hotspots)))
        check_int("ExperimentConfig.instances:", self.instances, 1, hi=MAX_INSTANCES)
        check_int("ExperimentConfig.seed:", self.seed, hi=MAX_SEED)
        methods = tuple(dict.fromkeys(self.methods))
        if REFERENCE not in methods:
            methods = (REFERENCE, *methods)
        else:
            methods = (REFERENCE, *(m for m in methods if m != REFERENCE))
        for m in methods:
            try:
                planner_info(m)     # a built-in, an entry point or module:factory that can be imported
            except PlannerError as exc:
                raise ParameterError(f"ExperimentConfig.methods: {exc}") from None
        object.__setattr__(self, "methods", methods)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["hotspots"] = list(self.hotspots)
        d["methods"] = list(self.methods)
        return d

    def instance_seeds(self, n: int, i: int) -> tuple[int, int]:
        """(scenario seed, planner seed) of instance ``i`` with ``n`` hotspots."""
        return instance_seeds(self.seed, n, i)


def instance_seeds(root: int, n: int, i: int) -> tuple[int, int]:
    """Seeds of instance (N = ``n``, ``i``): two independent streams of ``SeedSequence(root, (n, i))``.

    The first drives :func:`uavai.network.scenario.random_scenario` (which hotspots, their users), the
    second the planners.
    """
    scen, plan = np.random.SeedSequence(root, spawn_key=(n, i)).spawn(2)
    return (int(scen.generate_state(1, np.uint64)[0] >> np.uint64(1)),
            int(plan.generate_state(1, np.uint64)[0] >> np.uint64(1)))


def instance_scenario(config: ExperimentConfig, n: int, i: int) -> Scenario:
    """The test scenario of instance (N = ``n``, ``i``)."""
    return random_scenario(n, config.instance_seeds(n, i)[0], which="test", params=config.scenario)


# --------------------------------------------------------------------------- rows and the CSV

Row = dict[str, Any]


def route_to_ids(scenario: Scenario, route: np.ndarray) -> str:
    return " ".join(scenario.ids[int(k)] for k in route)


def ids_to_route(scenario: Scenario, text: str) -> np.ndarray:
    pos = {h: k for k, h in enumerate(scenario.ids)}
    try:
        return np.array([pos[h] for h in text.split()], dtype=np.int64)
    except KeyError as exc:
        raise UavaiError(f"results: route names hotspot {exc.args[0]} that is not in the instance") from None


def _format(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)            # shortest text that reads back to the same float
    return str(value)


def _parse(raw: dict[str, str]) -> Row:
    row: Row = dict(raw)
    for c in _INT_COLUMNS:
        row[c] = int(raw[c])
    for c in _FLOAT_COLUMNS:
        row[c] = float(raw[c])
    return row


def row_key(row: Row) -> tuple[int, int, str]:
    return int(row["n_hotspots"]), int(row["instance"]), str(row["method"])


def read_results(path: str | os.PathLike) -> list[Row]:
    """Rows of a results CSV; a truncated last line (a run stopped mid-write) is dropped.

    A row repeated (same N, instance and method, same values apart from the measured
    ``plan_time_ms``) is kept once: the file is repaired. Anything else malformed (wrong header, a bad
    line in the middle, two rows of one N, instance and method that disagree, a non-finite number) is
    a :class:`UavaiError`.
    """
    rows = _read_rows(path)
    seen: dict[tuple[int, int, str], tuple[int, Row]] = {}
    out = []
    for k, row in enumerate(rows, start=2):
        key = row_key(row)
        bad = [c for c in _FLOAT_COLUMNS if not math.isfinite(row[c])]
        if bad:
            raise UavaiError(f"{path}, line {k}: {bad[0]} is {row[bad[0]]}, not a finite number")
        if key in seen:
            line, first = seen[key]
            differ = [c for c in COLUMNS if c != "plan_time_ms" and first[c] != row[c]]
            if differ:
                raise UavaiError(f"{path}, lines {line} and {k}: two rows for N = {key[0]}, instance"
                                 f" {key[1]}, method {key[2]} disagree on {differ[0]}; remove one or use"
                                 " another folder")
            continue                   # a repeat of a row already there: kept once
        seen[key] = (k, row)
        out.append(row)
    return out


def _read_rows(path: str | os.PathLike) -> list[Row]:
    p = Path(path)
    text = read_text_if_exists(p)
    if not text:
        return []
    lines = text.split("\n")
    if lines[-1] == "":
        lines.pop()
    else:
        lines.pop()                    # no final newline: the last line was cut short
    if not lines:
        return []
    header = next(csv.reader([lines[0]]))
    if tuple(header) != COLUMNS:
        raise UavaiError(f"{p}: not a results file of this version (columns {', '.join(header[:4])}, ...); "
                         "use another output folder")
    rows = []
    for k, line in enumerate(lines[1:], start=2):
        fields_ = next(csv.reader([line]), [])
        try:
            if len(fields_) != len(COLUMNS):
                raise ValueError(f"{len(fields_)} fields")
            rows.append(_parse(dict(zip(COLUMNS, fields_, strict=True))))
        except ValueError as exc:
            if k == len(lines):        # the last line: cut short while it was written
                break
            raise UavaiError(f"{p}, line {k}: malformed row ({exc})") from None
    return rows


def _csv_text(rows: Iterable[Row], header: bool) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if header:
        w.writerow(COLUMNS)
    for r in rows:
        bad = [c for c in _FLOAT_COLUMNS if not math.isfinite(float(r[c]))]
        if bad:
            raise UavaiError(f"results: N = {r['n_hotspots']}, instance {r['instance']}, method"
                             f" {r['method']}:"
                             f" {bad[0]} is {r[bad[0]]}, not a finite number; nothing written")
        w.writerow([_format(r[c]) for c in COLUMNS])
    return buf.getvalue()


def write_results(path: str | os.PathLike, rows: Iterable[Row]) -> None:
    """Write every row, atomically."""
    with atomic_write(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(_csv_text(rows, header=True))


def sort_rows(rows: Iterable[Row], methods: Sequence[str]) -> list[Row]:
    """Rows sorted by (N, instance, method in ``methods`` order, then by name)."""
    order = {m: k for k, m in enumerate(methods)}
    return sorted(rows, key=lambda r: (r["n_hotspots"], r["instance"], order.get(r["method"], len(order)),
                                       r["method"]))


# --------------------------------------------------------------------------- the worker side

@dataclass(frozen=True)
class RunContext:
    """What every task of a run shares: the model file (``None``: no model), planner options, and the
    world: scenario parameters, the UAV and the channel every instance is flown with."""

    model_path: str | None = None
    scenario: ScenarioParams = field(default_factory=ScenarioParams)
    planner_options: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()
    uav: UAVParams = field(default_factory=UAVParams)
    channel: ChannelParams = field(default_factory=ChannelParams)

    def options(self, method: str) -> dict[str, Any]:
        return dict(dict(self.planner_options).get(method, ()))

    def test_scenario(self, n: int, seed: int) -> Scenario:
        """The test-map scenario of ``n`` hotspots from ``seed``, with this context's UAV and channel
        (the draw of hotspots and users does not depend on them)."""
        scenario = random_scenario(n, seed, which="test", params=self.scenario)
        if self.uav != scenario.uav or self.channel != scenario.channel:
            scenario = replace(scenario, uav=self.uav, channel=self.channel)
        return scenario


@dataclass(frozen=True)
class InstanceTask:
    """One instance and the methods still to run on it (``opt_route``: the optimizer's, if done)."""

    context: RunContext
    n: int
    instance: int
    seed: int
    planner_seed: int
    methods: tuple[str, ...]
    opt_route: str | None = None


#: Sizes of the warm-up instances each process plans once per method before any timed plan (small
#: and large: the default optimizer is exact up to 12 hotspots, a heuristic above).
WARMUP_HOTSPOTS = (5, 20)


class _Loaded:
    """A run context made ready in one process: the model loaded once, every planner warmed up."""

    def __init__(self, context: RunContext) -> None:
        self.context = context
        self.model = load_model_file(context.model_path) if context.model_path else None
        self._warm: set[str] = set()

    def warm_up(self, method: str) -> None:
        """Plan one small test instance (numba compilation, caches) so that timings measure planning."""
        if method in self._warm:
            return
        self._warm.add(method)
        p = self.context.scenario
        for n in WARMUP_HOTSPOTS:
            if n <= p.n_train_hotspots + p.n_new_hotspots:
                self.planner(method, 0).plan(self.context.test_scenario(n, 0))

    def planner(self, method: str, seed: int):
        return make_planner(method, self.model, seed=seed, **self.context.options(method))


_LOADED: dict[RunContext, _Loaded] = {}


def load_model_file(path: str) -> Any:
    """The world-model bundle at ``path`` (``uavai.learning.model_io.load_model``)."""
    try:
        from uavai.learning.model_io import load_model
    except ImportError as exc:
        raise UavaiError("this uavai cannot load world models (no uavai.learning.model_io)") from exc
    return load_model(path)


def init_worker(context: RunContext) -> None:
    """Pool initializer: load the model of ``context`` once in this process."""
    _loaded(context)


def warm_worker(contexts: list[RunContext], methods: list[str]) -> None:
    """In a worker: load the model of each context and warm each method up (numba's kernels, caches),
    as the first task of a context would do (:meth:`_Loaded.warm_up`)."""
    for context in contexts:
        ready = _loaded(context)
        for method in methods:
            ready.warm_up(method)


def _loaded(context: RunContext) -> _Loaded:
    ready = _LOADED.get(context)
    if ready is None:
        ready = _LOADED[context] = _Loaded(context)
    return ready


def run_instance(task: InstanceTask) -> list[Row]:
    """Plan instance ``task`` with each of its methods and score every route (docs/model.md §6).

    The optimizer's route (planned here or given) is the reference word of the similarity.
    """
    ready = _loaded(task.context)
    scenario = task.context.test_scenario(task.n, task.seed)
    problem = Problem.from_scenario(scenario)
    planned: dict[str, tuple[np.ndarray, float]] = {}
    methods = list(task.methods)
    if task.opt_route is not None:
        ref = ids_to_route(scenario, task.opt_route)
    else:
        if REFERENCE not in methods:
            raise UavaiError("run_instance: the optimizer's route is needed for the similarity")
        methods.remove(REFERENCE)
        methods.insert(0, REFERENCE)
        ref = None
    for method in methods:
        ready.warm_up(method)
        planner = ready.planner(method, task.planner_seed)
        try:
            start = time.perf_counter()
            route = planner.plan(scenario)
            elapsed_ms = 1e3 * (time.perf_counter() - start)
            route = validate_route(route, scenario.n)
        except UavaiError as exc:
            raise UavaiError(f"method {method!r}, N = {task.n}, instance {task.instance} "
                             f"(seed {task.seed}): {exc}") from None
        planned[method] = (route, elapsed_ms)
        if method == REFERENCE:
            ref = route
    rows = []
    for method in task.methods:
        route, elapsed_ms = planned[method]
        s = score_route(problem, route, ref)
        rows.append({
            "n_hotspots": task.n, "instance": task.instance, "seed": task.seed,
            "planner_seed": task.planner_seed, "method": method,
            "sum_rate_mbps": s.sum_rate_mbps, "completion_time_s": s.completion_time_s,
            "distance_m": s.distance_m, "plan_time_ms": elapsed_ms, "similarity_pct": s.similarity_pct,
            "objective": s.objective, "served": s.served, "skipped": s.skipped,
            "route": route_to_ids(scenario, route),
        })
    return rows


# --------------------------------------------------------------------------- the driver

def plan_tasks(config: ExperimentConfig, context: RunContext, done: Iterable[Row]) -> list[InstanceTask]:
    """The tasks still to run, given the rows already ``done``; checks that those rows belong here."""
    have: dict[tuple[int, int], dict[str, Row]] = {}
    for r in done:
        have.setdefault((r["n_hotspots"], r["instance"]), {})[r["method"]] = r
    tasks = []
    for n in config.hotspots:
        for i in range(config.instances):
            seed, planner_seed = config.instance_seeds(n, i)
            rows = have.get((n, i), {})
            for r in rows.values():
                if r["seed"] != seed:
                    raise UavaiError(f"results: instance (N = {n}, {i}) has seed {r['seed']}, but this "
                                     f"configuration gives {seed}: it was made with other parameters; "
                                     "use another output folder")
            todo = tuple(m for m in config.methods if m not in rows)
            if todo:
                opt = rows.get(REFERENCE)
                tasks.append(InstanceTask(context, n, i, seed, planner_seed, todo,
                                          opt["route"] if opt else None))
    return tasks


def run_experiment(config: ExperimentConfig, out_csv: str | os.PathLike, *,
                   model_path: str | os.PathLike | None = None,
                   planner_options: dict[str, dict[str, Any]] | None = None,
                   executor: Executor | None = None, workers: int = 1,
                   progress: Callable[[int, int], None] | None = None) -> list[Row]:
    """Run ``config`` into ``out_csv``, resuming from the rows already there; return every row.

    ``executor``: any :class:`concurrent.futures.Executor` (it is not shut down here); without one,
    ``workers`` > 1 makes a :class:`~concurrent.futures.ProcessPoolExecutor` whose workers load the model
    once each, and ``workers`` = 1 runs serially in this process. ``progress(done, total)`` is called
    after each instance (counted in instances, resumed ones included).
    """
    check_int("workers:", workers, 1, hi=MAX_WORKERS)
    make_maps(config.scenario)  # fail early on bad parameters
    opts = tuple(sorted((m, tuple(sorted(o.items()))) for m, o in (planner_options or {}).items()))
    context = RunContext(str(model_path) if model_path is not None else None, config.scenario, opts)
    out = Path(out_csv)
    done = read_results(out)
    wanted = {(n, i) for n in config.hotspots for i in range(config.instances)}
    tasks = plan_tasks(config, context, done)
    total = len(wanted)
    finished = total - len(tasks)
    write_results(out, sort_rows(done, config.methods))   # a clean file (cut line dropped) to append to
    if progress:
        progress(finished, total)
    rows = list(done)
    with open(out, "a", encoding="utf-8", newline="") as fh:
        def record(new: list[Row]) -> None:
            nonlocal finished
            fh.write(_csv_text(new, header=False))
            fh.flush()
            rows.extend(new)
            finished += 1
            if progress:
                progress(finished, total)

        if executor is None and workers == 1:
            for task in tasks:
                record(run_instance(task))
        else:
            from contextlib import nullcontext

            from uavai.workers import worker_pool

            owned = (worker_pool(workers, init_worker, (context,)) if executor is None
                     else nullcontext(executor))
            with owned as pool:
                futures: list[Future] = []
                try:
                    # largest instances first: the last tasks to finish are then short ones
                    futures = [pool.submit(run_instance, t) for t in sorted(tasks, key=lambda t: -t.n)]
                    for fut in as_completed(futures):
                        record(fut.result())
                except BaseException:
                    for fut in futures:
                        fut.cancel()
                    raise
    rows = sort_rows(rows, config.methods)
    write_results(out, rows)
    return rows


# --------------------------------------------------------------------------- summaries

@dataclass(frozen=True)
class Stats:
    """Mean and spread of one metric over the instances of one (method, N)."""

    count: int
    mean: float
    std: float
    median: float
    p10: float
    p90: float


def summarise(rows: Iterable[Row], metric: str) -> dict[tuple[str, int], Stats]:
    """``metric`` per (method, N): mean, standard deviation (ddof 1; 0 for one value), median, p10, p90."""
    groups: dict[tuple[str, int], list[float]] = {}
    for r in rows:
        groups.setdefault((r["method"], r["n_hotspots"]), []).append(float(r[metric]))
    out = {}
    for key, values in groups.items():
        v = np.asarray(values)
        out[key] = Stats(len(v), float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0,
                         float(np.median(v)), float(np.percentile(v, 10)), float(np.percentile(v, 90)))
    return out
