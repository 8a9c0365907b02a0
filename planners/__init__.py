"""Cupp-E planning library: pure, typed algorithms from a building map to a coverage plan.

Stages, in the order the data flows: :mod:`planners.maps` -> :mod:`planners.cspace` ->
:mod:`planners.cells` -> :mod:`planners.roadmap` -> :mod:`planners.coverage` ->
:mod:`planners.scanner`; :mod:`planners.pipeline` runs them all. No zenoh, no MCAP, no printing.
"""

from planners.errors import PlannerError
from planners.maps import GridMap, load_map
from planners.pipeline import Plan, PlanOptions, plan

__all__ = ["GridMap", "Plan", "PlanOptions", "PlannerError", "load_map", "plan"]
