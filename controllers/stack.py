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
from dataclasses import dataclass, field

import numpy as np

from . import avoidance, chain, chain_avoidance, compensation, formation, gain_adjust, paths
from .params import ControllerParams, Obstacle
from .state import Commands, SystemState


@dataclass(frozen=True)
class ControllerConfig:
    """Parameters, path and obstacles: everything fixed during a run.

    Attributes:
        params: gains and models.
        path: a path object of ``controllers.paths``.
        obstacles: static obstacles.
        hull: the chain's collision hull, (element, rear, front, half_width)
            rectangles, m, in each element's frame from its axle midpoint,
            element 0 the tractor (the models' geoms, ``models.robots.chain_hull``);
            needed by ``elements = "all"``.
        start_s: m, the arc length where the run starts (the closest-point
            search's first hint: on a self-crossing path a global search could
            pick the other branch); None searches the whole path.
        curvature_limit: kappa_max of the last trailer, 1/m, derived from
            params.avoidance.steady_gamma_limit.
        hull_arrays: the hull as the chain task reads it, derived from `hull`.
    """

    params: ControllerParams
    path: object
    obstacles: tuple[Obstacle, ...] = ()
    hull: tuple[tuple[int, float, float, float], ...] = ()
    start_s: float | None = None
    curvature_limit: float = field(init=False)
    hull_arrays: chain.Hull = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        n = self.params.geometry.n_trailers
        if self.params.avoidance.elements == "all" and \
                {part[0] for part in self.hull} != set(range(n + 1)):
            raise ValueError(f'elements = "all" needs a hull for each of the {n + 1} elements '
                             f"(tractor and {n} trailers), got {self.hull!r}")
        object.__setattr__(self, "hull_arrays", chain.Hull(self.hull))
        object.__setattr__(self, "curvature_limit", chain.curvature_for_gamma_limit(
            self.params.avoidance.steady_gamma_limit, self.params.geometry))

    def with_obstacles(self, obstacles: tuple[Obstacle, ...]) -> ControllerConfig:
        """The same configuration with other obstacles (a map that grows during a run).

        The derived fields depend on the parameters and the hull only, so they
        are carried over rather than computed again.
        """
        new = object.__new__(ControllerConfig)
        new.__dict__.update(self.__dict__, obstacles=tuple(obstacles))
        return new


@dataclass(frozen=True)
class ControllerMemory:
    """What the controller carries from one period to the next.

    Attributes:
        path_s: arc length of the last closest point, m (search hint).
        kin_ref: (u_0ref, w_0ref) of the last period, for d/dt in eqs. (27)-(28).
        w_last_ref: w_Nref of the last period, rad/s, for eq. (31).
        uav_ref: (4,) u_ref^k of the last period, for d/dt in eq. (34).
        side: committed circulation side, see ``avoidance``.
        dominant: obstacle the side belongs to.
        started: False before the first step (derivatives taken as zero).
        chain_floor: the chain task's floor direction (``chain_avoidance``), unit, or zeros.
        chain_dominant: the obstacle that direction belongs to.
    """

    path_s: float | None = None
    kin_ref: tuple[float, float] = (0.0, 0.0)
    w_last_ref: float = 0.0
    uav_ref: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    side: int = 0
    dominant: int = -1
    started: bool = False
    chain_floor: tuple[float, float] = (0.0, 0.0)
    chain_dominant: int = -1


