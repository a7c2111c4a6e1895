"""Planners: the interface (``base``: ``plan(scenario) -> PlanResult`` with a status ok /
partial / failed and typed ``PlanLayers``), discovery through the ``sidewalk.planners``
entry-point group (``registry``) and the geometric planners. The learned planners (bc,
hybrid) implement the same interface in ``server.learn``, a layer above, and are found
through their entry points like any plugin."""

from server.planners.base import Planner, PlanResult
from server.planners.registry import available_planners, make_planner

__all__ = ["PlanResult", "Planner", "available_planners", "make_planner"]
