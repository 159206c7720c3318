"""The deadline experiment under uncertainty: does the world model help when the demand is hidden and
some hotspots hold much more or much less than expected? (docs/mission.md, "Deadline experiment")

Instance (N, i): the static evaluation's scenario (N, i) (same hotspots, same users), in which
``round(perturbed_share N)`` hotspots, drawn from an independent stream, have their users' demand
multiplied by 2 or by 0.5 (alternately; their service time doubles or halves, their rate is unchanged).
The deadline is T = f x the optimizer's completion time on the true instance, for every f in
``factors``. Every method flies the same instance with hidden demand (the world model's predictions
until a hotspot is reached), except the upper bound:

- ``optimizer-full``: the prize-collecting optimizer with a budget T on the true problem (prize = data,
  Mbit), flown without uncertainty: the upper bound;
- ``optimizer-prior``: the same optimizer on the world model's expectations, re-solved at every hotspot
  from the filtered belief of the clock with the time left;
- ``ain``, ``ain-paper``, ``ql``: the learned planners with Kalman filtering in flight, replanning on an
  abnormal observation (docs/mission.md, "In-flight belief");
- ``ain-open``, ``ain-paper-open``: the same planners in open loop (the belief never corrected);
- ablation, ``<planner>/1-demo`` and ``<planner>/shuffled-pi``: filtered ``ain`` / ``ain-paper`` with
  a world model from 1 demonstration, or the trained model with its Pi shuffled over the letters.

Metrics per mission: data delivered before T (Mbit), hotspots served, deadline met, and the abnormality
flags against the perturbed hotspots the UAV observed (precision, recall).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavai.errors import ParameterError
from uavai.experiments.dynamic import worker_model
from uavai.experiments.rows import gather_rows
from uavai.experiments.runner import instance_seeds
from uavai.mission.belief import DeadlineOptimizer, InFlight, data_before_s
from uavai.mission.simulator import MissionParams, simulate_mission
from uavai.network.scenario import Scenario, Users, random_scenario
from uavai.params import ScenarioParams, check_counts, check_int, check_range

Row = dict[str, Any]

#: The methods of the experiment, in the order reported.
METHODS = ("optimizer-full", "optimizer-prior", "ain", "ain-open", "ain-paper", "ain-paper-open", "ql")
#: World-model ablation: filtered planner x model variant.
ABLATION = ("ain/1-demo", "ain/shuffled-pi", "ain-paper/1-demo", "ain-paper/shuffled-pi")
#: Upper bound every method is compared with.
UPPER = "optimizer-full"

LABELS = {
    "optimizer-full": "optimizer, full knowledge (upper bound)",
    "optimizer-prior": "optimizer on expectations, re-solved at every hotspot",
    "ain": "AIn + local search, filtered",
    "ain-open": "AIn + local search, open loop",
    "ain-paper": "AIn (paper, §3.2), filtered",
    "ain-paper-open": "AIn (paper, §3.2), open loop",
    "ql": "modified-QL, filtered",
    "ain/1-demo": "AIn + local search, filtered, model from 1 demonstration",
    "ain/shuffled-pi": "AIn + local search, filtered, shuffled Pi",
    "ain-paper/1-demo": "AIn (paper, §3.2), filtered, model from 1 demonstration",
    "ain-paper/shuffled-pi": "AIn (paper, §3.2), filtered, shuffled Pi",
}

COLUMNS = ("n_hotspots", "instance", "seed", "factor", "method", "deadline_s", "data_mbit", "data_ratio",
           "served", "deadline_met", "late_s", "completion_time_s", "observed", "perturbed_observed",
           "flagged", "true_flags", "replans")


#: The planners' own names (the labels of the figures and the static report).
PLANNER_LABELS = {"ain": "AIn + local search", "ain-paper": "AIn (paper, §3.2)"}


def label(method: str) -> str:
    return LABELS.get(method, method)


@dataclass(frozen=True)
class DeadlineConfig:
    """What to run: N values, instances per N, deadline factors f, the perturbation, the methods."""

    hotspots: tuple[int, ...] = (20, 50)
    instances: int = 10
    seed: int = 0
    factors: tuple[float, ...] = (0.6, 0.8)
    perturbed_share: float = 0.2
    perturbation: tuple[float, ...] = (2.0, 0.5)
    methods: tuple[str, ...] = METHODS + ABLATION
    scenario: ScenarioParams = field(default_factory=ScenarioParams)

    def __post_init__(self) -> None:
        own = "DeadlineConfig"
        object.__setattr__(self, "hotspots", check_counts(f"{own}.hotspots", self.hotspots))
        check_int(f"{own}.instances:", self.instances, 1)
        check_int(f"{own}.seed:", self.seed)
        object.__setattr__(self, "factors", tuple(float(f) for f in self.factors))
        for f in self.factors:
            check_range(own, "factors", f, 0.0, 1.0, lo_open=True)
        check_range(own, "perturbed_share", self.perturbed_share, 0.0, 1.0)
        object.__setattr__(self, "perturbation", tuple(float(x) for x in self.perturbation))
        for x in self.perturbation:
            check_range(own, "perturbation", x, 0.0, None, lo_open=True)
        unknown = [m for m in self.methods if m not in METHODS + ABLATION]
        if unknown or not self.methods:
            raise ParameterError(f"{own}.methods: unknown method {unknown[0] if unknown else None!r}; "
                                 f"expected some of {', '.join(METHODS + ABLATION)}")
        object.__setattr__(self, "methods", tuple(dict.fromkeys((UPPER, *self.methods))))

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        for k in ("hotspots", "factors", "perturbation", "methods"):
            d[k] = list(d[k])
        return d


def deadline_instance(config: DeadlineConfig, n: int, i: int) -> tuple[Scenario, np.ndarray, int, int]:
    """(scenario with the perturbed demands, demand factor per hotspot, scenario seed, planner seed)."""
    seed, planner_seed = instance_seeds(config.seed, n, i)
    base = random_scenario(n, seed, which="test", params=config.scenario)
    scenario, factor = perturb_demand(base, seed, config.perturbed_share, config.perturbation)
    return scenario, factor, seed, planner_seed


def perturb_demand(base: Scenario, seed: int, share: float, perturbation: Sequence[float]
                   ) -> tuple[Scenario, np.ndarray]:
    """``base`` with ``round(share N)`` hotspots' demands multiplied by the ``perturbation`` factors in
    turn (an independent stream of ``seed``): (the scenario, each hotspot's factor)."""
    n = base.n
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1010,)))
    k = round(share * n)
    factor = np.ones(n)
    if k and perturbation:
        chosen = rng.choice(n, size=k, replace=False)
        factor[chosen] = np.resize(np.asarray(perturbation), k)[rng.permutation(k)]
    users = Users(base.users.xy, base.users.hotspot, base.users.demand_mbit * factor[base.users.hotspot])
    scenario = Scenario(base.depot, base.ids, base.centres, users, base.params, base.uav, base.channel, seed,
                        base.intensity)
    return scenario, factor


