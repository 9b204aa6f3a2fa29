"""Forward driving: the tractor leads and the off-axle trailers follow.

The paper drives only in reverse. Forward, the chain is stable on its own
(below), so the law only steers the tractor: it controls the point P that
lies d ahead of the tractor's axle midpoint (``params.ForwardLaw.lookahead``),

    P = x_0 + d e_0,    P_dot = u_0 e_0 + d w_0 n_0,

whose velocity map [e_0, d n_0] is invertible for d > 0. With c(s), t(s), n(s)
the closest path point to the axle, its tangent and normal, P's reference is
P_d = c + d t, moving at V (t + d kappa n), and

    P_dot_ref = V (t + d kappa n) + k (P_d - P),   (u_0, w_0) = [e_0, d n_0]^-1 P_dot_ref.

Then P - P_d decays as exp(-k t). The axle's lateral error e_y and heading
error theta satisfy e_y + d theta -> 0 and e_y_dot = u_0 sin theta, so
e_y_dot = -(u_0 / d) e_y near the path: stable for u_0 > 0 (the same law
reversing, u_0 < 0, is not, which is why reversing needs the PoI law).

The trailers. Linearised about the straight chain, eq. (5) gives
gamma_i_dot = w_{i-1} - w_i = -(u_{i-1} / L_i) gamma_i + (1 + L_{i-1,0} / L_i) w_{i-1}:
each hitch is a first-order lag with pole -u / L_i, stable forward.
``hitch_jacobian`` gives the same matrix about any steady turn (a test checks
its eigenvalues along the paths the scenarios drive).

The UAV's formation point is the leading element, the tractor's axle midpoint.
"""

from __future__ import annotations

import math

import numpy as np

from . import avoidance, chain, formation
from .common import (
    ControllerConfig,
    ControllerMemory,
    ControllerOutput,
    capped,
    start_step,
    tractor_command,
    uav_command,
)
from .state import Commands, SystemState


def point_map_inverse(psi0: float, d: float) -> np.ndarray:
    """[e_0, d n_0]^-1: from P's world velocity to (u_0, w_0).

    Args:
        psi0: tractor heading, rad, world.
        d: look-ahead distance, m (> 0).

    Returns:
        (2, 2) map, (m/s, rad/s) per (m/s).
    """
    c, s = math.cos(psi0), math.sin(psi0)
    return np.array(((c, s), (-s / d, c / d)))


def hitch_rates(u0: float, w0: float, gamma, geom) -> np.ndarray:
    """gamma_dot of the chain driven by the tractor's (u_0, w_0), eq. (5).

    Args:
        u0: m/s.
        w0: rad/s.
        gamma: (N,) rad.
        geom: chain lengths.

    Returns:
        (N,) rad/s.
    """
    _u, w = chain.forward_transmission(u0, w0, gamma, geom)
    return np.array([w[i] - w[i + 1] for i in range(len(gamma))])


def hitch_jacobian(u0: float, w0: float, gamma, geom, h: float = 1e-6) -> np.ndarray:
    """D gamma_dot / d gamma at fixed tractor velocities (central differences).

    Args:
        u0: m/s.
        w0: rad/s.
        gamma: (N,) rad, the operating point.
        geom: chain lengths.
        h: rad, difference step.

    Returns:
        (N, N) 1/s.
    """
    gamma = np.asarray(gamma, float)
    cols = []
    for j in range(len(gamma)):
        e = np.zeros_like(gamma)
        e[j] = h
        cols.append((hitch_rates(u0, w0, gamma + e, geom) - hitch_rates(u0, w0, gamma - e, geom))
                    / (2 * h))
    return np.column_stack(cols)


def step(state: SystemState, memory: ControllerMemory, cfg: ControllerConfig, path=None,
         speed: float | None = None) -> ControllerOutput:
    """One period of forward path following.

    Args:
        state: measured state (world frame, SI, rad).
        memory: the last period's (``ControllerMemory``; its path_s is the axle's).
        cfg: parameters, path and obstacles (obstacles are not avoided forward).
        path: the path to follow instead of ``cfg.path``.
        speed: V, m/s, > 0, instead of ``cfg.params.path_speed``.

    Returns:
        Commands and the logged signals; ``path_error`` and ``desired_point``
        are the tractor axle's, ``poi_velocity_ref`` the PoI velocity the
        commands imply.
    """
    P = cfg.params
    law = P.forward
    d = law.lookahead
    start = start_step(state, memory, cfg, path, speed, from_axle=True)
    V, m, psi, cp = start.speed, start.marv, start.psi, start.closest

    ct, st = math.cos(cp.phi), math.sin(cp.phi)
    p_d = np.array([cp.x + d * ct, cp.y + d * st])
    p = np.array([m.x0 + d * math.cos(psi[0]), m.y0 + d * math.sin(psi[0])])
    v_ref = V * np.array([ct - d * cp.kappa * st, st + d * cp.kappa * ct]) + law.gain * (p_d - p)
    v_ref = capped(v_ref, P.avoidance.max_speed_ratio * abs(V))
    u0r, w0r = (float(v) for v in point_map_inverse(psi[0], d) @ v_ref)
    tractor_cmd = tractor_command(u0r, w0r, memory, m, P.pioneer_gains.ku, P.pioneer_gains.kw, P)

    # The formation point is the leading element: the tractor's axle midpoint.
    q_d, qd_dot, q, q_t = formation.errors(cp, V, m.x0, m.y0, state.uav.pos, P.shape,
                                           start.ground)
    K1f = np.asarray(P.formation.K1f, float)
    q_ref_dot = formation.formation_law(q_t, qd_dot, K1f, np.asarray(P.formation.K2f, float))
    axle_v = (u0r * math.cos(psi[0]), u0r * math.sin(psi[0]))
    uav_world, uk, uav_cmd = uav_command(state, axle_v, q, q_ref_dot, psi[0], m.psi_rate[0],
                                         memory, P)

    u, w = chain.forward_transmission(u0r, w0r, start.gamma, P.geometry)
    px, py = start.poi
    poi_v = chain.poi_velocity(u[-1], w[-1], psi[-1], P.geometry.poi_offset)
    U = np.array([avoidance.potential(px, py, o, P.potential) for o in cfg.obstacles])
    new_mem = ControllerMemory(cp.s, (u0r, w0r), float(w[-1]), tuple(float(v) for v in uk),
                               0, -1, True)
    return ControllerOutput(
        commands=Commands(tractor_cmd, uav_cmd), q=q, q_desired=q_d, q_tilde=q_t,
        desired_point=np.array([cp.x, cp.y]), path_s=cp.s,
        path_error=math.hypot(cp.x - m.x0, cp.y - m.y0), U=U, avoidance_weight=0.0,
        avoidance_active=False, gain_adjust_active=False,
        gains=np.array([*K1f[:3], P.pioneer_gains.ku, P.pioneer_gains.kw]),
        poi_velocity_ref=np.array(poi_v), trailer_ref=np.array([u[-1], w[-1]]),
        tractor_kinematic_ref=np.array([u0r, w0r]), uav_velocity_ref=uav_world, memory=new_mem)
