"""Busy hours, where the order of visits matters: does anything the world model holds beyond a
letter's mean - Pi, the words, Pi conditioned on the time left - use them? (docs/world_model.md,
"Busy hours")

World: the paper's users (sigma = 0) with busy hours (docs/model.md §1b): a share of the places with
``busy_factor`` times their users in a window of the mission, drawn once per map and flown as
users-change events (:func:`uavai.network.events.busy_events`). The demonstrations of this world are
those of the paper's world (the demonstrator solves static examples: the busy hours never reach its
words), so the learned model is the paper's world's, with the shrunk estimator. Beside it: the same
model after ``flights`` missions learned in the busy world (they see the windows), the model-free
planner, Pi shuffled and Pi conditioned on the time left. Instances: ``hotspots`` hotspots of the
training map, deadline ``factor`` x the optimizer's completion time at take-off, hidden demand, the
in-flight filter; the oracle is the optimizer on the truth, re-solved at each event (it sees the users
that are there, not the windows to come). Paired by instance, Wilcoxon signed-rank.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavai.params import ScenarioParams

Row = dict[str, Any]
#: (planner, model variant, planner options) flown on every instance, the oracle apart.
VARIANTS = (("ain", "learned", ()), ("ain", "prior", ()), ("ain", "shuffled-pi", ()), ("ain", "flown", ()),
            ("ain-paper", "learned", ()), ("ain-paper", "learned", (("pi_bins", 4),)),
            ("ain-paper", "shuffled-pi", ()), ("ql", "learned", ()))
#: The paired comparisons the reading reports (a minus b).
PAIRS = (("ain/learned", "ain/prior"), ("ain/learned", "ain/shuffled-pi"), ("ain/flown", "ain/learned"),
         ("ain-paper/learned", "ain-paper/shuffled-pi"), ("ain-paper/learned pi_bins=4", "ain-paper/learned"),
         ("ain/learned", "ql/learned"))
COLUMNS = ("instance", "method", "ratio_pct")


@dataclass(frozen=True)
class BusyConfig:
    instances: int = 20
    hotspots: int = 20
    factor: float = 0.6
    flights: int = 50
    seed: int = 0
    scenario: ScenarioParams = field(default_factory=lambda: ScenarioParams(
        busy_share=0.5, busy_window_s=1800.0, busy_horizon_s=7200.0))


def method_name(planner: str, variant: str, options: Sequence[tuple[str, Any]]) -> str:
    return f"{planner}/{variant}" + "".join(f" {k}={v}" for k, v in options)


def run_busy(config: BusyConfig, learned: Any, threshold: float) -> list[Row]:
    """One row per (instance, method): data before T in % of the oracle's. ``learned``: the model bundle
    (shrunk) of the paper's world; ``threshold``: the prior-only model's abnormality threshold."""
    from uavai.experiments.campaign import CampaignConfig, run_campaign
    from uavai.experiments.deadline import UPPER, fly_deadline, shuffled_pi
    from uavai.experiments.learning import prior_bundle
    from uavai.mission.belief import data_before_s
    from uavai.network.events import EventSchedule, busy_events
    from uavai.network.maps import make_maps
    from uavai.network.scenario import draw_scenario
    from uavai.routing import Problem, solve

    world = config.scenario
    flown = run_campaign(CampaignConfig(missions=config.flights, hotspots=config.hotspots, checkpoints=(),
                                        eval_instances=0, scenario=world, seed=config.seed + 1), learned)[2]
    bundles = {"learned": learned, "prior": prior_bundle(learned, threshold), "flown": flown,
               "shuffled-pi": shuffled_pi(learned, config.seed)}
    _, test = make_maps(world)
    rows: list[Row] = []
    for i in range(config.instances):
        rng = np.random.default_rng([config.seed, 7, i])
        active = np.sort(rng.choice(world.n_train_hotspots, size=config.hotspots, replace=False))
        scen = draw_scenario(test, active, rng, world, seed=i)
        sched = EventSchedule(tuple(busy_events(scen, test, np.random.default_rng([config.seed, 8, i]))))
        full = solve(Problem.from_scenario(scen), "default", seed=i).metrics.completion_time_s
        deadline = config.factor * full
        oracle = data_before_s(fly_deadline(UPPER, scen, deadline, bundles, i, sched), deadline)
        for planner, variant, options in VARIANTS:
            res = fly_deadline(f"{planner}/{variant}", scen, deadline, bundles, i, sched, dict(options))
            ratio = 100 * data_before_s(res, deadline) / oracle if oracle > 0 else math.nan
            rows.append({"instance": i, "method": method_name(planner, variant, options), "ratio_pct": ratio})
    return rows


def reading(rows: Sequence[Row]) -> tuple[str, list[str]]:
    """(Markdown table of the mean share per method, the paired comparisons and the verdict)."""
    from scipy.stats import wilcoxon

    methods = list(dict.fromkeys(r["method"] for r in rows))
    by = {m: {r["instance"]: r["ratio_pct"] for r in rows if r["method"] == m} for m in methods}
    table = ["| method | data before T, % of the oracle's (mean) |", "|---|---:|"]
    table += [f"| {m} | {np.nanmean(list(by[m].values())):.1f} |" for m in methods]
    out, significant = [], False
    for a, b in PAIRS:
        if a not in by or b not in by:
            continue
        keys = sorted(set(by[a]) & set(by[b]))
        d = np.array([by[a][k] - by[b][k] for k in keys])
        nz = d[np.abs(d) > 1e-9]
        p = float(wilcoxon(nz).pvalue) if len(nz) >= 2 else (1.0 if len(nz) == 0 else math.nan)
        significant |= bool(p < 0.05)
        out.append(f"- {a} minus {b}: {d.mean():+.2f} points (wins {(d > 1e-9).sum()}, losses "
                   f"{(d < -1e-9).sum()} of {len(d)}, Wilcoxon p = {p:.2g})")
    out.append("- Verdict: " + ("a difference is significant at 5 %: see above." if significant else
               "no difference is significant at 5 %: nothing the world model holds beyond a letter's mean "
               "(Pi, the words, Pi conditioned on the time left, learning from flights that saw the "
               "windows) uses the busy hours. The demonstrations are time-blind and every deadline cut "
               "scores a hotspot by one value, not by the time of the visit."))
    return "\n".join(table) + "\n", out


def reproduce_config(config: Any) -> BusyConfig:
    """The grid of a reproduction: 10 instances and 20 flights (3 and 5 under ``--quick``), N = 20 or the
    run's largest N below it."""
    quick = config.instances < 10
    top = config.scenario.n_train_hotspots
    fits = [n for n in config.hotspots if 2 <= n <= min(20, top)]
    n = max(fits) if fits else min(20, top)
    world = dataclasses.replace(config.scenario, busy_share=0.5, busy_window_s=1800.0, busy_horizon_s=7200.0)
    return BusyConfig(instances=3 if quick else 10, hotspots=n, flights=5 if quick else 20, seed=config.seed,
                      scenario=world)


