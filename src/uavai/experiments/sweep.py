"""Parameter sweeps: every point of a grid (or list) over the world's parameters, run by the experiment
runner on any executor, into one tidy table (``uavai sweep CONFIG.toml --out DIR``; docs/sweep.md).

One task = one instance (N, i) of one point, exactly the runner's task
(:func:`uavai.experiments.runner.run_instance` for the static evaluation of paper §4,
:func:`uavai.experiments.dynamic.run_dynamic_instance` for missions with events), with the point's
scenario, UAV and channel parameters. A task is a pure function of its description and the model
file, so the rows do not depend on the executor (serial, process pool, Dask) apart from timing columns.

Outputs in ``out_dir``: ``results.csv`` and ``results.parquet`` (one row per (point, instance,
method): ``point``, ``root_seed``, one column per swept parameter, then the experiment's columns),
``sweep.json`` (the configuration and the code digest), one figure per swept parameter
(``sweep_<parameter>.png``) and ``report.md``.

Resume: rows are appended to ``results.csv`` and flushed as each task completes. A rerun of the same
configuration into the same folder reads back the table already written (``results.csv``, else
``results.parquet``; a last line cut short is dropped, duplicate rows are dropped), skips the
(point, instance, method) rows it has and runs the rest. At the end both files are rewritten
atomically, sorted by (point, N, instance, method).
"""

from __future__ import annotations

import csv
import io
import json
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, Future, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavai.errors import UavaiError
from uavai.experiments import runner
from uavai.experiments.sweep_config import SweepConfig, SweepPoint
from uavai.fileio import atomic_write, write_json

#: Columns every sweep table starts with.
LEAD_COLUMNS = (("point", "int"), ("root_seed", "int"))
_DYNAMIC_STR = ("method", "replan_ms_events")
_DYNAMIC_FLOAT = ("completion_time_s", "distance_m", "sum_rate_mbps", "plan_ms", "replan_ms_p50",
                  "replan_ms_max")


def experiment_columns(experiment: str) -> list[tuple[str, str]]:
    """(name, kind) of the experiment's own row columns (kind: "int", "float" or "str")."""
    if experiment == "static":
        return [(c, "int" if c in runner._INT_COLUMNS else "float" if c in runner._FLOAT_COLUMNS else "str")
                for c in runner.COLUMNS]
    from uavai.experiments import dynamic

    return [(c, "str" if c in _DYNAMIC_STR else "float" if c in _DYNAMIC_FLOAT else "int")
            for c in dynamic.COLUMNS]


def timing_columns(experiment: str) -> tuple[str, ...]:
    """Columns that measure time: the only ones that differ between two runs of one configuration."""
    if experiment == "static":
        return runner.TIMING_COLUMNS
    from uavai.experiments import dynamic

    return dynamic.TIMING


def table_columns(config: SweepConfig) -> list[tuple[str, str]]:
    """(name, kind) of every column of the sweep's table, in order."""
    kinds = config.kinds()
    return [*LEAD_COLUMNS, *((k, kinds[k]) for k in config.swept), *experiment_columns(config.experiment)]


# --------------------------------------------------------------------------- the table on disk

Table = list[tuple]


