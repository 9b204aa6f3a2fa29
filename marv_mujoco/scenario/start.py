"""The initial conditions of a scenario: the chain's and the UAV's start."""

from __future__ import annotations

import math

import numpy as np

from marv_mujoco.controllers import chain, formation, maneuver
from marv_mujoco.controllers.params import (
    ControllerParams,
)
from marv_mujoco.terrain import Surface

from .tables import (
    InitialSpec,
    Scenario,
)


def _initial_chain(path, init: InitialSpec, ctrl: ControllerParams, surface=None):
    """Tractor pose, gammas and UAV start for the scenario's initial conditions.

    With a ``terrain.Surface``, the UAV's formation height is above the ground
    under the formation's reference element (the PoI reversing), as the
    formation's z is relative to the terrain.
    """
    geom = ctrl.geometry
    if init.pose:
        return _posed_chain(path, init, ctrl, surface)
    pt = path.at(init.path_s)
    nx, ny = -math.sin(pt.phi), math.cos(pt.phi)
    ref = np.array([pt.x + init.lateral_offset * nx, pt.y + init.lateral_offset * ny])
    # The chain faces increasing s: V_e < 0 reverses it along the path, V_e > 0
    # drives it forward. The reference element starts on the path: the PoI
    # reversing, the tractor's axle forward.
    heading = math.remainder(pt.phi + init.heading_offset, 2 * math.pi)
    gamma = np.asarray(init.gamma if init.gamma else (0.0,) * geom.n_trailers, float)
    travel = maneuver.direction(path, init.path_s, ctrl.path_speed)
    if travel > 0:
        psi = chain.headings(heading, gamma)
        p, yaw = ref, float(psi[0])
    else:
        p, psi = chain.place_by_poi(ref, heading, gamma, geom)
        yaw = heading
    q = formation.desired_formation(ref[0], ref[1], pt.phi, travel, ctrl.shape)
    uav_pos = formation.inverse_transform(q)[3:]  # the UAV on its formation point
    if surface is not None:
        uav_pos[2] += float(surface.height(ref[0], ref[1]))
    return np.array([p[0], p[1], psi[0]]), gamma, uav_pos, yaw


def _posed_chain(path, init: InitialSpec, ctrl: ControllerParams, surface=None):
    """`_initial_chain` from an absolute ``[initial] pose`` (a planned path's start).

    The UAV starts on its formation point over the reference element of the
    path's first leg (the PoI where it reverses), facing the way that element does.
    """
    geom = ctrl.geometry
    x, y, heading = init.pose
    gamma = np.asarray(init.gamma if init.gamma else (0.0,) * geom.n_trailers, float)
    psi = chain.headings(heading, gamma)
    travel = maneuver.direction(path, 0.0, ctrl.path_speed)
    ref = np.array([x, y]) if travel > 0 else np.array(chain.poi_of(x, y, psi, geom))
    phi = float(psi[0] if travel > 0 else psi[-1])
    q = formation.desired_formation(ref[0], ref[1], phi, travel, ctrl.shape)
    uav_pos = formation.inverse_transform(q)[3:]
    if surface is not None:
        uav_pos[2] += float(surface.height(ref[0], ref[1]))
    return np.array([x, y, psi[0]]), gamma, uav_pos, phi


def initial_conditions(sc: Scenario):
    """(tractor_pose (3,), gamma (N,), uav_pos (3,), uav_yaw) of a scenario.

    On terrain the UAV's z is its formation height plus the ground's height
    under the formation's reference element (the PoI when reversing).
    """
    surface = None if sc.terrain.flat else Surface(sc.terrain)
    return _initial_chain(sc.path_geometry, sc.initial, sc.controller, surface)


