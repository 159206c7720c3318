"""uavai: self-supervised UAV path planning in UAV-aided wireless networks by active inference.

The package follows the pipeline, one subpackage a stage, imports pointing down only:
``network`` (scenario, channel, events) -> ``routing`` (TSPWP, solvers) -> ``learning``
(demonstrations, world model, Q-learning) -> ``planners`` -> ``mission`` -> ``experiments``
(runner, reproduce, report, figures), with ``cli`` at the edge.

The main API is importable from here (loaded on first use, so ``import uavai`` stays fast)::

    import uavai
    scenario = uavai.random_scenario(20, seed=1)
    best = uavai.solve(uavai.Problem.from_scenario(scenario))
"""

from __future__ import annotations

from uavai._lazy import lazy_names

__version__ = "0.1.0"

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "Scenario": "uavai.network.scenario",
    "random_scenario": "uavai.network.scenario",
    "load_scenario": "uavai.network.scenario_io",
    "save_scenario": "uavai.network.scenario_io",
    "Problem": "uavai.routing.problem",
    "validate_route": "uavai.routing.problem",
    "route_metrics": "uavai.routing.problem",
    "solve": "uavai.routing.solvers.registry",
    "train_model": "uavai.learning.training",
    "load_model": "uavai.learning.model_io",
    "save_model": "uavai.learning.model_io",
    "make_planner": "uavai.planners",
    "planner_names": "uavai.planners",
    "MissionParams": "uavai.mission.simulator",
    "simulate_mission": "uavai.mission.simulator",
    "ReproduceConfig": "uavai.experiments.reproduce",
    "reproduce": "uavai.experiments.reproduce",
}

__all__ = ["__version__", *_EXPORTS]


__getattr__, __dir__ = lazy_names(__name__, _EXPORTS, globals(), __all__)