@dataclass(frozen=True)
class ControllerOutput:
    """Commands and the intermediate signals worth logging.

    Attributes:
        commands: what the robots receive.
        q: (6,) measured formation variables.
        q_desired: (6,) q_d.
        q_tilde: (6,) q_d - q, angles wrapped.
        desired_point: (2,) path point used as (x_fd, y_fd), m.
        path_s: its arc length, m.
        path_error: distance from the PoI to the path, m.
        U: (M,) potential of every obstacle.
        avoidance_weight: sigma of the dominant obstacle.
        avoidance_active: sigma > 0.
        gain_adjust_active: eqs. (31)-(33) in force.
        gains: (5,) K_1f (x, y, z), k_u, k_w in use.
        poi_velocity_ref: (2,) PoI velocity after avoidance, m/s, world.
        trailer_ref: (2,) (u_Nref, w_Nref) of the last trailer.
        tractor_kinematic_ref: (2,) (u_0ref, w_0ref) before compensation.
        uav_velocity_ref: (4,) UAV world (vx, vy, vz, yaw rate) reference.
        memory: memory for the next step.
        chain_weight: activation weight of the chain task (0 with ``elements = "poi"``).
        chain_clearance: m, the smallest footprint-to-surface distance the chain
            task saw (inf when no element was in range or with ``"poi"``).
    """

    commands: Commands
    q: np.ndarray
    q_desired: np.ndarray
    q_tilde: np.ndarray
    desired_point: np.ndarray
    path_s: float
    path_error: float
    U: np.ndarray
    avoidance_weight: float
    avoidance_active: bool
    gain_adjust_active: bool
    gains: np.ndarray
    poi_velocity_ref: np.ndarray
    trailer_ref: np.ndarray
    tractor_kinematic_ref: np.ndarray
    uav_velocity_ref: np.ndarray
    memory: ControllerMemory = field(repr=False)
    chain_weight: float = 0.0
    chain_clearance: float = math.inf


def _soft_limit(x: float, limit: float) -> float:
    """Smooth saturation limit * tanh(x / limit) (identity for |x| << limit)."""
    return limit * math.tanh(x / limit) if limit > 0.0 else 0.0


def tractor_command(u0r: float, w0r: float, memory, m, ku: float, kw: float,
                    P: ControllerParams) -> np.ndarray:
    """Step 7: the Pioneer's command from its kinematic reference, eqs. (26)-(30).

    Args:
        u0r: u_0ref, m/s.
        w0r: w_0ref, rad/s.
        memory: the last period's memory (its ``kin_ref`` and ``started``).
        m: the measured ``MarvState``.
        ku: k_u in use, 1/s.
        kw: k_w in use, 1/s.
        P: parameters (sample time, model, ablation).

    Returns:
        (2,) (u_0ref^D, w_0ref^D), m/s and rad/s; the kinematic reference itself
        without dynamic compensation.
    """
    if P.ablation.dynamic_compensation:
        Ts = P.sample_time
        du = (u0r - memory.kin_ref[0]) / Ts if memory.started else 0.0
        dw = (w0r - memory.kin_ref[1]) / Ts if memory.started else 0.0
        return np.array(compensation.pioneer_compensation(
            u0r, w0r, du, dw, m.u0, m.w0, ku, kw, P.pioneer))
    return np.array([u0r, w0r])