def shuffled_pi(bundle: Any, seed: int) -> Any:
    """The model with its Pi (adjacency counts) shuffled over the hotspot letters: the same dictionary
    statistics and predictions, transitions assigned to the wrong letters."""
    from uavai.learning.model_io import ModelBundle

    world = bundle.world
    perm = np.concatenate([[0], 1 + np.random.default_rng(seed).permutation(world.n_letters - 1)])
    counts = world.counts[np.ix_(perm, perm)]
    return ModelBundle(dataclasses.replace(world, counts=counts), bundle.extra, bundle.meta, bundle.path)


@dataclass(frozen=True)
class DeadlineTask:
    config: DeadlineConfig
    n: int
    instance: int
    models: tuple[tuple[str, str], ...] = ()      # (variant, model path): "trained", "1-demo"


#: The shuffled-Pi model of each (model file, seed), made once per process: a new model object per task
#: would rebuild its dictionary strings and forget its remembered word distances every time.
_SHUFFLED: dict[tuple[str, int], Any] = {}


def _bundles(task: DeadlineTask) -> dict[str, Any]:
    out = {variant: worker_model(path) for variant, path in task.models}
    if "trained" in out:
        key = (dict(task.models)["trained"], task.config.seed)
        if key not in _SHUFFLED:
            _SHUFFLED[key] = shuffled_pi(out["trained"], task.config.seed)
        out["shuffled-pi"] = _SHUFFLED[key]
    return out


