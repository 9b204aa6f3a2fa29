"""The ``[planner]`` table of a scenario: how a planned path (``[path] kind = "planned"``) is made.

The table's definition, beside the scenario's others: the planner in
``planning/`` reads it from here, and the scenario needs nothing of the planner's.
The attributes' docstrings are the key table of docs/planning.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DEG = math.pi / 180.0


@dataclass(frozen=True)
class PlannerSpec:
    """Search, limits and replanning of the chain's planner.

    Attributes:
        clearance: m, the least gap the plan keeps between every element's hull
            rectangle and every obstacle (and the map's bounds).
        resolution: m, the reference point's travel per motion primitive, and the
            side of the search's position cells (half of it).
        heading_bins: cells per turn of the last trailer's and the tractor's headings.
        budget: s of wall-clock time one planning call may take (> 0).
        max_expansions: nodes one planning call may expand (0: no cap). A cap
            ends a search the same way on every machine, which a wall-clock
            budget does not; set it below what the budget allows.
        gamma_margin: rad, how far below the jackknife limit (``run.jackknife_limit``)
            every planned |gamma_i| stays.
        turn_fraction: the sharpest primitive turns at this fraction of the largest
            steady curvature whose hitch angles stay under the planned limit, so
            that the transients of a turn's start fit under it too; 0..1.
        parked: the goal wants every hitch straight (|gamma_i| <= goal_gamma) at arrival.
        goal_gamma: rad, the straightness a parked arrival needs.
        settle_length: m per trailer (one for a tractor alone) of the straight the
            PoI drives into the goal, so that the hitches settle (a parked
            arrival needs it): backing straight from 30 deg on every hitch
            leaves under 3 deg after about 1, 2, 2.6 and 3.2 m for N = 1..4.
        bounds: m, (x_min, x_max, y_min, y_max) of the map: every hull corner stays
            inside by the clearance. Empty: the box around the start, the goal and
            the obstacles, grown by `margin`.
        margin: m, how far the automatic bounds reach beyond what they enclose.
        cusp_cost: m of travel one change of direction costs the search.
        reverse_cost: the cost of a metre reversed, in metres driven forward.
        replan: replan during the run (on a new obstacle across the plan, a
            tracking error, a hitch angle or a stall); off: plan once.
        replan_path_error: m, the executed PoI's (or, forward, axle's) distance
            from the plan that triggers a replan.
        replan_gamma_error: rad, the executed hitch angles' largest difference
            from the planned ones that triggers a replan.
        max_replans: replans a run may make before it ends ``no_plan``.
    """

    clearance: float = 0.10
    resolution: float = 0.25
    heading_bins: int = 72
    budget: float = 5.0
    max_expansions: int = 0
    gamma_margin: float = 50.0 * DEG
    turn_fraction: float = 0.7
    parked: bool = True
    goal_gamma: float = 3.0 * DEG
    settle_length: float = 0.9
    bounds: tuple[float, ...] = ()
    margin: float = 3.0
    cusp_cost: float = 1.0
    reverse_cost: float = 1.0
    replan: bool = True
    replan_path_error: float = 0.30
    replan_gamma_error: float = 20.0 * DEG
    max_replans: int = 10
