"""What the control laws share: configuration, memory, output, a period's start and end.

The paper's stack (``stack``), the forward law (``forward``) and the LQ baseline
(``lq``) each start a period from the same measured quantities
(:func:`start_step`) and end it by compensating the tractor's kinematic
reference (:func:`tractor_command`, eqs. (26)-(30)) and flying the UAV to its
formation point (:func:`uav_command`, rows 4-6 of eq. (13) and eq. (34)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import chain, compensation, formation
from .params import ControllerParams, Obstacle
from .state import Commands, MarvState, SystemState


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
class PathOutput:
    """Commands and the signals every law here computes (the LQ baseline's whole output).

    Attributes:
        commands: what the robots receive.
        q: (6,) measured formation variables.
        q_desired: (6,) q_d.
        q_tilde: (6,) q_d - q, angles wrapped.
        desired_point: (2,) path point used as (x_fd, y_fd), m.
        path_s: its arc length, m.
        path_error: distance from the PoI to the path, m.
        poi_velocity_ref: (2,) PoI velocity reference, m/s, world (after avoidance,
            where the law avoids).
        trailer_ref: (2,) (u_Nref, w_Nref) of the last trailer.
        tractor_kinematic_ref: (2,) (u_0ref, w_0ref) before compensation.
        uav_velocity_ref: (4,) UAV world (vx, vy, vz, yaw rate) reference.
        memory: memory for the next step.
    """

    commands: Commands
    q: np.ndarray
    q_desired: np.ndarray
    q_tilde: np.ndarray
    desired_point: np.ndarray
    path_s: float
    path_error: float
    poi_velocity_ref: np.ndarray
    trailer_ref: np.ndarray
    tractor_kinematic_ref: np.ndarray
    uav_velocity_ref: np.ndarray
    memory: ControllerMemory = field(repr=False)


@dataclass(frozen=True)
class ControllerOutput(PathOutput):
    """Commands and the intermediate signals worth logging: the paper stack's and forward law's.

    Attributes (beyond :class:`PathOutput`'s):
        U: (M,) potential of every obstacle.
        avoidance_weight: sigma of the dominant obstacle.
        avoidance_active: sigma > 0.
        gain_adjust_active: eqs. (31)-(33) in force.
        gains: (5,) K_1f (x, y, z), k_u, k_w in use.
        chain_weight: activation weight of the chain task (0 with ``elements = "poi"``).
        chain_clearance: m, the smallest footprint-to-surface distance the chain
            task saw (inf when no element was in range or with ``"poi"``).
    """

    U: np.ndarray = field(kw_only=True)
    avoidance_weight: float = field(kw_only=True)
    avoidance_active: bool = field(kw_only=True)
    gain_adjust_active: bool = field(kw_only=True)
    gains: np.ndarray = field(kw_only=True)
    chain_weight: float = 0.0
    chain_clearance: float = math.inf


@dataclass(frozen=True)
class StepStart:
    """The measured quantities a control period starts from.

    Attributes:
        speed: V_e, m/s: the speed profile's, else ``params.path_speed``.
        marv: the measured ``MarvState``.
        psi: (N+1,) headings, rad, world, tractor first.
        gamma: (N,) hitch angles, rad, eq. (3).
        poi: (x, y) of the PoI, m, world, eqs. (1)-(2).
        closest: the path's closest point to the law's reference element (the
            PoI, or the tractor's axle midpoint), from the last period's hint.
        ground: m, world: the terrain's height under that reference element
            (``MarvState.poi_z`` or ``z0``), the formation's z_f.
    """

    speed: float
    marv: MarvState
    psi: np.ndarray
    gamma: np.ndarray
    poi: tuple[float, float]
    closest: object
    ground: float = 0.0


def start_step(state: SystemState, memory: ControllerMemory, cfg: ControllerConfig,
               path=None, speed: float | None = None, from_axle: bool = False) -> StepStart:
    """The start of a period: chain, PoI and closest path point (steps 1-2 of ``stack``).

    Args:
        state: measured state (world frame, SI, rad).
        memory: the last period's (its ``path_s`` is the closest point's search hint).
        cfg: parameters and path.
        path: the path to follow instead of ``cfg.path`` (a leg of a manoeuvre).
        speed: V_e, m/s, instead of ``cfg.params.path_speed`` (a speed profile).
        from_axle: the closest point to the tractor's axle midpoint (driving
            forward) instead of the PoI's (reversing).

    Returns:
        The period's :class:`StepStart`.
    """
    path = cfg.path if path is None else path
    m = state.marv
    psi = np.asarray(m.psi, float)
    poi = chain.poi_of(m.x0, m.y0, psi, cfg.params.geometry)
    x, y = (m.x0, m.y0) if from_axle else poi
    return StepStart(cfg.params.path_speed if speed is None else speed, m, psi,
                     chain.hitch_angles(psi), poi, path.closest(x, y, memory.path_s),
                     m.z0 if from_axle else m.poi_z)


def capped(v, cap: float) -> np.ndarray:
    """A copy of the (2,) velocity `v`, scaled down to length `cap` where it is longer.

    Args:
        v: (2,) m/s, world.
        cap: m/s, > 0 (``avoidance.max_speed_ratio`` |V_e|; the loader rejects
            V_e = 0 and ratios <= 0).
    """
    v = np.array(v, float)
    n = math.hypot(v[0], v[1])
    if n > cap:
        v *= cap / n
    return v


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
    v_uav = np.array([point_velocity[0], point_velocity[1], q_ref_dot[2]]) + \
        formation.shape_jacobian(q) @ q_ref_dot[3:]
    u_state = state.uav
    yaw_err = float(formation.wrap_angle(heading - u_state.yaw))
    yaw_rate_ref = heading_rate + P.uav.yaw_gain * yaw_err
    uav_world = np.array([*v_uav.tolist(), yaw_rate_ref])
    uk = formation.world_to_body_yaw(uav_world, u_state.yaw)
    if P.ablation.dynamic_compensation:
        # Plain floats, element by element as numpy would: four numbers every period.
        uk_dot = [(a - b) / Ts for a, b in zip(uk.tolist(), memory.uav_ref, strict=True)] \
            if memory.started else [0.0] * 4
        vel_w = [*map(float, u_state.vel), float(u_state.yaw_rate)]
        uav_cmd = compensation.uav_compensation(uk, uk_dot, vel_w, u_state.yaw,
                                                P.uav.Kd, P.bebop)
    else:
        uav_cmd = uk
    return uav_world, uk, np.asarray(uav_cmd, float)
