"""A planned path (``[path] kind = "planned"``) and its ``[planner]`` table, checked.

Each check raises the scenario's one-line ``ScenarioError`` naming the key, the
value and what is allowed. ``check_keys`` runs on the tables before the
scenario is built (what a planned path needs, and what only it may have);
``check_ends`` on the resolved scenario (its start and goal against the
obstacles and the map's bounds).
"""

from __future__ import annotations

import numpy as np

from marv_mujoco.controllers import chain, footprints
from marv_mujoco.goal_element import NAMES, POI, poi_goal
from marv_mujoco.models import robots

from .coerce import _err
from .planner_table import PlannerSpec
from .rules import _PLANNED_TABLE
from .start import initial_conditions
from .tables import PLANNED, InitialSpec, PathSpec, RunSpec, Scenario

_NEEDS = f'path.kind = "{PLANNED}"'


def check_keys(src: str, path: PathSpec, run: RunSpec, init: InitialSpec,
               spec: PlannerSpec, table: dict | None) -> None:
    """The keys a planned path needs, the ones only it may have, and [planner]'s ranges.

    Args:
        src: the scenario's name, for messages.
        path: [path].
        run: [run].
        init: [initial].
        spec: [planner] as built (its defaults without the table).
        table: the document's [planner] table, or None.
    """
    if not path.planned:
        _check_unplanned(src, init, table)
        return
    _check_goal_given(src, run)
    _check_pose(src, init)
    _check_spec(src, spec)


def _check_unplanned(src: str, init: InitialSpec, table: dict | None) -> None:
    """A path that is not planned takes neither [planner] nor an absolute start."""
    if table is not None:
        raise _err(src, _PLANNED_TABLE, table, f"only with {_NEEDS}: no other path is planned")
    if init.pose:
        raise _err(src, "initial.pose", list(init.pose),
                   f"only with {_NEEDS}: another path places the start with initial.path_s, "
                   "lateral_offset and heading_offset")


def _check_goal_given(src: str, run: RunSpec) -> None:
    """A planned path goes to ``run.goal``, facing ``run.goal_heading``."""
    what = NAMES[run.goal_element]
    if not run.goal:
        raise _err(src, "run.goal", None, f"{_NEEDS} needs run.goal = [x, y] (m): where the "
                   f"{what} must arrive")
    if run.goal_heading is None:
        heading = "the last trailer's" if run.goal_element == POI else "the tractor's"
        raise _err(src, "run.goal_heading", None, f"{_NEEDS} needs run.goal_heading (or "
                   f"goal_heading_deg): {heading} heading at the goal")


def _check_pose(src: str, init: InitialSpec) -> None:
    """A planned path starts from ``initial.pose``, and only from it."""
    if len(init.pose) != 3:
        raise _err(src, "initial.pose", list(init.pose) or None,
                   f"{_NEEDS} needs pose = [x, y, heading] (m, m, rad; or pose_deg = "
                   "[x, y, heading_deg]) of the tractor's axle midpoint")
    for key in ("path_s", "lateral_offset", "heading_offset"):
        if getattr(init, key) != 0.0:
            raise _err(src, f"initial.{key}", getattr(init, key),
                       f"must be 0 with {_NEEDS}: initial.pose places the start")


def _check_spec(src: str, spec: PlannerSpec) -> None:
    """Ranges of [planner] that one field's sign cannot say."""
    if spec.turn_fraction > 1.0:
        raise _err(src, "planner.turn_fraction", spec.turn_fraction,
                   "must be within 0..1 (a fraction of the sharpest steady turn)")
    b = spec.bounds
    if b and (len(b) != 4 or not (b[0] < b[1] and b[2] < b[3])):
        raise _err(src, "planner.bounds", list(b),
                   "expected [x_min, x_max, y_min, y_max] (m) with x_min < x_max and "
                   "y_min < y_max, or [] for the box around the start, goal and obstacles")


def check_ends(sc: Scenario) -> None:
    """A planned scenario's goal and start against its obstacles and bounds.

    The start's collision with an obstacle is the loader's common check
    (``checks.start_clear``); here the goal's, and both ends against the bounds.
    """
    if not sc.path.planned:
        return
    _check_goal_clear(sc)
    _check_in_bounds(sc)


def goal_points(sc: Scenario) -> list[tuple[str, str, float, float]]:
    """(what, at, x, y) of each point of the goal the plan must reach, m, world.

    The goal's element; for a tractor goal also the PoI of its straight chain,
    the planner's target (``goal_element.poi_goal``). ``at`` begins an error
    message about the point: empty for the goal itself, which the key names.
    """
    run = sc.run
    gx, gy = (float(v) for v in run.goal)
    points = [(f"the {NAMES[run.goal_element]}'s goal", "", gx, gy)]
    if run.goal_element != POI:
        px, py = poi_goal(run.goal_element, gx, gy, run.goal_heading, sc.controller.geometry)
        what = "the PoI of its straight chain there"
        points.append((what, f"{what}, ({px:.3f}, {py:.3f}) m, ", px, py))
    return points


def _check_goal_clear(sc: Scenario) -> None:
    """Each goal point must lie outside every obstacle by the planner's clearance."""
    clearance = sc.planner.clearance
    for what, at, gx, gy in goal_points(sc):
        for i, o in enumerate(sc.obstacles):
            gap = float(footprints.point_gap(o, gx, gy))
            if gap < clearance:
                where = "inside" if gap < 0 else f"{gap:.3f} m from"
                raise _err(sc.source, "run.goal", list(sc.run.goal),
                           f"{at}lies {where} obstacles[{i}] (at ({o.x:g}, {o.y:g})); "
                           f"{what} must be at least planner.clearance = {clearance:g} m "
                           "clear of every obstacle")


def _check_in_bounds(sc: Scenario) -> None:
    """Each goal point and every corner of the start's hull lie inside ``planner.bounds``."""
    b = sc.planner.bounds
    if not b:
        return  # the automatic box encloses both
    for _what, at, gx, gy in goal_points(sc):
        if not (b[0] <= gx <= b[1] and b[2] <= gy <= b[3]):
            raise _err(sc.source, "run.goal", list(sc.run.goal),
                       f"{at}lies outside planner.bounds = {list(b)} ([x_min, x_max, y_min, "
                       "y_max], m)")
    tractor, gamma, _uav, _yaw = initial_conditions(sc)
    corners = start_corners(tractor, gamma, sc.controller.geometry)
    out = (corners[:, 0] < b[0]) | (corners[:, 0] > b[1]) | (corners[:, 1] < b[2]) \
        | (corners[:, 1] > b[3])
    if out.any():
        x, y = corners[int(np.argmax(out))]
        raise _err(sc.source, "initial.pose", [round(v, 9) for v in sc.initial.pose],
                   f"puts the chain's collision hull outside planner.bounds = {list(b)} (a "
                   f"corner at ({x:.3f}, {y:.3f}) m); every hull corner must lie inside")


def start_corners(tractor, gamma, geometry) -> np.ndarray:
    """(4 P, 2) corners of the collision hull's rectangles at a start, m, world.

    Args:
        tractor: (x, y, psi_0) of the tractor's axle midpoint, m, rad.
        gamma: (N,) hitch angles, rad.
        geometry: the chain's lengths.
    """
    psi = chain.headings(float(tractor[2]), np.asarray(gamma, float))
    axles = chain.axle_positions(float(tractor[0]), float(tractor[1]), psi, geometry)
    hull = chain.Hull(robots.chain_hull(geometry.n_trailers))
    return footprints.rect_corners(axles[hull.element], psi[hull.element],
                                   hull.rect).reshape(-1, 2)