def busy_section(out_dir: Any, config: Any, cache: Any) -> tuple[str, list[tuple[str, str]]]:
    """``busy_hours.csv`` and the report's Markdown, with the learning section's shrunk model of the
    paper's world (trained there, or here when missing)."""
    from pathlib import Path

    from uavai.experiments.learning import model_cache_dir, train_models
    from uavai.experiments.learning import reproduce_config as learning_config
    from uavai.experiments.rows import write_rows
    from uavai.learning.model_io import load_model

    bcfg = reproduce_config(config)
    lcfg = dataclasses.replace(learning_config(config), sigmas=(0.0,))
    model_dir = model_cache_dir(cache, "learning", config)
    shrunk, _, threshold, _ = train_models(lcfg, model_dir, workers=1, cache_dir=cache)[0.0]
    rows = run_busy(bcfg, load_model(shrunk), threshold)
    write_rows(Path(out_dir) / "busy_hours.csv", COLUMNS, rows)
    table, lines = reading(rows)
    w = bcfg.scenario
    body = (f"Busy hours (docs/model.md §1b): {100 * w.busy_share:.0f} % of the places with "
            f"{w.busy_factor:g}x their users in a window of {w.busy_window_s:g} s starting in [0, "
            f"{w.busy_horizon_s - w.busy_window_s:g}] s after take-off, flown as users-change events; "
            f"N = {bcfg.hotspots}, {bcfg.instances} instances, deadline {bcfg.factor:g} x the optimizer's "
            f"completion time at take-off, hidden demand; the learned model of the paper's world and the "
            f"same after {bcfg.flights} flights learned in the busy world (`uavai.experiments.busy_hours`; "
            "more instances: `python benchmarks/busy_hours.py`). Rows: `busy_hours.csv`.\n\n"
            + table + "\n" + "\n".join(lines))
    return body, []


__all__ = ["COLUMNS", "PAIRS", "VARIANTS", "BusyConfig", "busy_section", "method_name", "reading",
           "reproduce_config", "run_busy"]