def _format(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _parser(kind: str) -> Callable[[str], Any]:
    if kind == "int":
        return int
    if kind == "float":
        return float
    if kind == "float?":
        return lambda s: None if s == "" else float(s)
    return str


def csv_text(rows: Iterable[tuple], header: Sequence[str] | None = None) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if header is not None:
        w.writerow(header)
    for r in rows:
        w.writerow([_format(v) for v in r])
    return buf.getvalue()


def read_csv_table(path: str | os.PathLike, columns: Sequence[tuple[str, str]]) -> Table:
    """Rows of a sweep CSV as tuples in column order; a last line cut short is dropped.

    A header other than ``columns`` or a malformed line in the middle is a :class:`UavaiError`.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        return []
    except (OSError, UnicodeDecodeError) as exc:
        raise UavaiError(f"cannot read {p}: {exc}") from None
    lines = text.split("\n")
    lines.pop()          # "" after the final newline, or a last line cut short
    if not lines:
        return []
    names = [c for c, _ in columns]
    header = next(csv.reader([lines[0]]))
    if header != names:
        raise UavaiError(f"{p}: its columns ({', '.join(header[:5])}, ...) are not those of this sweep; "
                         "use another --out")
    parsers = [_parser(k) for _, k in columns]
    rows = []
    for k, line in enumerate(lines[1:], start=2):
        cells = next(csv.reader([line]), [])
        try:
            if len(cells) != len(names):
                raise ValueError(f"{len(cells)} fields, expected {len(names)}")
            rows.append(tuple(f(c) for f, c in zip(parsers, cells, strict=True)))
        except ValueError as exc:
            if k == len(lines):  # the last line, cut short while it was written
                break
            raise UavaiError(f"{p}, line {k}: malformed row ({exc})") from None
    return rows


def _arrow_type(kind: str):
    import pyarrow as pa

    return {"int": pa.int64(), "float": pa.float64(), "float?": pa.float64(), "str": pa.string()}[kind]


def write_parquet(path: str | os.PathLike, columns: Sequence[tuple[str, str]], rows: Sequence[tuple]) -> None:
    """Write the rows as one Parquet file (pyarrow), atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = [pa.array([r[k] for r in rows], type=_arrow_type(kind)) for k, (_, kind) in enumerate(columns)]
    table = pa.Table.from_arrays(arrays, names=[c for c, _ in columns])
    with atomic_write(path, "wb") as fh:
        pq.write_table(table, fh)


def read_parquet_table(path: str | os.PathLike, columns: Sequence[tuple[str, str]]) -> Table:
    """Rows of a sweep Parquet file as tuples in column order."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = Path(path)
    if not p.exists():
        return []
    try:
        table = pq.read_table(p)
    except (OSError, pa.ArrowException) as exc:
        raise UavaiError(f"cannot read {p}: {exc}") from None
    names = [c for c, _ in columns]
    if table.column_names != names:
        raise UavaiError(f"{p}: its columns are not those of this sweep; use another --out")
    cols = [table.column(c).to_pylist() for c in names]
    return list(zip(*cols, strict=True))


def write_csv(path: str | os.PathLike, columns: Sequence[tuple[str, str]], rows: Iterable[tuple]) -> None:
    with atomic_write(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(csv_text(rows, [c for c, _ in columns]))


# --------------------------------------------------------------------------- tasks

def _point_tasks(config: SweepConfig, point: SweepPoint, model_path: str | None,
                 done: Sequence[dict]) -> list[tuple[Callable, Any]]:
    """(function, task) of every instance of ``point`` that lacks a row of some method."""
    if config.experiment == "static":
        exp = runner.ExperimentConfig(config.hotspots, config.instances, point.root_seed, config.methods,
                                      point.scenario)
        ctx = runner.RunContext(model_path, point.scenario, uav=point.uav, channel=point.channel)
        return [(runner.run_instance, t) for t in runner.plan_tasks(exp, ctx, done)]
    from uavai.experiments import dynamic

    dcfg = dynamic.DynamicConfig(hotspots=config.hotspots, instances=config.instances, seed=point.root_seed,
                                 methods=config.methods, scenario=point.scenario, uav=point.uav,
                                 channel=point.channel, **dict(point.mission))
    have: dict[tuple[int, int], set[str]] = {}
    for r in done:
        have.setdefault((r["n_hotspots"], r["instance"]), set()).add(r["method"])
    return [(dynamic.run_dynamic_instance, dynamic.DynamicTask(dcfg, n, i, model_path))
            for n in config.hotspots for i in range(config.instances)
            if not set(config.methods) <= have.get((n, i), set())]


def _task_size(task: Any) -> int:
    return int(task.n)


# --------------------------------------------------------------------------- models

def model_paths(config: SweepConfig, points: Sequence[SweepPoint], cache_dir: str | os.PathLike, *,
                workers: int | None, progress: bool, log: Callable[[str], None]) -> dict[int, str | None]:
    """The model file of each point (trained or taken from the cache, one per distinct scenario
    parameters: the maps and the demonstrations depend on them; UAV and channel are the defaults'),
    or None for every point when only the optimizer runs."""
    from uavai.planners import planner_info

    if not any(planner_info(m).needs_model for m in config.methods):
        return {p.index: None for p in points}
    from uavai.experiments.reproduce import ReproduceConfig, ensure_model

    by_scenario: dict[Any, str] = {}
    out: dict[int, str | None] = {}
    for p in points:
        if p.scenario not in by_scenario:
            rc = ReproduceConfig(examples=config.examples, hotspots=config.hotspots,
                                 instances=config.instances, seed=config.model_seed,
                                 methods=config.methods, scenario=p.scenario)
            path, _ = ensure_model(rc, cache_dir, workers=workers, progress=progress, log=log)
            by_scenario[p.scenario] = str(path)
        out[p.index] = by_scenario[p.scenario]
    return out


# --------------------------------------------------------------------------- the driver

@dataclass
class SweepRun:
    """What :func:`run_sweep` did: the table (rows in column order), the tasks run now, the wall time."""

    columns: list[tuple[str, str]]
    rows: Table
    tasks_run: int
    tasks_total: int
    elapsed_s: float


def _rows_by_point(config: SweepConfig, points: Sequence[SweepPoint], columns: Sequence[tuple[str, str]],
                   table: Table, source: Path) -> tuple[dict[int, list[dict]], Table]:
    """Group the rows read back by point (checking they belong to it); duplicates dropped."""
    names = [c for c, _ in columns]
    n_swept = len(config.swept)
    by: dict[int, list[dict]] = {}
    seen: set[tuple] = set()
    kept: Table = []
    for row in table:
        d = dict(zip(names, row, strict=True))
        k = d["point"]
        if not 0 <= k < len(points):
            raise UavaiError(f"{source}: row of point {k}, but this sweep has {len(points)} points; "
                             "use another --out")
        p = points[k]
        if d["root_seed"] != p.root_seed or tuple(row[2:2 + n_swept]) != tuple(v for _, v in p.values):
            raise UavaiError(f"{source}: the row of point {k} has other parameters than this sweep's point "
                             f"{k}; use another --out")
        key = (k, d["n_hotspots"], d["instance"], d["method"])
        if key in seen:
            continue
        seen.add(key)
        kept.append(row)
        by.setdefault(k, []).append(d)
    return by, kept


def sort_table(config: SweepConfig, columns: Sequence[tuple[str, str]], rows: Iterable[tuple]) -> Table:
    names = [c for c, _ in columns]
    ip, inn, ii, im = (names.index(c) for c in ("point", "n_hotspots", "instance", "method"))
    order = {m: k for k, m in enumerate(config.methods)}
    return sorted(rows, key=lambda r: (r[ip], r[inn], r[ii], order.get(r[im], len(order)), r[im]))


def _guard(out: Path, config: SweepConfig) -> dict[str, Any]:
    """Refuse a folder that holds another sweep (other configuration or code); return sweep.json."""
    from uavai.experiments.reproduce import package_digest

    wanted = {"config": config.to_dict(), "code": package_digest()}
    guard = out / "sweep.json"
    has_rows = (out / "results.csv").exists() or (out / "results.parquet").exists()
    if guard.exists() and has_rows:
        try:
            before = json.loads(guard.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise UavaiError(f"{guard}: unreadable ({exc}); remove it or use another --out") from None
        if not isinstance(before, dict) or {k: before.get(k) for k in wanted} != wanted:
            raise UavaiError(f"{out} holds a sweep with another configuration or another version of the "
                             f"code (see {guard}); use another --out or remove that folder")
    elif has_rows:
        raise UavaiError(f"{out} holds results but no sweep.json; use another --out")
    return wanted


def run_sweep(config: SweepConfig, out_dir: str | os.PathLike, *, executor: Executor | None = None,
              cache_dir: str | os.PathLike | None = None, model_workers: int | None = None,
              progress: Callable[[int, int], None] | None = None, show_progress: bool = False,
              check_model: Callable[[str | None], None] | None = None,
              log: Callable[[str], None] = lambda s: None) -> SweepRun:
    """Run (or resume) ``config`` into ``out_dir``; return the whole table.

    ``executor``: any :class:`concurrent.futures.Executor` (not shut down here); None runs every task
    serially in this process. ``progress(done, total)`` is called after each task (in tasks).
    ``check_model(path)`` is called with each model file before any task (e.g. that a cluster's
    workers can read it).
    """
    from uavai.experiments.reproduce import default_cache_dir

    start = time.perf_counter()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise UavaiError(f"--out {out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    wanted = _guard(out, config)
    points = config.points()
    columns = table_columns(config)
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    models = model_paths(config, points, cache, workers=model_workers, progress=show_progress, log=log)
    for path in dict.fromkeys(models.values()):
        if check_model is not None:
            check_model(path)
    write_json(out / "sweep.json", {**wanted, "models": sorted({m for m in models.values() if m})})

    csv_path, pq_path = out / "results.csv", out / "results.parquet"
    source = csv_path if csv_path.exists() else pq_path
    table = read_csv_table(csv_path, columns) if csv_path.exists() else read_parquet_table(pq_path, columns)
    done_by_point, rows = _rows_by_point(config, points, columns, table, source)
    del table
    names = [c for c, _ in columns]
    im, inn, ii = names.index("method"), names.index("n_hotspots"), names.index("instance")
    have = {(r[0], r[inn], r[ii], r[im]) for r in rows}

    work: list[tuple[SweepPoint, Callable, Any]] = []
    for p in points:
        for fn, task in _point_tasks(config, p, models[p.index], done_by_point.get(p.index, [])):
            work.append((p, fn, task))
    done_by_point.clear()
    n_work = len(work)
    total = config.n_tasks
    finished = total - len(work)
    write_csv(csv_path, columns, sort_table(config, columns, rows))    # a clean file to append to
    if progress:
        progress(finished, total)
    exp_names = [c for c, _ in experiment_columns(config.experiment)]

    with open(csv_path, "a", encoding="utf-8", newline="") as fh:
        def record(point: SweepPoint, new: list[dict]) -> None:
            nonlocal finished
            lead = (point.index, point.root_seed, *(v for _, v in point.values))
            fresh = []
            for r in new:
                key = (point.index, r["n_hotspots"], r["instance"], r["method"])
                if key in have:
                    continue
                have.add(key)
                fresh.append((*lead, *(r[c] for c in exp_names)))
            fh.write(csv_text(fresh))
            fh.flush()
            rows.extend(fresh)
            finished += 1
            if progress:
                progress(finished, total)

        if executor is None:
            for point, fn, task in work:
                record(point, fn(task))
        else:
            futures: dict[Future, SweepPoint] = {}
            try:
                # largest instances first: the last tasks to finish are then short ones
                for point, fn, task in sorted(work, key=lambda w: -_task_size(w[2])):
                    futures[executor.submit(fn, task)] = point
                del work
                for fut in as_completed(futures):
                    record(futures.pop(fut), fut.result())
            except BaseException:
                for fut in futures:
                    fut.cancel()
                raise
    rows = sort_table(config, columns, rows)
    write_csv(csv_path, columns, rows)
    write_parquet(pq_path, columns, rows)
    return SweepRun(columns, rows, n_work, total, time.perf_counter() - start)


def read_sweep_table(out_dir: str | os.PathLike, config: SweepConfig) -> tuple[list[tuple[str, str]], Table]:
    """The table of a finished sweep, read back from ``results.parquet``."""
    columns = table_columns(config)
    return columns, read_parquet_table(Path(out_dir) / "results.parquet", columns)


def sweep(config: SweepConfig, out_dir: str | os.PathLike, *, workers: int | None = None,
          scheduler: str | None = None, dask_local: int | None = None,
          cache_dir: str | os.PathLike | None = None, progress: bool = True, command: str = "uavai sweep",
          log: Callable[[str], None] = lambda s: None) -> Path:
    """Run ``config`` on the executor the options choose (:func:`uavai.experiments.executors.open_executor`),
    then draw the figures and write the report from the table on disk; return the report's path."""
    from tqdm import tqdm

    from uavai.experiments.executors import open_executor
    from uavai.experiments.sweep_report import build_report, write_figures

    out = Path(out_dir)
    with open_executor(workers=workers, scheduler=scheduler, dask_local=dask_local) as info:
        log(f"sweep: {config.n_points} points, {config.n_tasks} tasks on {info.description}")
        with tqdm(total=config.n_tasks, desc="tasks", unit="task", disable=not progress or None,
                  file=sys.stderr) as bar:
            def tick(done: int, total: int) -> None:
                bar.n = done
                bar.refresh()

            result = run_sweep(config, out, executor=info.executor, cache_dir=cache_dir,
                               model_workers=info.workers if info.client is None else None,
                               progress=tick, show_progress=progress, check_model=info.check_workers_read,
                               log=log)
    columns, rows = read_sweep_table(out, config)     # figures and report from the data on disk
    points = config.points()
    figures = write_figures(out, config, points, columns, rows)
    models = json.loads((out / "sweep.json").read_text(encoding="utf-8")).get("models", [])
    text = build_report(config, points, columns, rows, figures, command=command, executor=info.description,
                        elapsed_s=result.elapsed_s, tasks_run=result.tasks_run, models=models)
    with atomic_write(out / "report.md", "w", encoding="utf-8") as fh:
        fh.write(text)
    return out / "report.md"
