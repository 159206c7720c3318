"""Planners: everything that turns a scenario into a route, behind one small protocol."""

from uavai.planners.base import Planner, PlannerError

__all__ = ["Planner", "PlannerError"]
