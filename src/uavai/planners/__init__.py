"""Planners: everything that turns a scenario into a route, behind one small protocol.

Planners are made by name with :func:`make_planner`; each entry of :data:`PLANNERS` is imported only
when asked for, so ``uavai`` starts fast and optional parts stay optional.
"""

from __future__ import annotations

import importlib
from typing import Any

from uavai.planners.base import Planner, PlannerError

#: name -> "module:factory". A factory is called as ``factory(model, seed=seed, **options)``.
PLANNERS: dict[str, str] = {
    "optimizer": "uavai.planners.optimizer:make_optimizer_planner",
    "ain": "uavai.planners.ain:factory",
    "ain-paper": "uavai.planners.ain_paper:factory",
    "ql": "uavai.planners.ql:factory",
}


def planner_names() -> list[str]:
    return list(PLANNERS)


def make_planner(name: str, model: Any = None, *, seed: int = 0, **options: Any) -> Planner:
    """The planner called ``name`` (see :data:`PLANNERS`), built on ``model`` where it needs one."""
    target = PLANNERS.get(name)
    if target is None:
        raise PlannerError(f"unknown method {name!r}; expected one of {', '.join(PLANNERS)}")
    module, attr = target.split(":")
    factory = getattr(importlib.import_module(module), attr)
    return factory(model, seed=seed, **options)


__all__ = ["PLANNERS", "Planner", "PlannerError", "make_planner", "planner_names"]
