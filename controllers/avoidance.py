"""Null-space-based obstacle avoidance of the PoI, eqs. (20)-(25), and its repair.

The printed law (world-frame reading, erratum 3 of docs/paper-errata.md) is

    V = J^+ K_obs U~ + (I - J^+ J) V_path,     U~ = U_d - U,  active when U > U_d.

Two traps make it unusable as printed (docs/paper-errata.md, "Traps"); the resolution
designed here keeps the primary task exact wherever U >= U_d:

1. Activation discontinuity. A weight sigma(U) rises smoothly (C1 smoothstep
   in log U) from 0 at U_on = U_d / onset_ratio to 1 at U_d, and the law is

       V = sigma J^+ K_obs min(U~, 0) + (I - sigma J^+ J) V_sec.

   At sigma = 1 (U >= U_d) this is eq. (25) exactly, so J V = K_obs U~.
   Below U_d only the repulsive part of U~ is used, so the law never pulls the
   PoI towards the obstacle, and V is continuous in the position.
2. Local minimum. When V_sec is collinear with grad U its projection vanishes
   and the PoI stops on the level set for good. V_sec is given a floor on its
   component along the level-set tangent tau (a "circulation"): while avoiding,
   tau . V_sec >= v_min, with tau on a side chosen once, on entry, from the
   path's own tangential component, and kept (hysteresis) until U falls below
   U_d / release_ratio. This only changes the part of V_sec that the null-space
   projector passes, so the primary task is untouched; the PoI slides round
   the obstacle at >= v_min instead of stopping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import footprints
from .params import AvoidanceDesign, Obstacle, PotentialParams


def potential(x: float, y: float, obs: Obstacle, p: PotentialParams) -> float:
    """Eq. (20), corrected: U = exp(-(dx/a)^n - (dy/b)^n), (dx, dy) the offset from the obstacle.

    For a cylinder (the paper's) the offset is from its centre, dx = x - x_o,
    dy = y - y_o, eq. (20) exactly. For a box it is from the box's nearest point
    (``footprints.box_offset``; U = 1 inside), so the influence region follows
    the box's sides instead of a disc about its centre.

    Args:
        x: PoI x, m, world.
        y: PoI y, m, world.
        obs: the obstacle.
        p: potential shape.

    Returns:
        U, dimensionless in (0, 1].
    """
    if obs.is_box:
        dx, dy = (float(v) for v in footprints.box_offset(obs, x, y))
        return math.exp(-(dx / p.a_obs) ** p.n - (dy / p.b_obs) ** p.n)
    return math.exp(-((x - obs.x) / p.a_obs) ** p.n - ((y - obs.y) / p.b_obs) ** p.n)


def influence_radius(p: PotentialParams) -> float:
    """Radius of the level set U = U_d of eq. (20) along an axis, m (the influence region).

    Args:
        p: potential shape.

    Returns:
        a_obs (-ln U_d)^(1/n), m.
    """
    return p.a_obs * (-math.log(p.U_d)) ** (1.0 / p.n)


def potential_jacobian(x: float, y: float, obs: Obstacle, p: PotentialParams) -> np.ndarray:
    """Eq. (22): J_obs = [dU/dx, dU/dy], 1/m.

    For a box, the chain rule through the offset: J = (dU/dd) (dd/dp), with
    dd/dp the projector of ``footprints.box_offset_jacobian`` (0 inside the box).

    Args:
        x: PoI x, m, world.
        y: PoI y, m, world.
        obs: the obstacle.
        p: potential shape.

    Returns:
        (2,) gradient of U, 1/m.
    """
    u = potential(x, y, obs, p)
    if obs.is_box:
        dx, dy = (float(v) for v in footprints.box_offset(obs, x, y))
        du_dd = np.array([-u * p.n * dx ** (p.n - 1) / p.a_obs ** p.n,
                          -u * p.n * dy ** (p.n - 1) / p.b_obs ** p.n])
        return du_dd @ footprints.box_offset_jacobian(obs, x, y)
    dx, dy = x - obs.x, y - obs.y
    return np.array([-u * p.n * dx ** (p.n - 1) / p.a_obs ** p.n,
                     -u * p.n * dy ** (p.n - 1) / p.b_obs ** p.n])


def pinv_row(J: np.ndarray) -> np.ndarray:
    """Pseudo-inverse of a 1x2 Jacobian, J^T / (J J^T); zero for J = 0.

    Args:
        J: (2,) row.

    Returns:
        (2,) column of J^+.
    """
    nn = float(J @ J)
    return J / nn if nn > 1e-300 else np.zeros(2)


def avoidance_law(J: np.ndarray, U: float, p: PotentialParams) -> np.ndarray:
    """Eq. (23) for a static obstacle: V_obs = J^+ K_obs (U_d - U), m/s, world.

    Args:
        J: (2,) gradient of U.
        U: potential value.
        p: gains.

    Returns:
        (2,) PoI velocity of the primary task, m/s.
    """
    return pinv_row(J) * (p.K_obs * (p.U_d - U))


def null_space_projector(J: np.ndarray, weight: float = 1.0) -> np.ndarray:
    """I - weight J^+ J, the (weighted) projector of eq. (25).

    Args:
        J: (2,) gradient of U.
        weight: sigma in [0, 1]; 1 gives the exact null-space projector.

    Returns:
        (2, 2) matrix.
    """
    return np.eye(2) - weight * np.outer(pinv_row(J), J)


def activation_weight(U: float, p: PotentialParams, d: AvoidanceDesign) -> float:
    """sigma(U): 0 below U_d / onset_ratio, 1 above U_d, C1 smoothstep in log U between.

    Args:
        U: potential value.
        p: potential parameters (U_d).
        d: design parameters.

    Returns:
        sigma in [0, 1].
    """
    if U >= p.U_d:
        return 1.0
    lo = p.U_d / d.onset_ratio
    if U <= lo:
        return 0.0
    z = math.log(U / lo) / math.log(p.U_d / lo)
    return z * z * (3.0 - 2.0 * z)


@dataclass(frozen=True)
class AvoidanceResult:
    """Output of one avoidance evaluation.

    Attributes:
        velocity: (2,) PoI velocity reference, m/s, world.
        U: (M,) potential of every obstacle.
        weight: sigma of the dominant obstacle.
        dominant: index of the obstacle with the largest U, or -1.
        side: committed circulation side (+1 counter-clockwise about the
            obstacle, -1 clockwise, 0 none).
    """

    velocity: np.ndarray
    U: np.ndarray
    weight: float
    dominant: int
    side: int


def nsb_avoid(x: float, y: float, v_sec: np.ndarray, obstacles: tuple[Obstacle, ...],
              p: PotentialParams, d: AvoidanceDesign, v_min: float,
              prev_side: int = 0, prev_dominant: int = -1) -> AvoidanceResult:
    """Compose the path velocity with obstacle avoidance (eq. (25) and the repair above).

    Obstacles are independent (the paper's assumption); the one with the
    largest U is handled.

    Args:
        x: PoI x, m, world.
        y: PoI y, m, world.
        v_sec: (2,) secondary-task (path-following) PoI velocity, m/s, world.
        obstacles: static obstacles.
        p: potential parameters.
        d: design parameters.
        v_min: tangential speed floor while avoiding, m/s.
        prev_side: side committed at the previous call (0 for none).
        prev_dominant: obstacle the side was committed for.

    Returns:
        The composed velocity and the signals worth logging.
    """
    if not obstacles:
        return AvoidanceResult(np.asarray(v_sec, float), np.zeros(0), 0.0, -1, 0)
    us = [potential(x, y, o, p) for o in obstacles]
    U = np.array(us)
    # np.argmax's index: the first largest (a NaN potential means a NaN PoI: all are NaN).
    k = max(range(len(us)), key=us.__getitem__)
    u_k = float(us[k])
    side = prev_side if prev_dominant == k else 0
    if u_k < p.U_d / d.release_ratio:
        side = 0
    sigma = activation_weight(u_k, p, d)
    if sigma <= 0.0:
        return AvoidanceResult(np.asarray(v_sec, float), U, 0.0, k, side)
    J = potential_jacobian(x, y, obstacles[k], p)
    out, side = compose(J, u_k, v_sec, sigma, side, p, v_min)
    return AvoidanceResult(out, U, sigma, k, side)


def compose(J: np.ndarray, u: float, v_sec: np.ndarray, sigma: float, side: int,
            p: PotentialParams, v_min: float,
            primary_cap: float = math.inf) -> tuple[np.ndarray, int]:
    """One task of the repaired eq. (25): sigma J^+ K_obs min(U~, 0) + (I - sigma J^+ J) V_sec.

    V_sec first gets the circulation floor tau . V_sec >= v_min on the
    committed side (the module's docstring).

    Args:
        J: (2,) the task's gradient with respect to the PoI velocity.
        u: the task's potential.
        v_sec: (2,) the lower-priority velocity, m/s, world.
        sigma: activation weight in (0, 1].
        side: committed side (+1, -1) or 0 to choose it now.
        p: potential parameters (U_d, K_obs).
        v_min: tangential speed floor, m/s.
        primary_cap: m/s: a finite cap damps the primary task's pseudo-inverse so
            that its velocity stays below it (none by default: eq. (23) as printed).

    Returns:
        (2,) velocity, m/s, world, and the side.
    """
    gn = math.sqrt(float(J @ J))
    v = np.asarray(v_sec, float).copy()
    if gn > 1e-12:
        tau = np.array([-J[1], J[0]]) / gn  # counter-clockwise about the obstacle
        vt = float(tau @ v)
        if side == 0:
            side = 1 if vt >= 0.0 else -1
        deficit = v_min - side * vt
        if deficit > 0.0:
            v = v + sigma * deficit * side * tau
    # Only the repulsive part of eq. (23): U~ = U_d - max(U, U_d) <= 0.
    if math.isinf(primary_cap):
        primary = avoidance_law(J, max(u, p.U_d), p)
    else:
        # Damped least squares, J^T r / (J J^T + lambda^2) with lambda = |r| / (2 cap):
        # at most `primary_cap` (at |J| = lambda), J^+ r where |J| >> lambda, and
        # continuous through J = 0, where a capped J^+ r would flip.
        r = p.K_obs * (p.U_d - max(u, p.U_d))
        lam = abs(r) / (2.0 * primary_cap)
        primary = J * (r / (float(J @ J) + lam * lam)) if r != 0.0 else np.zeros(2)
    return sigma * primary + null_space_projector(J, sigma) @ v, side
