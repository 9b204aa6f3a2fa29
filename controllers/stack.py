"""One control step of the whole stack, from a measured state to robot commands.

Order within a step (period T_s, zero-order hold):

1. chain poses and the PoI, eqs. (1)-(3);
2. closest path point and q_d, eq. (10); q = f(x);
3. gain adjustment, eqs. (31)-(33), triggered on the previous period's
   references (the current ones depend on the adjusted gains);
4. formation law, eq. (9), and the PoI part of x_ref_dot, eqs. (11)-(13);
5. NSB avoidance, eqs. (20)-(25), in the world frame (``avoidance.py``), and
   with ``elements = "all"`` the chain task above it (``chain_avoidance.py``);
6. PoI inverse kinematics, eqs. (17)-(19), and transmission to the tractor, eq. (5);
7. Pioneer dynamic compensation, eqs. (26)-(30);
8. UAV reference from the avoided PoI velocity plus the shape terms of eq. (13),
   yaw towards the MARV heading, and its compensator, eq. (34).
"""

from __future__ import annotations

import math

import numpy as np

from . import avoidance, chain, chain_avoidance, formation, gain_adjust, paths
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


def _soft_limit(x: float, limit: float) -> float:
    """Smooth saturation limit * tanh(x / limit) (identity for |x| << limit)."""
    return limit * math.tanh(x / limit) if limit > 0.0 else 0.0


def _formation_gains(P, memory: ControllerMemory, psi_rate) -> tuple:
    """Step 3, eqs. (31)-(33): the gains in use, K_1f with its adjusted position rows, K_2f.

    Args:
        P: parameters.
        memory: the last period's (its tractor reference and w_Nref).
        psi_rate: (N+1,) measured heading rates, rad/s.

    Returns:
        (``gain_adjust`` result, K_1f in use (6,), K_2f (6,)).
    """
    K1f = np.asarray(P.formation.K1f, float)
    triggered = P.ablation.gain_adjustment and memory.started and \
        gain_adjust.adjustment_triggered(memory.kin_ref[1], psi_rate, P.gain_adjustment)
    g = gain_adjust.adjust_gains(K1f[:3], P.pioneer_gains.ku, P.pioneer_gains.kw,
                                 memory.w_last_ref, memory.kin_ref[1], triggered,
                                 P.gain_adjustment)
    return g, np.array([*g.K1f_position.tolist(), *K1f[3:].tolist()]), \
        np.asarray(P.formation.K2f, float)


def step(state: SystemState, memory: ControllerMemory, cfg: ControllerConfig,
         poi_velocity=None, path=None, speed: float | None = None) -> ControllerOutput:
    """Run the controller stack once.

    Args:
        state: measured state at this control instant (world frame, SI, rad).
        memory: carried from the previous step (``ControllerMemory()`` at start).
        cfg: parameters, path and obstacles.
        poi_velocity: (2,) m/s, world: a PoI velocity reference that replaces
            steps 4-5's (formation law and avoidance) for the MARV and the UAV's
            feed-forward; None runs the paper's stack.
        path: the path to follow instead of ``cfg.path`` (a leg of a manoeuvre).
        speed: V_e, m/s, instead of ``cfg.params.path_speed`` (a speed profile).

    Returns:
        Commands to hold for one period and the logged signals.
    """
    P = cfg.params
    geom = P.geometry

    # 1-2. Chain, PoI and path point, eqs. (1)-(3); q_d and q, eq. (10) and q = f(x).
    start = start_step(state, memory, cfg, path, speed)
    (px, py), Ve, m, psi, cp = start.poi, start.speed, start.marv, start.psi, start.closest
    q_d, qd_dot, q, q_t = formation.errors(cp, Ve, px, py, state.uav.pos, P.shape,
                                           start.ground)

    # 3. Gain adjustment, eqs. (31)-(33).
    g, K1f_used, K2f = _formation_gains(P, memory, m.psi_rate)

    # 4. Formation law, eq. (9); PoI rows of eq. (13) are the identity.
    q_ref_dot = formation.formation_law(q_t, qd_dot, K1f_used, K2f)
    v_cap = P.avoidance.max_speed_ratio * abs(Ve)
    v_sec = capped(q_ref_dot[:2], v_cap)

    # 5. NSB avoidance, eqs. (20)-(25).
    avoid = poi_velocity is None and P.ablation.avoidance and cfg.obstacles
    v_min = P.avoidance.min_tangential_speed
    v_min = abs(Ve) if v_min is None else v_min
    if avoid:
        av = avoidance.nsb_avoid(px, py, v_sec, cfg.obstacles, P.potential, P.avoidance,
                                 v_min, memory.side, memory.dominant)
        V, U, sigma, side, dom = av.velocity, av.U, av.weight, av.side, av.dominant
    else:
        V = v_sec if poi_velocity is None else np.array(poi_velocity, float)
        sigma, side, dom = 0.0, 0, -1
        U = np.array([avoidance.potential(px, py, o, P.potential) for o in cfg.obstacles])

    # 5b. With elements = "all", the chain task above the PoI's (chain_avoidance.py).
    chain_sigma, chain_floor, chain_dom, chain_gap = 0.0, (0.0, 0.0), -1, math.inf
    if avoid and P.avoidance.elements == "all":
        task = chain_avoidance.chain_task(m.x0, m.y0, psi, geom, cfg.hull_arrays, cfg.obstacles,
                                          P.potential, P.avoidance)
        V, chain_sigma, chain_floor = chain_avoidance.chain_avoid(
            V, task, paths.desired_velocity(cp, Ve), P.potential, P.avoidance, v_min, v_cap,
            memory.chain_floor, memory.chain_dominant)
        chain_dom, chain_gap = task.dominant, task.clearance

    # 6. PoI inverse kinematics, eqs. (17)-(19), then eq. (5) to the tractor.
    uN, wN = chain.poi_inverse_kinematics(V[0], V[1], psi[-1], geom.poi_offset)
    wN = _soft_limit(wN, cfg.curvature_limit * max(abs(uN), abs(Ve)))
    u_kin, w_kin = chain.inverse_transmission(uN, wN, start.gamma, geom)
    u0r, w0r = float(u_kin[0]), float(w_kin[0])

    # 7. Pioneer dynamic compensation, eqs. (26)-(30).
    tractor_cmd = tractor_command(u0r, w0r, memory, m, g.ku, g.kw, P)

    # 8. UAV: follow the avoided PoI and hold the shape (rows 4-6 of eq. (13)).
    uav_world, uk, uav_cmd = uav_command(state, V, q, q_ref_dot, psi[-1], m.psi_rate[-1],
                                         memory, P)

    new_mem = ControllerMemory(cp.s, (u0r, w0r), float(wN), tuple(uk.tolist()),
                               side, dom, True, chain_floor, chain_dom)
    return ControllerOutput(
        commands=Commands(tractor_cmd, uav_cmd), q=q, q_desired=q_d, q_tilde=q_t,
        desired_point=np.array([cp.x, cp.y]), path_s=cp.s, U=U, avoidance_weight=sigma,
        path_error=math.hypot(cp.x - px, cp.y - py), avoidance_active=sigma > 0.0,
        gain_adjust_active=g.active, gains=np.array([*g.K1f_position.tolist(), g.ku, g.kw]),
        poi_velocity_ref=np.asarray(V, float), trailer_ref=np.array([uN, wN]),
        tractor_kinematic_ref=np.array([u0r, w0r]), uav_velocity_ref=uav_world,
        memory=new_mem, chain_weight=chain_sigma, chain_clearance=chain_gap)