def fly_deadline(method: str, scenario: Scenario, deadline: float, bundles: dict[str, Any],
                 planner_seed: int, schedule: Any = None,
                 planner_options: dict[str, Any] | None = None) -> Any:
    """Fly ``method`` (``planner[-open][/model variant]``, or the upper bound) on ``scenario`` with hidden
    demand and a deadline: the mission result. ``bundles``: model variant -> model bundle; ``schedule``: the
    mission's events (an :class:`~uavai.network.events.EventSchedule`, default none);
    ``planner_options``: keyword options of the learned planner (e.g. ``pi_bins``)."""
    from uavai.learning.filtering import model_obs_noise, model_threshold
    from uavai.planners import make_planner

    params = MissionParams(deadline_s=deadline)
    if method == UPPER:
        return simulate_mission(scenario, DeadlineOptimizer(deadline, seed=planner_seed), schedule,
                                params=params)
    base, _, variant = method.partition("/")
    open_loop = base.endswith("-open")
    planner_name = base[: -len("-open")] if open_loop else base
    bundle = bundles.get(variant or "trained")
    if bundle is None:
        raise ParameterError(f"deadline experiment: method {method!r} needs the "
                             f"{variant or 'trained'!r} model")
    policy = "every" if planner_name == "optimizer-prior" else "abnormal"
    inflight = InFlight(bundle.world, threshold=model_threshold(bundle), filtering=not open_loop,
                        hidden_demand=True, replan=policy,
                        obs_noise=model_obs_noise(bundle))
    if planner_name == "optimizer-prior":
        planner: Any = DeadlineOptimizer(deadline, inflight=inflight, seed=planner_seed)
    else:
        planner = make_planner(planner_name, bundle, seed=planner_seed, **(planner_options or {}))
    return simulate_mission(scenario, planner, schedule, params=params, inflight=inflight)


def run_deadline_instance(task: DeadlineTask) -> list[Row]:
    """Every factor f and method on instance (N, i) of ``task``: one row each."""
    config = task.config
    scenario, factor, seed, planner_seed = deadline_instance(config, task.n, task.instance)
    head = {"n_hotspots": task.n, "instance": task.instance, "seed": seed}
    return fly_rows(scenario, factor, planner_seed, config.factors, config.methods, _bundles(task), head)


def fly_rows(scenario: Scenario, factor: np.ndarray, planner_seed: int, factors: Sequence[float],
             methods: Sequence[str], bundles: dict[str, Any], head: Row,
             alias: dict[str, str] | None = None) -> list[Row]:
    """Every deadline factor f and method on one instance (``head``: the instance's columns): the
    deadline T = f x the optimizer's completion time on the true instance, each method flown by
    :func:`fly_deadline` (``alias``: method name -> the name it flies as), the data before T against
    the upper bound's (the first method), and the abnormality flags against the perturbed hotspots."""
    from uavai.routing import Problem, solve

    alias = alias or {}
    full_time = solve(Problem.from_scenario(scenario), "default", seed=planner_seed).metrics.completion_time_s
    perturbed = {h for h, f in zip(scenario.ids, factor, strict=True) if f != 1.0}
    rows = []
    for f in factors:
        deadline = f * full_time
        upper = None
        for method in methods:
            res = fly_deadline(alias.get(method, method), scenario, deadline, bundles, planner_seed)
            data = data_before_s(res, deadline)
            if alias.get(method, method) == UPPER:
                upper = data
            observed = {o.hotspot for o in res.observations}
            flagged = set(res.abnormalities)
            rows.append({
                **head, "factor": f,
                "method": method, "deadline_s": deadline, "data_mbit": data,
                "data_ratio": data / upper if upper else math.nan, "served": len(res.served),
                "deadline_met": int(bool(res.deadline_met)),
                "late_s": max(0.0, res.completion_time_s - deadline),
                "completion_time_s": res.completion_time_s, "observed": len(observed),
                "perturbed_observed": len(observed & perturbed), "flagged": len(flagged),
                "true_flags": len(flagged & perturbed), "replans": int(res.replan_ms.size)})
    return rows


