"""Checks of a resolved scenario that no single field's type, sign or range can say.

Each check returns a :data:`Problem`, ``(key, value, allowed)``, or None;
``scenario.parse`` turns the first problem into its one-line ``ScenarioError``.
The checks see the scenario's parts, never the TOML, so this module does not
import ``scenario`` (which imports it).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from marv_mujoco import terrain
from marv_mujoco.controllers import chain, footprints, maneuver
from marv_mujoco.goal_element import POI
from marv_mujoco.models import robots

Problem = tuple[str, Any, str]
DEG = math.pi / 180.0
# A wrapped hitch angle's magnitude never exceeds 180 deg: a limit or a hold
# above it could never be reached.
MAX_HITCH = math.pi


def _deg(rad: float) -> str:
    return f"{math.degrees(rad):.6g} deg"


def _in_deg(rad: float) -> float:
    """An angle in degrees, as a scenario wrote it (rounded off the conversion's last bits)."""
    return round(math.degrees(rad), 9)


def hitch_angles(run, avoidance) -> Problem | None:
    """Hitch-angle limits against what a hitch can take and against each other.

    run.jackknife_limit and avoidance.hitch_hold within 180 deg, hitch_band
    within the hold, steady_gamma_limit below 90 deg (``chain.
    curvature_for_gamma_limit``).

    Args:
        run: the ``RunSpec``.
        avoidance: the ``params.AvoidanceDesign``.
    """
    if run.jackknife_limit > MAX_HITCH:
        return ("run.jackknife_limit_deg", _in_deg(run.jackknife_limit),
                "must be within 0..180 deg: |gamma| (wrapped) never exceeds 180 deg, so a "
                "larger limit could never be reached")
    if avoidance.steady_gamma_limit >= MAX_HITCH / 2:
        return ("avoidance.steady_gamma_limit_deg", _in_deg(avoidance.steady_gamma_limit),
                "must be within 0..90 deg (exclusive): a steady turn's hitch angles stay below "
                "90 deg at every curvature, so a larger limit caps nothing")
    if avoidance.hitch_hold >= MAX_HITCH:
        return ("avoidance.hitch_hold_deg", _in_deg(avoidance.hitch_hold),
                "must be within 0..180 deg (exclusive): the hold is a hitch angle's magnitude")
    if avoidance.hitch_band > avoidance.hitch_hold:
        return ("avoidance.hitch_band_deg", _in_deg(avoidance.hitch_band),
                f"must be within 0..avoidance.hitch_hold ({_deg(avoidance.hitch_hold)}): the "
                "hitch terms fade in over this margin below the hold, from |gamma| = "
                "hitch_hold - hitch_band >= 0")
    if avoidance.elements == "all" and avoidance.hitch_hold >= run.jackknife_limit:
        return ("avoidance.hitch_hold_deg", _in_deg(avoidance.hitch_hold),
                f"must be below run.jackknife_limit ({_deg(run.jackknife_limit)}) with "
                'avoidance.elements = "all": the run stops at the limit before the hold acts')
    return None


def tip_angle(run) -> Problem | None:
    """run.tip_angle below 90 deg: the z-y-x pitch never exceeds it, so no body could pass it.

    Args:
        run: the ``RunSpec``.
    """
    if run.tip_angle >= MAX_HITCH / 2:
        return ("run.tip_angle_deg", _in_deg(run.tip_angle),
                "must be within 0..90 deg (exclusive): a body's pitch (z-y-x Euler angle) "
                "never exceeds 90 deg, so a larger limit could not judge it")
    return None


def goal(run, path_spec, path) -> Problem | None:
    """A goal needs a path with an end; a goal heading and a goal element need a goal.

    The run judges its goal where the reference element reaches the end of the
    path (``judge``); a closed path or an endless line has no end, so a goal
    there could never be reached.

    Args:
        run: the ``RunSpec``.
        path_spec: the ``PathSpec`` (for its kind in the message).
        path: the built path (``controllers.paths`` or a manoeuvre).
    """
    if run.goal_heading_tolerance > MAX_HITCH:
        return ("run.goal_heading_tolerance_deg", _in_deg(run.goal_heading_tolerance),
                "must be within 0..180 deg: a wrapped heading error never exceeds 180 deg")
    if run.goal and maneuver.end_progress(path, 1.0) is None:
        why = "closed" if path.closed else "an endless line"
        return ("run.goal", list(run.goal),
                f"needs a path with an end, and path.kind = {path_spec.kind!r} is {why}: the "
                "goal is judged where the PoI reaches the path's end; remove run.goal, or use "
                'an open polyline or path.kind = "segments" ending at the goal')
    if run.goal_heading is not None and not run.goal:
        return ("run.goal_heading", run.goal_heading,
                "needs run.goal = [x, y]: it is the goal element's heading at the goal")
    if run.goal_element != POI and not run.goal:
        return ("run.goal_element", run.goal_element,
                "needs run.goal = [x, y]: it names which point of the chain the goal is of")
    return None


def cusp_switch(cusp, path) -> Problem | None:
    """The switch distance must be shorter than every leg that ends at a cusp.

    A leg is left when its element comes within ``switch_distance`` of its end
    (``maneuver.drive``): on a shorter leg that is at once, before it is driven.

    Args:
        cusp: the ``params.CuspDesign``.
        path: the built path (only a manoeuvre has cusps).
    """
    legs = getattr(path, "legs", ())[:-1]
    if not legs:
        return None
    i, shortest = min(enumerate(leg.length for leg in legs), key=lambda e: e[1])
    if cusp.switch_distance < shortest:
        return None
    return ("cusp.switch_distance", cusp.switch_distance,
            f"must be shorter than every leg that ends at a cusp (leg {i}, the shortest, is "
            f"{shortest:.3g} m): a leg is left when its element comes this close to its end")


def boxes_perceivable(obstacles, perceived: bool) -> Problem | None:
    """Refuse a box the controller would never get (perception maps cylinders only).

    Args:
        obstacles: the ``Obstacle`` s.
        perceived: whether the controller avoids only what perception confirms.
    """
    for i, o in enumerate(obstacles):
        if perceived and o.is_box and not o.known:
            return (f"obstacles[{i}].known", o.known, 'perception.obstacles = "perceived" '
                    "detects cylinders only, so a box must be on the prior map: set known = "
                    "true (docs/perception.md)")
    return None


def _uav_gap(o, uav_pos, uav_yaw: float, fp) -> float:
    """Signed distance of the UAV's footprint to an obstacle's footprint, m."""
    if o.is_box:
        corners = footprints.rect_corners(np.asarray([uav_pos[:2]], float), np.array([uav_yaw]),
                                          np.array([fp]))[0]
        return float(footprints.polygon_gap(corners, footprints.box_corners(o)))
    return float(chain.footprint_distances([uav_pos[:2]], [uav_yaw], [fp], (o.x, o.y))[0]) \
        - o.radius


def _where(o) -> dict:
    """The obstacle's placement, for a message."""
    if o.is_box:
        return {"x": o.x, "y": o.y, "size": list(o.size), "yaw_deg": _in_deg(o.yaw),
                "height": o.height}
    return {"x": o.x, "y": o.y, "radius": o.radius, "height": o.height}


def start_clear(obstacles, tractor, gamma, uav_pos, uav_yaw: float,
                geometry, surface: terrain.Surface | None = None) -> Problem | None:
    """No obstacle may touch a vehicle's collision hull at the start.

    The test is the kinematic backend's contact test (``KinematicBackend.
    obstacle_contacts``) on the same hull (``models.robots.chain_hull``: chassis,
    boxes and the tyres' bounding squares; the UAV's footprint below an
    obstacle's top), so the judge can never find a contact at t = 0 that the
    loader let through. MuJoCo's collision geoms lie inside that hull. A box's
    footprint is tested as a rectangle against the hull's rectangles.

    Args:
        obstacles: the ``Obstacle`` s.
        tractor: (x, y, psi_0) of the tractor's axle midpoint, m, rad.
        gamma: (N,) initial hitch angles, rad.
        uav_pos: (3,) the UAV's start, m, world.
        uav_yaw: rad.
        geometry: the chain's lengths.
        surface: the ``terrain.Surface`` the obstacles stand on (None: the flat floor).
    """
    psi = chain.headings(tractor[2], gamma)
    axles = chain.axle_positions(tractor[0], tractor[1], psi, geometry)
    hull = chain.Hull(robots.chain_hull(geometry.n_trailers))
    uav = robots.bebop()
    fp = (uav.footprint.rear, uav.footprint.front, uav.footprint.half_width)
    names = ["the tractor", *(f"trailer {i}" for i in range(1, geometry.n_trailers + 1))]
    for i, o in enumerate(obstacles):
        d = footprints.hull_gaps(hull, axles, psi, o)
        if float(d.min()) < 0.0:
            return (f"obstacles[{i}]", _where(o),
                    "overlaps the initial MARV pose: it touches "
                    f"{names[int(hull.element[int(np.argmin(d))])]}, whose collision hull "
                    "(models.robots.chain_hull, tyres included) reaches "
                    f"{-float(d.min()):.3f} m into it; move it at least that far away "
                    "or make it smaller")
        bottom = uav_pos[2] - uav.hull_half_height
        # An obstacle stands on the ground under its centre (the backends' top).
        top = terrain.obstacle_top(surface, o.x, o.y, o.height)
        if bottom < top:
            gap = _uav_gap(o, uav_pos, uav_yaw, fp)
            if gap < 0.0:
                return (f"obstacles[{i}]", _where(o),
                        f"overlaps the UAV's start: its top is above the UAV's hull bottom "
                        f"({bottom:.3f} m) and the UAV's footprint reaches {-gap:.3f} m into "
                        f"it; move it at least that far away, or make it lower than "
                        f"{bottom:.3f} m")
    return None


def uav_start_clear(run, surface: terrain.Surface | None, uav_pos) -> Problem | None:
    """The UAV's hull must start at least run.uav_clearance above the terrain under it.

    The judge's test (``judge.Judge.uav_ground_gap``) at t = 0, so a run never
    starts in a collision with the ground that the loader let through.

    Args:
        run: the ``RunSpec``.
        surface: the scenario's ``terrain.Surface`` (None: the flat floor).
        uav_pos: (3,) the UAV's start (its formation point, above the terrain), m, world.
    """
    x, y, z = (float(v) for v in uav_pos)
    ground = 0.0 if surface is None else float(surface.height(x, y))
    gap = z - robots.bebop().hull_half_height - ground
    if gap >= run.uav_clearance:
        return None
    return ("run.uav_clearance", run.uav_clearance,
            f"the UAV starts on its formation point ({x:.3f}, {y:.3f}, {z:.3f}) m with its "
            f"hull's bottom {gap:.3f} m above the ground, closer than this clearance, a "
            "collision at t = 0: raise shape.beta or shape.rho, or lower the clearance")
