"""A campaign: many missions on one map, the world model learning from each flight (the paper's
self-supervision in flight; docs/world_model.md, "Learning in flight").

Mission k (k = 1..K) draws N hotspots of the map with their users anew (seed stream k), a deadline
T = f x the optimizer's completion time on the true instance, and flies them with hidden demand and
the in-flight Kalman filter (docs/mission.md); with ``learn`` the model then adds what the UAV observed
(:func:`uavai.learning.self_supervised.learn_from_flight`). At the checkpoints (missions flown 0, ...)
the current model is scored on a fixed set of evaluation instances (their own seed stream, never
flown for learning): the mean data delivered before T in % of the oracle's (the prize-collecting
optimizer on the truth). This is the learning curve (CSV rows, and a figure).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavai.errors import ParameterError
from uavai.experiments.deadline import UPPER, fly_deadline
from uavai.learning.self_supervised import learn_from_flight
from uavai.mission.belief import data_before_s
from uavai.network.maps import MapSpec
from uavai.network.scenario import Scenario, draw_scenario
from uavai.params import ScenarioParams, check_int, check_range

Row = dict[str, Any]
#: Campaign methods: the learned planners that fly (``optimizer`` is the optimizer on the model's
#: expectations, re-solved at every hotspot).
METHODS = ("ain", "ain-paper", "ql", "optimizer")
CURVE_COLUMNS = ("missions", "eval_ratio_pct", "eval_met", "eval_instances", "letters_seen")
FLIGHT_COLUMNS = ("mission", "seed", "deadline_s", "data_mbit", "oracle_mbit", "ratio_pct", "served",
                  "deadline_met")


@dataclass(frozen=True)
class CampaignConfig:
    """K missions of N hotspots on the map ``which`` (``train`` or ``test``), deadline factor f."""

    missions: int = 50
    hotspots: int = 20
    which: str = "train"
    factor: float = 0.6
    method: str = "ain"
    learn: bool = True
    seed: int = 0
    checkpoints: tuple[int, ...] = (0, 10, 25, 50)
    eval_instances: int = 10
    scenario: ScenarioParams = field(default_factory=ScenarioParams)

    def __post_init__(self) -> None:
        own = "CampaignConfig"
        check_int(f"{own}.missions:", self.missions, 0, hi=100_000)
        check_int(f"{own}.hotspots:", self.hotspots, 1)
        if self.which not in ("train", "test"):
            raise ParameterError(f"{own}.which: expected train or test, got {self.which!r}")
        size = MapSpec(self.which).default_size(self.scenario) or 0
        if self.hotspots > size:
            raise ParameterError(f"{own}.hotspots: expected 1..{size} on the {self.which} map, "
                                 f"got {self.hotspots}")
        check_range(own, "factor", self.factor, 0.0, 1.0, lo_open=True)
        if self.method not in METHODS:
            raise ParameterError(f"{own}.method: expected one of {', '.join(METHODS)}, got {self.method!r}")
        check_int(f"{own}.seed:", self.seed)
        check_int(f"{own}.eval_instances:", self.eval_instances, 0, hi=10_000)
        marks = sorted({int(c) for c in self.checkpoints if 0 <= int(c) <= self.missions})
        object.__setattr__(self, "checkpoints", tuple(marks))


def campaign_instance(config: CampaignConfig, stream: int, k: int) -> tuple[Scenario, int]:
    """(scenario, planner seed) of mission ``k`` of seed stream ``stream`` (0: flown, 1: evaluation)."""
    seq = np.random.SeedSequence(config.seed, spawn_key=(stream, k))
    scen_seed, plan_seed = (int(s.generate_state(1, np.uint64)[0] >> np.uint64(1)) for s in seq.spawn(2))
    hmap = MapSpec(config.which).build(config.scenario)
    rng = np.random.default_rng(scen_seed)
    active = np.sort(rng.choice(hmap.n_hotspots, size=config.hotspots, replace=False))
    return draw_scenario(hmap, active, rng, config.scenario, seed=scen_seed), plan_seed


def _deadline(scenario: Scenario, factor: float, seed: int) -> float:
    from uavai.routing import Problem, solve

    return factor * solve(Problem.from_scenario(scenario), "default", seed=seed).metrics.completion_time_s


def _method(config: CampaignConfig) -> str:
    return "optimizer-prior" if config.method == "optimizer" else config.method


def fly_one(config: CampaignConfig, bundle: Any, scenario: Scenario, seed: int) -> tuple[Any, float, float]:
    """(mission result, data before T, the oracle's data before T) of one mission with ``bundle``."""
    deadline, oracle = _deadline_and_oracle(scenario, config.factor, seed)
    res = fly_deadline(_method(config), scenario, deadline, {"trained": bundle}, seed)
    return res, data_before_s(res, deadline), oracle


def _deadline_and_oracle(scenario: Scenario, factor: float, seed: int) -> tuple[float, float]:
    """The mission's deadline and the oracle's data before it (neither depends on the model)."""
    deadline = _deadline(scenario, factor, seed)
    return deadline, data_before_s(fly_deadline(UPPER, scenario, deadline, {}, seed), deadline)


@functools.lru_cache(maxsize=8)
def _evaluation_cases(config: CampaignConfig) -> tuple[tuple[Scenario, int, float, float], ...]:
    """(scenario, planner seed, deadline, the oracle's data) of each evaluation instance, made once per
    configuration (its method and flights normalised out): every checkpoint and every model is scored on
    the same missions against the same oracle."""
    cases = []
    for k in range(config.eval_instances):
        scenario, seed = campaign_instance(config, 1, k)
        cases.append((scenario, seed, *_deadline_and_oracle(scenario, config.factor, seed)))
    return tuple(cases)


def evaluate(config: CampaignConfig, bundle: Any) -> tuple[float, int]:
    """Mean data share (% of the oracle's) and deadlines met over the evaluation instances."""
    key = dataclasses.replace(config, method=METHODS[0], missions=0, learn=True, checkpoints=())
    ratios, met = [], 0
    for scenario, seed, deadline, oracle in _evaluation_cases(key):
        res = fly_deadline(_method(config), scenario, deadline, {"trained": bundle}, seed)
        ratios.append(100 * data_before_s(res, deadline) / oracle if oracle > 0 else math.nan)
        met += int(bool(res.deadline_met))
    return (float(np.nanmean(ratios)) if ratios else math.nan), met


def run_campaign(config: CampaignConfig, bundle: Any, *,
                 on_flight: Callable[[Row], None] | None = None) -> tuple[list[Row], list[Row], Any]:
    """(flight rows, learning-curve rows, the final model bundle) of the campaign (module docstring)."""
    flights: list[Row] = []
    curve: list[Row] = []

    def checkpoint(k: int) -> None:
        ratio, met = evaluate(config, bundle)
        seen = int((np.asarray(bundle.world.letter_n[1:]) > 0).sum())
        curve.append({"missions": k, "eval_ratio_pct": ratio, "eval_met": met,
                      "eval_instances": config.eval_instances, "letters_seen": seen})

    if 0 in config.checkpoints and config.eval_instances:
        checkpoint(0)
    for k in range(1, config.missions + 1):
        scenario, seed = campaign_instance(config, 0, k)
        res, data, oracle = fly_one(config, bundle, scenario, seed)
        row = {"mission": k, "seed": seed, "deadline_s": float(res.params.deadline_s or math.nan),
               "data_mbit": data, "oracle_mbit": oracle,
               "ratio_pct": 100 * data / oracle if oracle > 0 else math.nan, "served": len(res.served),
               "deadline_met": int(bool(res.deadline_met))}
        flights.append(row)
        if on_flight is not None:
            on_flight(row)
        if config.learn:
            bundle = learn_from_flight(bundle, scenario, res)
        if k in config.checkpoints and config.eval_instances:
            checkpoint(k)
    return flights, curve, bundle


def save_curve_figure(curve: Sequence[Row], flights: Sequence[Row], path: Any, *,
                      references: dict[str, float] | None = None) -> None:
    """The learning curve: evaluation share against missions flown, flights' own shares behind it,
    horizontal ``references`` (label -> share) for comparison."""
    from matplotlib.figure import Figure

    from uavai.fileio import write_with

    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.subplots()
    if flights:
        ax.plot([r["mission"] for r in flights], [r["ratio_pct"] for r in flights], ".", color="0.7",
                label="each flown mission")
    if curve:
        ax.plot([r["missions"] for r in curve], [r["eval_ratio_pct"] for r in curve], "o-", color="C0",
                label="evaluation instances (fixed)")
    for k, (name, value) in enumerate((references or {}).items()):
        ax.axhline(value, color=f"C{k + 1}", ls="--", lw=1, label=name)
    ax.set_xlabel("missions flown, learning after each")
    ax.set_ylabel("data before T, % of the oracle's")
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", ncol=2, fontsize=7, frameon=False)
    write_with(path, lambda fh: fig.savefig(fh, format="png", dpi=110))


def with_sigma(config: CampaignConfig, sigma: float) -> CampaignConfig:
    return dataclasses.replace(config, scenario=dataclasses.replace(config.scenario, demand_sigma=sigma))


__all__ = ["CURVE_COLUMNS", "FLIGHT_COLUMNS", "METHODS", "CampaignConfig", "campaign_instance", "evaluate",
           "fly_one", "run_campaign", "save_curve_figure", "with_sigma"]