def run_deadline(config: DeadlineConfig, models: dict[str, str], *, executor: Executor | None = None,
                 on_rows: Callable[[list[Row]], None] | None = None) -> list[Row]:
    """Every (instance, factor, method) row, sorted; ``models`` maps "trained" / "1-demo" to model files."""
    tasks = [DeadlineTask(config, n, i, tuple(sorted(models.items())))
             for n in config.hotspots for i in range(config.instances)]
    rows = gather_rows(run_deadline_instance, tasks, executor, on_rows)
    order = {m: k for k, m in enumerate(config.methods)}
    return sorted(rows, key=lambda r: (r["n_hotspots"], r["factor"], r["instance"], order[r["method"]]))


# --------------------------------------------------------------------------- summaries, table, figure

def summarise_deadline(rows: Sequence[Row]) -> list[Row]:
    """One line per (N, f, method): means over instances, flags pooled over them."""
    keys = list(dict.fromkeys((r["n_hotspots"], r["factor"], r["method"]) for r in rows))
    out = []
    for n, f, m in keys:
        mine = [r for r in rows if (r["n_hotspots"], r["factor"], r["method"]) == (n, f, m)]
        ratio = np.array([r["data_ratio"] for r in mine], dtype=float)
        flagged = sum(r["flagged"] for r in mine)
        true = sum(r["true_flags"] for r in mine)
        pert = sum(r["perturbed_observed"] for r in mine)
        filtered = "-open" not in m and m != UPPER
        out.append({
            "n_hotspots": n, "factor": f, "method": m, "instances": len(mine),
            "data_mbit": float(np.mean([r["data_mbit"] for r in mine])),
            "ratio_mean": float(np.nanmean(ratio)) if np.isfinite(ratio).any() else math.nan,
            "ratio_min": float(np.nanmin(ratio)) if np.isfinite(ratio).any() else math.nan,
            "served": float(np.mean([r["served"] for r in mine])),
            "met": sum(r["deadline_met"] for r in mine), "late_max_s": max(r["late_s"] for r in mine),
            "precision": true / flagged if flagged and filtered else math.nan,
            "recall": true / pert if pert and filtered else math.nan, "flagged": flagged, "perturbed": pert,
        })
    return out


