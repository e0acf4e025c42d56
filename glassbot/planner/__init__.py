"""Path planning on the mapped grid: cell costs around the robot's footprint and a least-cost search
(the default), or the paper's inflation and wavefront of Algorithm 3; then descent and pruning.

``plan(classes, start, goal)`` does the whole replan; the steps are public for tests, tools and the
daemon's cheap checks. See docs/planner.md for the modes, the policies and the paper ↔ code mapping.
"""

from glassbot.planner.costs import BLOCKED, LETHAL, inflation_costs, lethal_radius_m
from glassbot.planner.descend import descend
from glassbot.planner.dijkstra import least_costs
from glassbot.planner.errors import GoalBlocked, OutsideGrid, PlanError, StartBlocked, Unreachable
from glassbot.planner.inflate import disk_offsets, inflate, inflation_radius_cells, inflation_radius_m
from glassbot.planner.plan import Plan, Point, approach_point, plan
from glassbot.planner.policy import blocked_cells, blocking_table
from glassbot.planner.prune import line_clear, prune
from glassbot.planner.wavefront import wavefront

__all__ = [
    "BLOCKED",
    "LETHAL",
    "GoalBlocked",
    "OutsideGrid",
    "Plan",
    "PlanError",
    "Point",
    "StartBlocked",
    "Unreachable",
    "approach_point",
    "blocked_cells",
    "blocking_table",
    "descend",
    "disk_offsets",
    "inflate",
    "inflation_costs",
    "inflation_radius_cells",
    "inflation_radius_m",
    "least_costs",
    "lethal_radius_m",
    "line_clear",
    "plan",
    "prune",
    "wavefront",
]
