"""A planning problem from a scenario: its chain, limits, goal, map and obstacles.

The one translation of a scenario's tables into a :class:`Problem`; the runner
(``planned_run``) calls it at the start and at every replan. It reads the
scenario and the models, never the runner or a backend.
"""

from __future__ import annotations

import math

import numpy as np

from marv_mujoco import goal_element
from marv_mujoco.controllers import chain, footprints
from marv_mujoco.models import robots

from .problem import ChainStart, Goal, Limits, Problem


def chain_start(marv) -> ChainStart:
    """The chain where a plan begins, from a ``state.MarvState`` (measured or true)."""
    return ChainStart(float(marv.x0), float(marv.y0), tuple(float(p) for p in marv.psi))


def limits(sc) -> Limits:
    """What the chain may do: the path speed, the Pioneer's limits, the planned hitch limit.

    Args:
        sc: the scenario (``[control] path_speed``, ``[limits]``, ``run.jackknife_limit``,
            ``[planner] gamma_margin``).
    """
    lim = sc.limits
    track = lim.tractor_track if lim.tractor_track is not None else robots.pioneer().track
    return Limits(speed=abs(sc.controller.path_speed), wheel_speed=lim.tractor_wheel_speed,
                  track=track, turn_rate=lim.tractor_rotation_speed,
                  gamma=sc.run.jackknife_limit - sc.planner.gamma_margin)


def auto_bounds(start: ChainStart, goal: Goal, obstacles, geometry,
                margin: float) -> tuple[float, float, float, float]:
    """The box around the start's chain, the goal and the obstacles, grown by `margin`, m.

    A tractor goal's box holds both its PoI target and the tractor's goal.

    Args:
        start: the chain's start.
        goal: the goal.
        obstacles: the obstacles (each by its footprint's bounding circle).
        geometry: the chain's lengths.
        margin: m beyond what the box encloses.
    """
    psi = np.asarray(start.psi, float)
    axles = chain.axle_positions(start.x, start.y, psi, geometry)
    poi = chain.poi_of(start.x, start.y, psi, geometry)
    pts = [*axles, poi, (goal.x, goal.y)]
    if goal.element == goal_element.TRACTOR:  # its target is the PoI: the tractor lies beyond
        ax, _psi = chain.place_by_poi((goal.x, goal.y), goal.heading,
                                      np.zeros(geometry.n_trailers), geometry)
        pts.append((float(ax[0]), float(ax[1])))
    lo, hi = np.min(pts, axis=0), np.max(pts, axis=0)
    for o in obstacles:
        r = footprints.bounding_radius(o)
        lo = np.minimum(lo, (o.x - r, o.y - r))
        hi = np.maximum(hi, (o.x + r, o.y + r))
    return (float(lo[0] - margin), float(hi[0] + margin), float(lo[1] - margin),
            float(hi[1] + margin))


def problem_from_scenario(sc, obstacles, start: ChainStart) -> Problem:
    """The planning problem of a planned scenario from a start.

    Args:
        sc: a scenario with ``[path] kind = "planned"``.
        obstacles: what the plan must clear: the scenario's (as believed) in oracle
            mode; with perceived obstacles the ``known`` ones and the map's confirmed ones.
        start: where the plan begins (``ChainStart.from_pose`` at the start, or
            :func:`chain_start` of the measured state at a replan).

    Returns:
        The problem; its bounds are ``[planner] bounds`` or :func:`auto_bounds`.
    """
    spec, run, geom = sc.planner, sc.run, sc.controller.geometry
    goal = Goal.of_element(run.goal_element, float(run.goal[0]), float(run.goal[1]),
                           math.remainder(float(run.goal_heading), 2 * math.pi), spec.parked,
                           geom)
    obstacles = tuple(obstacles)
    bounds = tuple(float(b) for b in spec.bounds) if spec.bounds else \
        auto_bounds(start, goal, obstacles, geom, spec.margin)
    return Problem(start=start, goal=goal, obstacles=obstacles, geometry=geom,
                   hull=chain.Hull(robots.chain_hull(geom.n_trailers)), limits=limits(sc),
                   bounds=bounds)