def _pct(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{100 * x:.1f} %"


def deadline_table(rows: Sequence[Row]) -> str:
    """Markdown: one line per (N, f, method)."""
    lines = ["| N | f | method | data before T (Mbit) | % of full knowledge, mean (min) | served |"
             " deadline met | latest return after T (s) | abnormality precision | recall |",
             "|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    for s in summarise_deadline(rows):
        lines.append(
            f"| {s['n_hotspots']} | {s['factor']:g} | {label(s['method'])} | {s['data_mbit']:.0f} | "
            f"{_pct(s['ratio_mean'])} ({_pct(s['ratio_min'])}) | {s['served']:.1f} | "
            f"{s['met']}/{s['instances']} | {s['late_max_s']:.0f} | {_pct(s['precision'])} | "
            f"{_pct(s['recall'])} |")
    return "\n".join(lines) + "\n"


def _get(summary: Sequence[Row], n: int, f: float, m: str) -> Row | None:
    return next((s for s in summary if (s["n_hotspots"], s["factor"], s["method"]) == (n, f, m)), None)


def deadline_reading(rows: Sequence[Row]) -> list[str]:
    """Sentences computed from the rows: the targets, and where the world model helps and where not."""
    summary = summarise_deadline(rows)
    ns = sorted({s["n_hotspots"] for s in summary})
    fs = sorted({s["factor"] for s in summary})
    out = []
    f_target = 0.8 if 0.8 in fs else fs[-1]
    for n in ns:
        a, o = _get(summary, n, f_target, "ain"), _get(summary, n, f_target, "ain-open")
        if a is None:
            continue
        verdict = "met" if a["ratio_mean"] >= 0.95 and a["met"] == a["instances"] else "NOT met"
        line = (f"- Target at N = {n}, f = {f_target:g} (filtered AIn + local search delivers >= 95 % of the "
                f"full-knowledge optimizer's data and meets every deadline): **{verdict}**: "
                f"{_pct(a['ratio_mean'])} on average (lowest instance {_pct(a['ratio_min'])}), "
                f"deadline met on {a['met']}/{a['instances']}")
        if o is not None:
            line += (f"; the open loop beside it: {_pct(o['ratio_mean'])}, deadline met on "
                     f"{o['met']}/{o['instances']} (latest return {o['late_max_s']:.0f} s after T)")
        out.append(line + ".")
    pooled = [r for r in rows if r["method"] in ("ain", "ain-paper", "ql", "optimizer-prior")]
    flagged = sum(r["flagged"] for r in pooled)
    true = sum(r["true_flags"] for r in pooled)
    pert = sum(r["perturbed_observed"] for r in pooled)
    if pert:
        prec, rec = (true / flagged if flagged else math.nan), true / pert
        verdict = "met" if prec >= 0.9 and rec >= 0.9 else "NOT met"
        out.append(f"- Abnormality detection (every filtered mission of the trained model, pooled): "
                   f"precision {_pct(prec)}, recall {_pct(rec)} over {pert} perturbed hotspots observed "
                   f"(target >= 90 % each: **{verdict}**).")
    prior = [s for s in summary if s["method"] == "optimizer-prior" and s["factor"] == f_target]
    if prior:
        out.append("- The optimizer on the same expectations, re-solved at every hotspot, reaches "
                   + ", ".join(f"{_pct(s['ratio_mean'])} at N = {s['n_hotspots']}" for s in prior)
                   + f" (f = {f_target:g}): the gap to full knowledge is what knowing every hotspot's users "
                   "in advance is worth (its rate decides how much data a second of hovering brings), not "
                   "a weakness of one planner.")
    out += _where_it_helps(rows, summary)
    # filtering against the open loop
    for planner in ("ain", "ain-paper"):
        parts = []
        for n in ns:
            for f in fs:
                a, o = _get(summary, n, f, planner), _get(summary, n, f, planner + "-open")
                if a and o:
                    parts.append(f"N = {n}, f = {f:g}: deadline met {a['met']}/{a['instances']} vs "
                                 f"{o['met']}/{o['instances']}, data {_pct(a['ratio_mean'])} vs "
                                 f"{_pct(o['ratio_mean'])}")
        if parts:
            out.append(f"- Filtering against the open loop, {PLANNER_LABELS[planner]}: "
                       + "; ".join(parts) + ". The open loop never sees the delays: it keeps serving and "
                       "comes back after T; its data is counted only up to T.")
    # ablation
    for planner in ("ain", "ain-paper"):
        parts = []
        for variant in ("1-demo", "shuffled-pi"):
            diffs = []
            for n in ns:
                for f in fs:
                    a, v = _get(summary, n, f, planner), _get(summary, n, f, f"{planner}/{variant}")
                    if a and v:
                        diffs.append(100 * (a["ratio_mean"] - v["ratio_mean"]))
            if diffs:
                parts.append(f"{variant}: {min(diffs):+.1f} to {max(diffs):+.1f} points")
        if parts:
            out.append(f"- World-model ablation, {PLANNER_LABELS[planner]} (trained model minus the "
                       "variant, share of the full-knowledge data): " + "; ".join(parts) + ".")
    return out


def _where_it_helps(rows: Sequence[Row], summary: Sequence[Row]) -> list[str]:
    """The plain verdict: where the learned world model changes the outcome and where it does not."""
    def pooled(methods: Sequence[str]) -> tuple[float, int, int]:
        mine = [r for r in rows if r["method"] in methods]
        flagged = sum(r["flagged"] for r in mine)
        return (sum(r["true_flags"] for r in mine) / flagged if flagged else math.nan,
                sum(r["deadline_met"] for r in mine), len(mine))

    trained_p, met_f, n_f = pooled(("ain", "ain-paper"))
    one_p, _, _ = pooled(("ain/1-demo", "ain-paper/1-demo"))
    _, met_o, n_o = pooled(("ain-open", "ain-paper-open"))
    diffs = []
    for s in summary:
        base, _, variant = s["method"].partition("/")
        if variant:
            ref = _get(summary, s["n_hotspots"], s["factor"], base)
            if ref is not None:
                diffs.append(100 * (ref["ratio_mean"] - s["ratio_mean"]))
    out = []
    if n_f and n_o:
        out.append(
            f"- **What closes the loop is the clock, not what was learned.** The filtered AIn planners meet "
            f"the deadline on {met_f}/{n_f} missions, the same planners in open loop on {met_o}/{n_o}: what "
            "closes it is the measured time since take-off, which the Kalman filter takes in (with the "
            "in-flight noise its belief follows the clock); the model-free planner of the section 'A world "
            "worth learning' (on the channel prior, no letter known) meets its deadlines too. "
            "The abnormality flags' precision is "
            f"{_pct(trained_p)} with the trained model and {_pct(one_p)} with a model from 1 demonstration: "
            "what differs is the threshold's calibration sample (5 surprises against thousands), not the "
            "learned statistics (in this world every place's users follow one law; the experiment of a "
            "world whose demand recurs is the section 'A world worth learning').")
    if diffs:
        out.append(
            f"- **What the learned statistics add here: nothing measurable.** The data delivered does not "
            f"depend on what was learned: per "
            f"(N, f), the trained model delivers {min(diffs):+.1f} to {max(diffs):+.1f} points (of the "
            "full-knowledge data) more than the 1-demonstration or shuffled-Pi model, i.e. sometimes "
            "less. The learned per-letter statistics are the channel-model prior again (every hotspot's "
            "users follow the same law), so they predict no hotspot better than the prior does, and the "
            "routes come from the local search (AIn + local search) or are no better with more data "
            "(AIn (paper, §3.2), see the static ablation).")
    return out


def plot_deadline(rows: Sequence[Row]):
    """Figure: share of the full-knowledge data delivered before T, and deadlines met, per method."""
    from matplotlib.figure import Figure

    summary = summarise_deadline(rows)
    fs = sorted({s["factor"] for s in summary})
    ns = sorted({s["n_hotspots"] for s in summary})
    methods = [m for m in dict.fromkeys(s["method"] for s in summary) if m != UPPER]
    fig = Figure(figsize=(5.2 * len(fs), 7.4), layout="constrained")
    axes = fig.subplots(2, len(fs), squeeze=False)
    width = 0.8 / max(1, len(methods))
    cmap = [f"C{k % 10}" for k in range(len(methods))]
    for col, f in enumerate(fs):
        for k, m in enumerate(methods):
            xs = np.arange(len(ns)) + (k - (len(methods) - 1) / 2) * width
            vals = [_get(summary, n, f, m) for n in ns]
            ratio = [100 * v["ratio_mean"] if v else np.nan for v in vals]
            met = [100 * v["met"] / v["instances"] if v else np.nan for v in vals]
            hatch = "//" if "open" in m else (".." if "/" in m else None)
            axes[0][col].bar(xs, ratio, width, color=cmap[k], hatch=hatch, label=label(m))
            axes[1][col].bar(xs, met, width, color=cmap[k], hatch=hatch)
        for row, ylab in ((0, "data before T, % of full knowledge"), (1, "deadline met (% of instances)")):
            ax = axes[row][col]
            ax.set_xticks(np.arange(len(ns)), [f"N = {n}" for n in ns])
            ax.set_ylabel(ylab)
            ax.grid(alpha=0.3, axis="y")
            ax.set_title(f"deadline T = {f:g} x optimizer's completion time", fontsize=9)
        axes[0][col].axhline(95, color="k", lw=0.8, ls="--")
        axes[0][col].set_ylim(50, 110)
        axes[1][col].set_ylim(0, 105)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=7, frameon=False)
    return fig


def save_deadline_figure(rows: Sequence[Row], path: Any) -> None:
    from uavai.fileio import write_with

    fig = plot_deadline(rows)
    write_with(path, lambda fh: fig.savefig(fh, format="png", dpi=110))


# --------------------------------------------------------------------------- in `uavai reproduce`

#: The experiment's sizes in a reproduction: these N when the run has them (the first only for runs
#: with fewer than :data:`REPRODUCE_INSTANCES` instances per N, e.g. ``--quick``), else its smallest N.
REPRODUCE_HOTSPOTS = (20, 50)
REPRODUCE_INSTANCES = 10


def reproduce_config(config: Any) -> DeadlineConfig:
    """The :class:`DeadlineConfig` of a reproduction (a ``ReproduceConfig``)."""
    ns = tuple(n for n in REPRODUCE_HOTSPOTS if n in config.hotspots) or (min(config.hotspots),)
    instances = min(config.instances, REPRODUCE_INSTANCES)
    if instances < REPRODUCE_INSTANCES:
        ns = ns[:1]
    return DeadlineConfig(hotspots=ns, instances=instances, seed=config.seed, scenario=config.scenario)


def _write_csv(path: Any, rows: Sequence[Row]) -> None:
    from uavai.experiments.rows import write_rows

    write_rows(path, COLUMNS, rows)


def read_csv(path: Any, expected: int | None = None) -> list[Row] | None:
    """Rows of a complete ``deadline.csv`` (numbers parsed), else None."""
    from uavai.experiments.rows import read_rows

    return read_rows(path, COLUMNS, strings=("method",), expected=expected,
                     ints=("n_hotspots", "instance", "seed", "served", "deadline_met", "observed",
                           "perturbed_observed", "flagged", "true_flags", "replans"))


def deadline_section(out_dir: Any, config: Any, models: dict[str, str], workers: int, *,
                     progress: bool = True, reuse: bool = False,
                     executor: Executor | None = None) -> tuple[str, list[tuple[str, str]]]:
    """Run the experiment for a reproduction: ``deadline.csv``, ``deadline.png`` and the report's
    Markdown (body, [(caption, figure file)]). ``reuse``: a complete CSV of the same run is read back.
    ``executor``: run the instances as its tasks (not shut down here) instead of a pool of ``workers``."""
    import sys
    from pathlib import Path

    from tqdm import tqdm

    from uavai.workers import worker_pool

    dcfg = reproduce_config(config)
    out = Path(out_dir)
    expected = len(dcfg.hotspots) * dcfg.instances * len(dcfg.factors) * len(dcfg.methods)
    rows = read_csv(out / "deadline.csv", expected) if reuse else None
    if rows is None:
        total = len(dcfg.hotspots) * dcfg.instances
        with tqdm(total=total, desc="deadline missions", unit="inst", disable=not progress or None,
                  file=sys.stderr) as bar:
            if executor is not None:
                rows = run_deadline(dcfg, models, executor=executor, on_rows=lambda r: bar.update(1))
            elif workers > 1:
                with worker_pool(workers) as pool:      # its processes die with this one
                    rows = run_deadline(dcfg, models, executor=pool, on_rows=lambda r: bar.update(1))
            else:
                rows = run_deadline(dcfg, models, on_rows=lambda r: bar.update(1))
        _write_csv(out / "deadline.csv", rows)
    save_deadline_figure(rows, out / "deadline.png")
    share = 100 * dcfg.perturbed_share
    body = (f"Hidden demand, deadline T = f x the optimizer's completion time (f = "
            f"{', '.join(f'{f:g}' for f in dcfg.factors)}); in each instance {share:.0f} % of the hotspots "
            f"have their demand multiplied by {' or '.join(f'{x:g}' for x in dcfg.perturbation)} "
            f"(N = {', '.join(map(str, dcfg.hotspots))}, {dcfg.instances} instances per N, the static "
            "instances' scenarios; `uavai.experiments.deadline`, docs/mission.md). Every method but the "
            "upper bound sees only positions and the world model's predictions until it reaches a hotspot. "
            "Data counts up to T only. Precision and recall: abnormality flags against the perturbed "
            "hotspots the UAV reached. Rows: `deadline.csv`.\n\n"
            "Reading (computed from the rows):\n\n" + "\n".join(deadline_reading(rows)) + "\n\n"
            + deadline_table(rows))
    return body, [("Deadline missions under uncertainty: data delivered before T (share of the "
                   "full-knowledge optimizer's) and deadlines met, per method", "deadline.png")]


__all__ = [
    "ABLATION",
    "COLUMNS",
    "METHODS",
    "DeadlineConfig",
    "DeadlineTask",
    "deadline_instance",
    "deadline_reading",
    "deadline_section",
    "deadline_table",
    "fly_deadline",
    "fly_rows",
    "label",
    "perturb_demand",
    "plot_deadline",
    "read_csv",
    "reproduce_config",
    "run_deadline",
    "run_deadline_instance",
    "save_deadline_figure",
    "shuffled_pi",
    "summarise_deadline",
]
