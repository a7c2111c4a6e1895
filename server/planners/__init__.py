"""Planners: the interface (``base``), discovery through the ``sidewalk.planners`` entry-point
group (``registry``) and the built-in planners (``straight_line``; the geometric planners of
the paper follow)."""

from server.planners.base import Planner, PlanResult
from server.planners.registry import available_planners, make_planner

__all__ = ["PlanResult", "Planner", "available_planners", "make_planner"]
