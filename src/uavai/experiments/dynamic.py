"""The dynamic-mission experiment (paper Fig. 1, §3.2 last paragraph; docs/model.md §6 "time-varying
missions"): every method flies the same missions in which hotspots appear and disappear, replanning
online, and we compare completion time, hotspots served and replanning time per event.

Instances: for every N and instance i, the scenario of the static evaluation's instance (N, i)
(:func:`uavai.experiments.runner.instance_seeds`: same hotspots, same users) and an event schedule drawn from
an independent stream of its scenario seed (:func:`uavai.network.events.events_rng`): ``round(appear_frac N)``
hotspots appear (inactive ones of the test map while there are any, else fresh ones on no map, see
:meth:`DynamicConfig.counts`), ``round(disappear_frac N)`` active ones disappear and
``round(users_frac N)`` change users, at times uniform over the default window of
:func:`uavai.network.events.default_window_s`. Every method flies the same schedule.

One task = one instance, a pure function of its description and the model file, so any
:class:`concurrent.futures.Executor` gives the rows of a serial run (timing columns apart; timings
are only comparable between runs on an idle machine, one worker per core at most).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from uavai.errors import ParameterError
from uavai.experiments.runner import instance_seeds
from uavai.mission.simulator import (
    DEADLINE,
    SKIPPED,
    TOO_LATE,
    VANISHED,
    VANISHED_DURING,
    MissionParams,
    MissionResult,
    simulate_mission,
)
from uavai.network.events import APPEAR, DISAPPEAR, USERS, EventSchedule, events_rng, generate_events
from uavai.network.scenario import Scenario, make_maps, random_scenario
from uavai.params import ChannelParams, ScenarioParams, UAVParams, check_counts, check_int, check_range
from uavai.planners import make_planner

Row = dict[str, Any]

#: Columns of a dynamic-mission row (one per instance and method).
COLUMNS = ("n_hotspots", "instance", "seed", "method", "n_events", "n_appear", "n_disappear", "n_users",
           "known", "served", "missed_skipped", "missed_vanished", "missed_deadline", "missed_late",
           "completion_time_s", "distance_m", "sum_rate_mbps", "plan_ms", "replans",
           "replan_ms_p50", "replan_ms_max", "replan_ms_events")
#: Timing columns: the only ones that differ between two runs of the same configuration.
TIMING = ("plan_ms", "replan_ms_p50", "replan_ms_max", "replan_ms_events")


@dataclass(frozen=True)
class DynamicConfig:
    """What to run: N values, instances per N, root seed, methods, event rates, optional deadline."""

    hotspots: tuple[int, ...] = (20, 50, 100)
    instances: int = 10
    seed: int = 0
    methods: tuple[str, ...] = ("optimizer", "ain", "ain-paper", "ql")
    appear_frac: float = 0.1
    disappear_frac: float = 0.1
    users_frac: float = 0.05
    deadline_s: float | None = None
    scenario: ScenarioParams = field(default_factory=ScenarioParams)
    uav: UAVParams = field(default_factory=UAVParams)
    channel: ChannelParams = field(default_factory=ChannelParams)

    def __post_init__(self) -> None:
        own = "DynamicConfig"
        object.__setattr__(self, "hotspots", check_counts(f"{own}.hotspots", self.hotspots))
        check_int(f"{own}.instances:", self.instances, 1)
        check_int(f"{own}.seed:", self.seed)
        methods = tuple(self.methods)
        if not methods or len(set(methods)) != len(methods):
            raise ParameterError(f"{own}.methods: expected distinct method names, got {self.methods!r}")
        object.__setattr__(self, "methods", methods)
        for name in ("appear_frac", "disappear_frac", "users_frac"):
            check_range(own, name, getattr(self, name), 0.0, 1.0)
        if self.disappear_frac + self.users_frac > 1.0:
            raise ParameterError(f"{own}: disappear_frac + users_frac must be <= 1, got "
                                 f"{self.disappear_frac} + {self.users_frac}")
        if self.deadline_s is not None:
            check_range(own, "deadline_s", self.deadline_s, 0.0, None, lo_open=True)

    def counts(self, n: int) -> tuple[int, int, int, int]:
        """(appearing from the test map, appearing fresh, disappearing, users-changing) hotspots of
        an instance with N = ``n``: ``round(appear_frac N)`` appear, from the test map's inactive
        hotspots as far as there are any, the rest fresh (on no map). The users-changing count is
        capped at N minus the disappearing one: both round up at .5 for odd N (e.g. 0.5 + 0.5 at N = 3),
        and the hotspots they touch are distinct."""
        test_map = self.scenario.n_train_hotspots + self.scenario.n_new_hotspots
        appear = round(self.appear_frac * n)
        from_map = max(0, min(appear, test_map - n))
        disappear = round(self.disappear_frac * n)
        return from_map, appear - from_map, disappear, min(round(self.users_frac * n), n - disappear)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["hotspots"], d["methods"] = list(self.hotspots), list(self.methods)
        return d


def dynamic_instance(config: DynamicConfig, n: int, i: int) -> tuple[Scenario, EventSchedule, int, int]:
    """(scenario, schedule, scenario seed, planner seed) of dynamic instance (N = ``n``, ``i``)."""
    seed, planner_seed = instance_seeds(config.seed, n, i)
    scenario = random_scenario(n, seed, which="test", params=config.scenario)
    if config.uav != scenario.uav or config.channel != scenario.channel:
        scenario = replace(scenario, uav=config.uav, channel=config.channel)
    n_appear, n_fresh, n_disappear, n_users = config.counts(n)
    schedule = generate_events(scenario, make_maps(config.scenario)[1], events_rng(seed),
                               n_appear=n_appear, n_fresh=n_fresh, n_disappear=n_disappear,
                               n_users=n_users)
    return scenario, schedule, seed, planner_seed


def mission_row(result: MissionResult, scenario: Scenario, schedule: EventSchedule) -> Row:
    """The experiment's figures of one mission (the instance columns are added by the caller)."""
    reasons = [r for _, r in result.missed]
    kinds = [e.kind for e in schedule]
    rp = result.replan_ms
    return {
        "method": result.method,
        "n_events": len(schedule),
        "n_appear": kinds.count(APPEAR), "n_disappear": kinds.count(DISAPPEAR),
        "n_users": kinds.count(USERS),
        "known": len(result.served) + len(result.missed),
        "served": len(result.served),
        "missed_skipped": reasons.count(SKIPPED),
        "missed_vanished": reasons.count(VANISHED) + reasons.count(VANISHED_DURING),
        "missed_deadline": reasons.count(DEADLINE),
        "missed_late": reasons.count(TOO_LATE),
        "completion_time_s": result.completion_time_s,
        "distance_m": result.distance_m,
        "sum_rate_mbps": result.sum_rate_mbps,
        "plan_ms": result.plan_ms,
        "replans": int(rp.size),
        "replan_ms_p50": float(np.median(rp)) if rp.size else math.nan,
        "replan_ms_max": float(rp.max()) if rp.size else math.nan,
        "replan_ms_events": " ".join(f"{x:.6g}" for x in rp),
    }


