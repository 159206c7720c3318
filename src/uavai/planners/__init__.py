"""Planners: everything that turns a scenario into a route, behind one small protocol.

Planners are made by method with :func:`make_planner`: a built-in name (:data:`PLANNERS`), a name
registered by an installed package in the entry-point group ``uavai.planners``, or
``package.module:factory`` (docs/plugins.md). Each is imported only when asked for, so ``uavai``
starts fast and optional parts stay optional (:mod:`uavai.planners.registry`).
"""

from __future__ import annotations

from uavai.planners.base import Planner, PlannerError
from uavai.planners.registry import (
    ENTRY_POINT_GROUP,
    KINDS,
    PLANNERS,
    PlannerInfo,
    list_planners,
    load_factory,
    make_planner,
    planner_factory,
    planner_info,
    planner_names,
)

__all__ = ["ENTRY_POINT_GROUP", "KINDS", "PLANNERS", "Planner", "PlannerError", "PlannerInfo",
           "list_planners", "load_factory", "make_planner", "planner_factory", "planner_info",
           "planner_names"]
