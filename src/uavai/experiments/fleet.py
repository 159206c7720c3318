"""The fleet experiment of ``uavai reproduce`` (docs/fleet.md): makespan and total distance against the
number of UAVs K = 1..4, per method, at N = 20, 50, 100 (those the run has, else its largest N).

Instance (N, i) is the static evaluation's scenario (N, i) (:func:`uavai.experiments.runner.instance_seeds`),
every UAV at the depot; each method with a fleet planner (``optimizer``, ``ain``, ``ql``) plans it with
``plan_fleet`` (with one UAV: exactly its single-UAV plan). Rows: ``fleet.csv``; figure ``fleet.png``.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import os
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavai.experiments.runner import instance_seeds
from uavai.fileio import atomic_write
from uavai.network.fleet import Fleet
from uavai.network.scenario import random_scenario
from uavai.params import ChannelParams, ScenarioParams, UAVParams
from uavai.planners.fleet import FLEET_METHODS, make_fleet_planner
from uavai.routing import FleetProblem, fleet_metrics

#: Sizes, fleet sizes and instances per N of the fleet experiment.
FLEET_HOTSPOTS = (20, 50, 100)
FLEET_UAVS = (1, 2, 3, 4)
FLEET_INSTANCES = 5
COLUMNS = ("n_hotspots", "instance", "uavs", "method", "makespan_s", "distance_m", "sum_rate_mbps",
           "served", "plan_ms")
#: Type of each column ("int", "float", "str"), for tables (sweeps).
COLUMN_KINDS = {"n_hotspots": "int", "instance": "int", "uavs": "int", "method": "str", "makespan_s": "float",
                "distance_m": "float", "sum_rate_mbps": "float", "served": "int", "plan_ms": "float"}


@dataclass(frozen=True)
class FleetConfig:
    hotspots: tuple[int, ...] = FLEET_HOTSPOTS
    uavs: tuple[int, ...] = FLEET_UAVS
    instances: int = FLEET_INSTANCES
    seed: int = 0
    methods: tuple[str, ...] = ("optimizer", "ain", "ql")
    scenario: ScenarioParams = field(default_factory=ScenarioParams)
    uav: UAVParams = field(default_factory=UAVParams)
    channel: ChannelParams = field(default_factory=ChannelParams)

    def to_dict(self) -> dict[str, Any]:
        return {"hotspots": list(self.hotspots), "uavs": list(self.uavs), "instances": self.instances,
                "seed": self.seed, "methods": list(self.methods)}


def fleet_config(hotspots: Sequence[int], instances: int, seed: int, methods: Sequence[str],
                 scenario: ScenarioParams) -> FleetConfig:
    """The fleet experiment of a reproduction with these sizes, instances and methods."""
    ns = tuple(n for n in FLEET_HOTSPOTS if n in hotspots) or (max(hotspots),)
    ms = tuple(m for m in methods if m in FLEET_METHODS)
    # a tenth of the static instances, 2 to 5: --quick stays quick
    return FleetConfig(ns, FLEET_UAVS, min(FLEET_INSTANCES, max(2, instances // 10), instances), seed, ms,
                       scenario)


@dataclass(frozen=True)
class FleetTask:
    """Instance (N, i) of a fleet experiment: every K and method on it; the model read from
    ``model_path`` (once per process)."""

    config: FleetConfig
    n: int
    instance: int
    model_path: str | None = None


#: (method, K) whose kernels this process has run once (:func:`_warm_up`).
_WARM: set[tuple[str, int]] = set()


def _warm_up(config: FleetConfig, model: Any, scenario: Any, depots: np.ndarray) -> None:
    """Plan a few hotspots once per process, method and K with a planner of its own, so that
    ``plan_ms`` never includes loading the kernels (the timed planners' randomness is untouched)."""
    for m in config.methods:
        if (m, len(depots)) not in _WARM:
            planner = make_fleet_planner(m, model if FLEET_METHODS[m] != "fleet-optimizer" else None,
                                         seed=config.seed)
            planner.plan_fleet(scenario.subset(range(min(scenario.n, 8))), depots)
            _WARM.add((m, len(depots)))


def run_fleet_instance(task: FleetTask, model: Any = None) -> list[dict[str, Any]]:
    """One row per (K, method) of instance (N, i) of ``task``. Its planners are made afresh with the
    experiment's seed, so the rows do not depend on which tasks ran before in the process."""
    import time

    from uavai.experiments.dynamic import worker_model

    config = task.config
    if model is None and any(FLEET_METHODS[m] != "fleet-optimizer" for m in config.methods):
        model = worker_model(task.model_path)
    planners = {m: make_fleet_planner(m, model if FLEET_METHODS[m] != "fleet-optimizer" else None,
                                      seed=config.seed) for m in config.methods}
    scen_seed, _ = instance_seeds(config.seed, task.n, task.instance)
    s = random_scenario(task.n, scen_seed, which="test", params=config.scenario)
    if config.uav != s.uav or config.channel != s.channel:       # a sweep's UAV and channel
        s = dataclasses.replace(s, uav=config.uav, channel=config.channel)
    rows = []
    for k in config.uavs:
        fleet = Fleet.shared(s.depot, k)
        fp = FleetProblem.from_scenario(s, fleet)
        _warm_up(config, model, s, fleet.depots)
        for m, p in planners.items():
            t0 = time.perf_counter()
            routes = p.plan_fleet(s, fleet.depots)
            ms = (time.perf_counter() - t0) * 1e3
            met = fleet_metrics(fp, routes)
            rows.append({"n_hotspots": task.n, "instance": task.instance, "uavs": k, "method": m,
                         "makespan_s": met.makespan_s, "distance_m": met.distance_m,
                         "sum_rate_mbps": met.sum_rate_mbps, "served": met.served, "plan_ms": ms})
    return rows


def run_fleet(config: FleetConfig, model: Any = None, *, model_path: str | os.PathLike | None = None,
              executor: Executor | None = None) -> list[dict[str, Any]]:
    """One row per (N, instance, K, method), in that order. With ``executor``, one task per instance
    (its workers read the model from ``model_path``); the rows are those of a serial run."""
    path = None if model_path is None else str(model_path)
    tasks = [FleetTask(config, n, i, path) for n in config.hotspots for i in range(config.instances)]
    if executor is None:
        parts: Iterable[list[dict[str, Any]]] = (run_fleet_instance(t, model) for t in tasks)
    else:
        parts = executor.map(run_fleet_instance, tasks)
    return [row for part in parts for row in part]


def _mean(rows: list[dict], n: int, k: int, m: str, col: str) -> float:
    vals = [r[col] for r in rows if r["n_hotspots"] == n and r["uavs"] == k and r["method"] == m]
    return float(np.mean(vals)) if vals else float("nan")


def fleet_table(rows: list[dict], config: FleetConfig) -> str:
    """Markdown: mean makespan and total distance per N, K and method."""
    lines = ["| N | method | " + " | ".join(f"makespan K={k} (s)" for k in config.uavs) + " | "
             + " | ".join(f"distance K={k} (m)" for k in config.uavs) + " |",
             "|---:|---|" + "---:|" * (2 * len(config.uavs))]
    for n in config.hotspots:
        for m in config.methods:
            ms = " | ".join(f"{_mean(rows, n, k, m, 'makespan_s'):,.0f}" for k in config.uavs)
            ds = " | ".join(f"{_mean(rows, n, k, m, 'distance_m'):,.0f}" for k in config.uavs)
            lines.append(f"| {n} | {m} | {ms} | {ds} |")
    return "\n".join(lines)


def save_fleet_figure(rows: list[dict], config: FleetConfig, path: str | os.PathLike) -> None:
    """fleet.png: makespan (left) and total distance (right) against K, one line per method and N."""
    from matplotlib.figure import Figure

    from uavai.experiments.figures import label, method_style, save_png

    fig = Figure(figsize=(9, 3.6), layout="constrained")
    axes = fig.subplots(1, 2)
    styles = ["-", "--", ":", "-."]
    for ax, col, ylabel in ((axes[0], "makespan_s", "makespan (s)"),
                            (axes[1], "distance_m", "total distance (m)")):
        for j, n in enumerate(config.hotspots):
            for m in config.methods:     # one colour per method, as in every other figure
                ys = [_mean(rows, n, k, m, col) for k in config.uavs]
                ax.plot(config.uavs, ys, styles[j % 4], ms=3, label=f"{label(m)}, N = {n}",
                        **method_style(m))
        ax.set_xlabel("UAVs K")
        ax.set_ylabel(ylabel)
        ax.set_xticks(config.uavs)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6)
    save_png(fig, path, dpi=100)


