"""Virtual-structure formation of the PoI and the UAV, eqs. (9), (11)-(16).

Robot space x = [x_marv, y_marv, z_marv, x_uav, y_uav, z_uav] (m, world);
formation space q = [x_f, y_f, z_f, rho_f, alpha_f, beta_f] with the virtual
robot on the PoI, rho the PoI-UAV distance (m), alpha its azimuth from the
world x axis and beta its elevation (rad). beta = +-pi/2 is singular: alpha is
undefined there.
"""

from __future__ import annotations

import math

import numpy as np


def wrap_angle(a):
    """Wrap an angle (or array of angles) to (-pi, pi].

    Args:
        a: angle(s), rad.

    Returns:
        The wrapped angle(s), rad.
    """
    return np.arctan2(np.sin(a), np.cos(a))


def desired_formation(x_fd: float, y_fd: float, phi: float, path_speed: float,
                      shape, z_f: float = 0.0) -> np.ndarray:
    """q_d of eq. (10): the virtual robot on the path point, the UAV at its shape.

    The azimuth follows the direction of travel: the path tangent, turned by
    pi when the MARV reverses along the path (V_e < 0).

    Args:
        x_fd: path point x, m, world.
        y_fd: path point y, m, world.
        phi: path tangent angle at that point (direction of increasing s), rad.
        path_speed: V_e, m/s (only its sign is used).
        shape: a ``params.FormationShape`` (rho, alpha_offset, beta).
        z_f: the virtual robot's height, m, world: the ground's under the formation
            point, so that the UAV keeps its shape's height above the terrain.

    Returns:
        (6,) q_d (m, m, m, m, rad, rad); alpha is not wrapped.
    """
    travel = phi + (math.pi if path_speed < 0 else 0.0)
    return np.array([x_fd, y_fd, z_f, shape.rho, travel + shape.alpha_offset, shape.beta])


def errors(point, speed: float, x_f: float, y_f: float, uav_pos,
           shape, z_f: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """q_d, its rate, q and q~ of a formation point steered to a path point, eq. (10).

    Args:
        point: the path point (``paths.PathPoint``: x, y, phi, kappa).
        speed: V_e, m/s, signed.
        x_f: the formation point x, m, world (the PoI reversing, the tractor's axle forward).
        y_f: its y, m, world.
        uav_pos: (3,) UAV position, m, world.
        shape: a ``params.FormationShape``.
        z_f: the formation point's height, m, world: the terrain's under it (0 on the
            flat floor). It is both q's and q_d's z_f, so the UAV holds its height
            above the ground under the formation point (no feed-forward of its rate:
            on a slope the UAV's height lags by that rate over K_1f's z gain).

    Returns:
        q_d (6,), q_d_dot (6,), q (6,) and q~ = q_d - q with the angles wrapped (6,).
    """
    q_d = desired_formation(point.x, point.y, point.phi, speed, shape, z_f)
    qd_dot = np.array([speed * math.cos(point.phi), speed * math.sin(point.phi), 0.0, 0.0,
                       point.kappa * speed, 0.0])
    q = _forward(float(x_f), float(y_f), float(z_f), *np.asarray(uav_pos, float).tolist())
    q_t = q_d - q
    q_t[4:] = wrap_angle(q_t[4:])
    return q_d, qd_dot, q, q_t


def forward_transform(x: np.ndarray) -> np.ndarray:
    """Direct transform q = f(x), robots space to formation space.

    Args:
        x: (6,) robot variables, m.

    Returns:
        (6,) formation variables (m, m, m, m, rad, rad).
    """
    return _forward(*np.asarray(x, float).tolist())


def _forward(x: float, y: float, z: float, ux: float, uy: float, uz: float) -> np.ndarray:
    """``forward_transform`` of the robot variables as six plain floats."""
    dx, dy, dz = ux - x, uy - y, uz - z
    horiz = math.hypot(dx, dy)
    return np.array([x, y, z, math.sqrt(horiz * horiz + dz * dz), math.atan2(dy, dx),
                     math.atan2(dz, horiz)])


def inverse_transform(q: np.ndarray) -> np.ndarray:
    """Inverse transform x = f^-1(q), formation space to robots space.

    Args:
        q: (6,) formation variables.

    Returns:
        (6,) robot variables, m.
    """
    rho, al, be = q[3], q[4], q[5]
    return np.array([q[0], q[1], q[2],
                     q[0] + rho * math.cos(al) * math.cos(be),
                     q[1] + rho * math.sin(al) * math.cos(be),
                     q[2] + rho * math.sin(be)])


def inverse_jacobian(q: np.ndarray) -> np.ndarray:
    """J^-1(q) = dx/dq, eq. (13).

    Args:
        q: (6,) formation variables.

    Returns:
        (6, 6) Jacobian of the inverse transform.
    """
    J = np.zeros((6, 6))
    J[0, 0] = J[1, 1] = J[2, 2] = 1.0
    J[3, 0] = J[4, 1] = J[5, 2] = 1.0
    J[3:, 3:] = shape_jacobian(q)
    return J


def shape_jacobian(q: np.ndarray) -> np.ndarray:
    """The block of J^-1(q) (eq. (13)) from (rho, alpha, beta) to the UAV's position.

    ``inverse_jacobian(q)[3:, 3:]``, built on its own: the stacks need only it.

    Args:
        q: (6,) formation variables.

    Returns:
        (3, 3) d(x, y, z)_uav / d(rho, alpha, beta).
    """
    rho, al, be = q[3], q[4], q[5]
    ca, sa, cb, sb = math.cos(al), math.sin(al), math.cos(be), math.sin(be)
    return np.array([(ca * cb, -rho * sa * cb, -rho * ca * sb),
                     (sa * cb, rho * ca * cb, -rho * sa * sb),
                     (sb, 0.0, rho * cb)])


def formation_law(q_tilde: np.ndarray, qd_dot: np.ndarray, K1f: np.ndarray,
                  K2f: np.ndarray) -> np.ndarray:
    """Formation reference rates, eq. (9): q_ref_dot = q_d_dot + K1f tanh(K2f q~).

    Args:
        q_tilde: (6,) q_d - q, with the angle errors already wrapped.
        qd_dot: (6,) feed-forward rates of q_d.
        K1f: (6,) saturation diagonal.
        K2f: (6,) gain diagonal.

    Returns:
        (6,) reference rates of q.
    """
    return qd_dot + K1f * np.tanh(K2f * q_tilde)


def world_to_body_yaw(v_world: np.ndarray, yaw: float) -> np.ndarray:
    """UAV block of eq. (15): rotate a world (vx, vy, vz, yaw_rate) into the body frame.

    This is F^-1 of eq. (8).

    Args:
        v_world: (4,) m/s, m/s, m/s, rad/s.
        yaw: UAV yaw, rad.

    Returns:
        (4,) body-frame velocities and yaw rate.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * v_world[0] + s * v_world[1], -s * v_world[0] + c * v_world[1],
                     v_world[2], v_world[3]])


def body_to_world_yaw(v_body: np.ndarray, yaw: float) -> np.ndarray:
    """F of eq. (8): body (vx, vy, vz, yaw_rate) to world.

    Args:
        v_body: (4,) body-frame velocities and yaw rate.
        yaw: UAV yaw, rad.

    Returns:
        (4,) world-frame velocities and yaw rate.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * v_body[0] - s * v_body[1], s * v_body[0] + c * v_body[1],
                     v_body[2], v_body[3]])