def uav_command(state: SystemState, point_velocity, q: np.ndarray, q_ref_dot: np.ndarray,
                heading: float, heading_rate: float, memory,
                P: ControllerParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step 8: the UAV follows the formation point and holds the shape (rows 4-6 of eq. (13)).

    Args:
        state: measured state.
        point_velocity: (2,) m/s, world: the formation point's velocity reference.
        q: (6,) measured formation variables.
        q_ref_dot: (6,) eq. (9)'s reference rates.
        heading: rad, world: the element the UAV's yaw follows.
        heading_rate: its measured rate, rad/s.
        memory: the last period's memory (``uav_ref`` and ``started``).
        P: parameters.

    Returns:
        (world reference (4,), body reference u_ref^k (4,), command (4,)).
    """
    Ts = P.sample_time
    Jinv = formation.inverse_jacobian(q)
    v_uav = np.array([point_velocity[0], point_velocity[1], q_ref_dot[2]]) + \
        Jinv[3:, 3:] @ q_ref_dot[3:]
    u_state = state.uav
    yaw_err = float(formation.wrap_angle(heading - u_state.yaw))
    yaw_rate_ref = heading_rate + P.uav.yaw_gain * yaw_err
    uav_world = np.array([*v_uav, yaw_rate_ref])
    uk = formation.world_to_body_yaw(uav_world, u_state.yaw)
    if P.ablation.dynamic_compensation:
        uk_dot = (uk - np.asarray(memory.uav_ref)) / Ts if memory.started else np.zeros_like(uk)
        vel_w = np.array([*u_state.vel, u_state.yaw_rate])
        uav_cmd = compensation.uav_compensation(uk, uk_dot, vel_w, u_state.yaw,
                                                np.asarray(P.uav.Kd), P.bebop)
    else:
        uav_cmd = uk
    return uav_world, uk, np.asarray(uav_cmd, float)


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
    Ve = P.path_speed if speed is None else speed
    path = cfg.path if path is None else path
    m = state.marv
    psi = np.asarray(m.psi, float)
    gamma = chain.hitch_angles(psi)

    # 1. Chain and PoI, eqs. (1)-(3).
    px, py = chain.poi_of(m.x0, m.y0, psi, geom)

    # 2. Path point, q_d and q, eq. (10) and q = f(x).
    cp = path.closest(px, py, memory.path_s)
    q_d, qd_dot, q, q_t = formation.errors(cp, Ve, px, py, state.uav.pos, P.shape)

    # 3. Gain adjustment, eqs. (31)-(33).
    K1f = np.asarray(P.formation.K1f, float)
    K2f = np.asarray(P.formation.K2f, float)
    ku, kw = P.pioneer_gains.ku, P.pioneer_gains.kw
    triggered = P.ablation.gain_adjustment and memory.started and \
        gain_adjust.adjustment_triggered(memory.kin_ref[1], m.psi_rate, P.gain_adjustment)
    g = gain_adjust.adjust_gains(K1f[:3], ku, kw, memory.w_last_ref, memory.kin_ref[1],
                                 triggered, P.gain_adjustment)
    K1f_used = np.concatenate([g.K1f_position, K1f[3:]])

    # 4. Formation law, eq. (9); PoI rows of eq. (13) are the identity.
    q_ref_dot = formation.formation_law(q_t, qd_dot, K1f_used, K2f)
    v_cap = P.avoidance.max_speed_ratio * abs(Ve)
    v_sec = q_ref_dot[:2].copy()
    nv = math.hypot(v_sec[0], v_sec[1])
    if nv > v_cap:  # v_cap > 0: the loader rejects V_e = 0 and ratios <= 0
        v_sec *= v_cap / nv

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
    u_kin, w_kin = chain.inverse_transmission(uN, wN, gamma, geom)
    u0r, w0r = float(u_kin[0]), float(w_kin[0])

    # 7. Pioneer dynamic compensation, eqs. (26)-(30).
    tractor_cmd = tractor_command(u0r, w0r, memory, m, g.ku, g.kw, P)

    # 8. UAV: follow the avoided PoI and hold the shape (rows 4-6 of eq. (13)).
    uav_world, uk, uav_cmd = uav_command(state, V, q, q_ref_dot, psi[-1], m.psi_rate[-1],
                                         memory, P)

    new_mem = ControllerMemory(cp.s, (u0r, w0r), float(wN), tuple(float(v) for v in uk),
                               side, dom, True, chain_floor, chain_dom)
    return ControllerOutput(
        commands=Commands(tractor_cmd, uav_cmd),
        q=q, q_desired=q_d, q_tilde=q_t, desired_point=np.array([cp.x, cp.y]), path_s=cp.s,
        path_error=math.hypot(cp.x - px, cp.y - py), U=U, avoidance_weight=sigma,
        avoidance_active=sigma > 0.0, gain_adjust_active=g.active,
        gains=np.array([*g.K1f_position, g.ku, g.kw]), poi_velocity_ref=np.asarray(V, float),
        trailer_ref=np.array([uN, wN]), tractor_kinematic_ref=np.array([u0r, w0r]),
        uav_velocity_ref=uav_world, memory=new_mem, chain_weight=chain_sigma,
        chain_clearance=chain_gap)