@dataclass(frozen=True)
class DynamicTask:
    """One instance of the experiment and the model file the learned methods need."""

    config: DynamicConfig
    n: int
    instance: int
    model_path: str | None = None


_MODELS: dict[str, Any] = {}


def worker_model(path: str | None) -> Any:
    """The model bundle at ``path``, loaded once per process (the experiments' tasks in a worker)."""
    if path is None:
        return None
    if path not in _MODELS:
        from uavai.learning.model_io import load_model

        _MODELS[path] = load_model(path)
    return _MODELS[path]


def run_dynamic_instance(task: DynamicTask, model: Any = None) -> list[Row]:
    """Fly instance ``task`` with every method of its configuration; one row per method."""
    config = task.config
    scenario, schedule, seed, planner_seed = dynamic_instance(config, task.n, task.instance)
    bundle = model if model is not None else worker_model(task.model_path)
    params = MissionParams(deadline_s=config.deadline_s)
    rows = []
    for method in config.methods:
        planner = make_planner(method, bundle, seed=planner_seed)
        result = simulate_mission(scenario, planner, schedule, params)
        row = {"n_hotspots": task.n, "instance": task.instance, "seed": seed}
        row.update(mission_row(result, scenario, schedule))
        row["method"] = method
        rows.append({c: row[c] for c in COLUMNS})
    return rows


def run_dynamic(config: DynamicConfig, model_path: str | None = None, *,
                executor: Executor | None = None, model: Any = None,
                on_rows: Callable[[list[Row]], None] | None = None) -> list[Row]:
    """Every (instance, method) row of the experiment, sorted by (N, instance, method order).

    With ``executor`` the instances run as its tasks (the model is loaded once per worker from
    ``model_path``); otherwise serially, with ``model`` (already loaded) or ``model_path``.
    ``on_rows`` is called with each instance's rows as they complete (e.g. a progress bar).
    """
    tasks = [DynamicTask(config, n, i, model_path) for n in config.hotspots for i in range(config.instances)]
    rows: list[Row] = []
    if executor is None:
        results: Iterable[list[Row]] = (run_dynamic_instance(t, model) for t in tasks)
    else:
        results = executor.map(run_dynamic_instance, tasks)
    for part in results:
        rows.extend(part)
        if on_rows is not None:
            on_rows(part)
    order = {m: k for k, m in enumerate(config.methods)}
    return sorted(rows, key=lambda r: (r["n_hotspots"], r["instance"], order[r["method"]]))


# --------------------------------------------------------------------------- tables and figures

def _events_ms(rows: Iterable[Row]) -> np.ndarray:
    return np.array([float(x) for r in rows for x in str(r["replan_ms_events"]).split()], dtype=float)