def fleet_paragraph(rows: list[dict], config: FleetConfig) -> str:
    """The report's reading of the table (numbers from the rows)."""
    n = config.hotspots[-1]
    k = config.uavs[-1]
    parts = []
    if "optimizer" in config.methods:
        one, many = (_mean(rows, n, kk, "optimizer", "makespan_s") for kk in (1, k))
        d1, dk = (_mean(rows, n, kk, "optimizer", "distance_m") for kk in (1, k))
        parts.append(f"At N = {n}, {k} UAVs bring the optimizer's makespan from {one:,.0f} s to "
                     f"{many:,.0f} s ({one / many:.2f} times shorter; {k} would be the ideal), for "
                     f"{dk / d1:.2f} times the "
                     "total distance: hover time dominates, so the fleet divides it, and each UAV flies out "
                     "and back.")
        for m in config.methods:
            if m == "optimizer":
                continue
            ratio = _mean(rows, n, k, m, "makespan_s") / many
            parts.append(f"`{m}` (fleet planner `{FLEET_METHODS[m]}`) reaches {ratio:.3f} times the "
                         f"optimizer's makespan at N = {n}, K = {k}.")
    return " ".join(parts)


def write_fleet_csv(rows: list[dict], path: Path) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([repr(r[c]) if isinstance(r[c], float) else r[c] for c in COLUMNS])
    with atomic_write(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(buf.getvalue())


def fleet_section(out_dir: Path, config: FleetConfig, model_path: Path | None, *,
                  executor: Executor | None = None) -> tuple[str, list[tuple[str, str]]] | None:
    """Run the fleet experiment into ``out_dir`` (``fleet.csv``, ``fleet.png``); the report's Markdown
    and figures, or None when no method of the run has a fleet planner. ``executor``: run the
    instances as its tasks (not shut down here) instead of serially in this process."""
    if not config.methods:
        return None
    model = None
    if executor is None and model_path is not None and any(m != "optimizer" for m in config.methods):
        from uavai.learning.model_io import load_model

        model = load_model(model_path)
    rows = run_fleet(config, model, model_path=model_path, executor=executor)
    write_fleet_csv(rows, out_dir / "fleet.csv")
    save_fleet_figure(rows, config, out_dir / "fleet.png")
    body = (f"K = {', '.join(map(str, config.uavs))} UAVs at the depot fly the static instances' scenarios "
            f"(N = {', '.join(map(str, config.hotspots))}, {config.instances} per N), each method with its "
            "fleet planner (docs/fleet.md; K = 1 is the single-UAV plan). Completion time = makespan, the "
            "last UAV's return. Means; rows: `fleet.csv`.\n\n" + fleet_table(rows, config) + "\n\n"
            + fleet_paragraph(rows, config))
    return body, [("Fleet: makespan and total distance against the number of UAVs", "fleet.png")]


__all__ = ["COLUMNS", "FleetConfig", "FleetTask", "fleet_config", "fleet_section", "fleet_table", "run_fleet",
           "run_fleet_instance", "save_fleet_figure"]