def summarise_dynamic(rows: Sequence[Row]) -> list[Row]:
    """One summary row per (N, method): means over instances, replanning time over every event."""
    out = []
    keys = sorted({(r["n_hotspots"], r["method"]) for r in rows},
                  key=lambda k: (k[0], [r["method"] for r in rows].index(k[1])))
    for n, method in keys:
        mine = [r for r in rows if r["n_hotspots"] == n and r["method"] == method]
        ms = _events_ms(mine)

        def mean(col: str, rows_: list[Row] = mine) -> float:
            return float(np.mean([r[col] for r in rows_]))

        out.append({
            "n_hotspots": n, "method": method, "instances": len(mine),
            "completion_time_s": mean("completion_time_s"),
            "completion_time_sd": float(np.std([r["completion_time_s"] for r in mine])),
            "served": mean("served"), "known": mean("known"),
            "served_pct": 100.0 * sum(r["served"] for r in mine) / max(1, sum(r["known"] for r in mine)),
            "missed_skipped": mean("missed_skipped"), "missed_vanished": mean("missed_vanished"),
            "missed_deadline": mean("missed_deadline"), "missed_late": mean("missed_late"),
            "sum_rate_mbps": mean("sum_rate_mbps"), "distance_m": mean("distance_m"),
            "replans": int(ms.size),
            "replan_ms_p50": float(np.median(ms)) if ms.size else math.nan,
            "replan_ms_p90": float(np.percentile(ms, 90)) if ms.size else math.nan,
            "replan_ms_max": float(ms.max()) if ms.size else math.nan,
        })
    return out


def dynamic_table(rows: Sequence[Row]) -> str:
    """A Markdown table of :func:`summarise_dynamic`: one line per (N, method)."""
    head = ("| N | method | instances | completion time (s) | distance (m) | served / known | missed:"
            " skipped, vanished, deadline, late | sum-rate (Mbit/s) | replans | replan p50 (ms) |"
            " replan p90 (ms) |")
    lines = [head, "|" + "---|" * 11]
    for s in summarise_dynamic(rows):
        lines.append(
            f"| {s['n_hotspots']} | {s['method']} | {s['instances']} | {s['completion_time_s']:.0f}"
            f" ± {s['completion_time_sd']:.0f} | {s['distance_m']:.0f} | {s['served']:.1f} / {s['known']:.1f}"
            f" ({s['served_pct']:.1f} %) | {s['missed_skipped']:.1f}, {s['missed_vanished']:.1f},"
            f" {s['missed_deadline']:.1f}, {s['missed_late']:.1f} | {s['sum_rate_mbps']:.0f}"
            f" | {s['replans']} | {_ms(s['replan_ms_p50'])} | {_ms(s['replan_ms_p90'])} |")
    return "\n".join(lines) + "\n"


def _ms(value: float) -> str:
    """A time in ms for the report; no replans (no value) is a dash, never "nan"."""
    return "-" if math.isnan(value) else f"{value:.3g}"


def plot_dynamic(rows: Sequence[Row]):
    """A matplotlib Figure: completion time, flight distance, % of hotspots served (of all that were
    ever active) and replanning time per event (log), each against N, one line per method."""
    from matplotlib.figure import Figure

    from uavai.experiments.figures import label, method_style

    summary = summarise_dynamic(rows)
    methods = list(dict.fromkeys(s["method"] for s in summary))
    fig = Figure(figsize=(14, 3.4), layout="constrained")
    axes = fig.subplots(1, 4)
    panels = (("completion_time_s", "completion time (s)", False),
              ("distance_m", "flight distance (m)", False),
              ("served_pct", "hotspots served (%)", False),
              ("replan_ms_p50", "replanning per event, p50 (ms)", True))
    for ax, (key, ylabel, log) in zip(axes, panels, strict=True):
        for m in methods:
            mine = [s for s in summary if s["method"] == m]
            ax.plot([s["n_hotspots"] for s in mine], [s[key] for s in mine], label=label(m),
                    **method_style(m))
        ax.set_xlabel("N (hotspots at take-off)")
        ax.set_ylabel(ylabel)
        if log:
            ax.set_yscale("log")
        if key == "served_pct":
            ax.set_ylim(min(90.0, min(s[key] for s in summary) - 1.0), 100.5)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Dynamic missions: hotspots appear and disappear during the flight", fontsize=10)
    return fig


def save_dynamic_figure(rows: Sequence[Row], path) -> None:
    """Draw :func:`plot_dynamic` and write it as PNG, atomically."""
    from uavai.fileio import write_with

    fig = plot_dynamic(rows)
    write_with(path, lambda fh: fig.savefig(fh, format="png", dpi=110))


__all__ = ["COLUMNS", "TIMING", "DynamicConfig", "DynamicTask", "dynamic_instance", "dynamic_table",
           "mission_row", "plot_dynamic", "run_dynamic", "run_dynamic_instance", "save_dynamic_figure",
           "summarise_dynamic"]
