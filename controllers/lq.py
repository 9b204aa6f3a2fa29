"""An independent reversing baseline: LQ path following of the N-trailer chain.

The paper's stack steers the PoI's velocity and maps it down the chain. This
controller instead regulates the whole chain's state about the path's
steady turn, as the truck-trailer literature does, and shares with the paper
only the chain's kinematics (``chain.forward_transmission``, eq. (5)) and the
Pioneer's dynamic compensation.

State, in the frame of the PoI's closest path point (tangent angle phi,
curvature kappa), per metre of path so that the gains do not depend on speed:

    x = (e_y, e_psi, gamma_1 .. gamma_N),   input c = w_0 / |u_0| (1/m),

with e_y the PoI's lateral error (left positive), e_psi = psi_N - phi. With
u_0 = -1 (reversing) and w_0 = c, eq. (5) gives every element's (u_i, w_i),
the PoI moves at v_p (``chain.poi_velocity``), and

    e_y_dot = v_p . n,  s_dot = v_p . t / (1 - kappa e_y),
    e_psi_dot = w_N - kappa s_dot,  gamma_i_dot = w_{i-1} - w_i.

For each curvature kappa of a grid over [-kappa_max, kappa_max]
(``params.LqDesign.curvatures``) a Newton solve finds the steady turn (x*, c*),
central differences give (A, B), and both are divided by |s_dot*| to make
them per metre. The continuous algebraic Riccati equation is solved from the
stable invariant subspace of the Hamiltonian (numpy only), K = R^-1 B^T P.
In the loop, the gains and the equilibrium are interpolated at the closest
point's curvature (gain scheduling), c = c* - K (x - x*), and |u_0| is the
equilibrium's ratio |u_0*| / |s_dot*| times the path speed, so the PoI moves
along the path at |V_e|.

This is the full-state form of the cascaded designs (hitch loops inside a
path loop): one Riccati solution places all the loops together. It has no
obstacle avoidance, and the paper's NSB layer does not apply to it: that
layer edits a PoI velocity reference, which this controller does not have.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import chain, formation, forward, interface, maneuver
from .common import (
    ControllerConfig,
    ControllerMemory,
    PathOutput,
    start_step,
    tractor_command,
    uav_command,
)
from .params import LQ_CURVATURES
from .state import Commands, SystemState


@dataclass(frozen=True)
class LqOutput(PathOutput):
    """Commands and the signals the LQ baseline computes (its fields: ``LQ_SIGNALS``).

    Attributes are those of :class:`common.PathOutput`; the LQ has no obstacle
    potential, avoidance or gain adjustment to report.
    """


LQ_SIGNALS = interface.output_signals(LqOutput)


def rates(x: np.ndarray, c: float, kappa: float, geom, u0: float = -1.0) -> np.ndarray:
    """x_dot of the chain about the path, per unit tractor speed (see the module docstring).

    Args:
        x: (N+2,) e_y (m), e_psi (rad), gamma (rad).
        c: w_0 / |u_0|, 1/m.
        kappa: path curvature at the closest point, 1/m.
        geom: chain lengths.
        u0: tractor speed, m/s (-1: reversing at unit speed).

    Returns:
        (N+2,) m/s, rad/s, rad/s.
    """
    e_y, e_psi, gamma = x[0], x[1], x[2:]
    u, w = chain.forward_transmission(u0, c * abs(u0), gamma, geom)
    vx, vy = chain.poi_velocity(u[-1], w[-1], e_psi, geom.poi_offset)
    s_dot = vx / (1.0 - kappa * e_y)
    out = np.empty_like(x)
    out[0] = vy
    out[1] = w[-1] - kappa * s_dot
    out[2:] = [w[i] - w[i + 1] for i in range(len(gamma))]
    return out


def path_speed_per_unit(x: np.ndarray, c: float, kappa: float, geom) -> float:
    """s_dot of the PoI at u_0 = -1, m/s per (m/s)."""
    u, w = chain.forward_transmission(-1.0, c, x[2:], geom)
    vx, _ = chain.poi_velocity(u[-1], w[-1], x[1], geom.poi_offset)
    return vx / (1.0 - kappa * x[0])


def equilibrium(kappa: float, geom, guess=None) -> tuple[np.ndarray, float]:
    """The steady reversing turn on curvature kappa: (x*, c*), e_y* = 0.

    Newton's method on the N+2 rates with unknowns (e_psi, gamma, c).

    Args:
        kappa: 1/m.
        geom: chain lengths.
        guess: (x, c) to start from (the straight chain by default).

    Returns:
        x* (N+2,) and c* (1/m).

    Raises:
        ValueError: no convergence (a curvature the chain cannot hold in reverse).
    """
    n = geom.n_trailers
    z = np.zeros(n + 2) if guess is None else np.array([*guess[0][1:], guess[1]])

    def res(z):
        return rates(np.array([0.0, *z[:-1]]), z[-1], kappa, geom)

    for _ in range(50):
        r = res(z)
        if np.max(np.abs(r)) < 1e-13:
            return np.array([0.0, *z[:-1]]), float(z[-1])
        J = np.column_stack([(res(z + e) - res(z - e)) / 2e-7 for e in np.eye(n + 2) * 1e-7])
        z = z - np.linalg.solve(J, r)
    if np.max(np.abs(res(z))) < 1e-10:
        return np.array([0.0, *z[:-1]]), float(z[-1])
    raise ValueError(f"no steady reversing turn found for curvature {kappa:g} 1/m")


def linearise(kappa: float, x_eq: np.ndarray, c_eq: float, geom,
              h: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) per metre of path about a steady turn (central differences).

    Returns:
        A (N+2, N+2) and B (N+2, 1), 1/m and (per unit curvature) 1/m.
    """
    n = len(x_eq)
    scale = abs(path_speed_per_unit(x_eq, c_eq, kappa, geom))
    A = np.column_stack([(rates(x_eq + e, c_eq, kappa, geom) - rates(x_eq - e, c_eq, kappa, geom))
                         / (2 * h) for e in np.eye(n) * h])
    B = ((rates(x_eq, c_eq + h, kappa, geom) - rates(x_eq, c_eq - h, kappa, geom)) / (2 * h))
    return A / scale, B[:, None] / scale


def care(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The stabilising solution P of A^T P + P A - P B R^-1 B^T P + Q = 0.

    From the Hamiltonian's stable invariant subspace: its eigenvectors with
    Re(lambda) < 0, stacked [X1; X2], give P = X2 X1^-1.

    Raises:
        ValueError: no stabilising solution: the Hamiltonian has eigenvalues on
            the imaginary axis, or (A, B) is not stabilisable.
    """
    n = A.shape[0]
    Rinv = np.linalg.inv(R)
    H = np.block([[A, -B @ Rinv @ B.T], [-Q, -A.T]])
    lam, vec = np.linalg.eig(H)
    stable = lam.real < 0
    if np.count_nonzero(stable) != n or np.min(np.abs(lam.real)) < 1e-12:
        raise ValueError("the Hamiltonian has eigenvalues on the imaginary axis")
    X = vec[:, stable]
    if np.linalg.cond(X[:n]) > 1e12:  # an unstable mode the input cannot reach
        raise ValueError("(A, B) is not stabilisable: no stabilising Riccati solution")
    P = np.real(X[n:] @ np.linalg.inv(X[:n]))
    return 0.5 * (P + P.T)


@dataclass(frozen=True)
class Schedule:
    """Gains and steady turns on a curvature grid.

    Attributes:
        kappa: (G,) 1/m, increasing.
        x_eq: (G, N+2) steady states.
        c_eq: (G,) steady curvature inputs, 1/m.
        K: (G, N+2) gains, c = c* - K (x - x*).
        speed_ratio: (G,) |u_0*| / |s_dot*|: tractor speed per unit PoI path speed.
        A: (G, N+2, N+2) per-metre state matrices (for the closed loop's eigenvalues).
        B: (G, N+2, 1) per-metre input matrices.
    """

    kappa: np.ndarray
    x_eq: np.ndarray
    c_eq: np.ndarray
    K: np.ndarray
    speed_ratio: np.ndarray
    A: np.ndarray
    B: np.ndarray

    def at(self, kappa: float) -> tuple[np.ndarray, float, np.ndarray, float]:
        """(x*, c*, K, speed ratio) linearly interpolated at kappa (clamped to the grid)."""
        k = float(np.clip(kappa, self.kappa[0], self.kappa[-1]))
        i = int(np.clip(np.searchsorted(self.kappa, k) - 1, 0, len(self.kappa) - 2))
        f = (k - self.kappa[i]) / (self.kappa[i + 1] - self.kappa[i])

        def lerp(a):
            return a[i] + f * (a[i + 1] - a[i])
        return lerp(self.x_eq), float(lerp(self.c_eq)), lerp(self.K), float(lerp(self.speed_ratio))


def schedule(geom, design, kappa_max: float) -> Schedule:
    """The gain schedule over [-kappa_max, kappa_max].

    Args:
        geom: chain lengths.
        design: a ``params.LqDesign``.
        kappa_max: 1/m, the largest path curvature scheduled.

    Raises:
        ValueError: ``design.curvatures`` not in ``params.LQ_CURVATURES``.
    """
    n = geom.n_trailers
    count = design.curvatures
    if count not in LQ_CURVATURES:
        raise ValueError(f"lq.curvatures = {count!r}: must be an odd integer in "
                         f"{LQ_CURVATURES[0]}..{LQ_CURVATURES[-1]}")
    grid = np.linspace(-kappa_max, kappa_max, count)
    Q = np.diag([design.q_lateral, design.q_heading, *([design.q_gamma] * n)])
    R = np.array([[design.r_curvature]])
    rows: dict[int, tuple] = {}
    mid = count // 2
    for order in (range(mid, count), range(mid, -1, -1)):  # continuation from the line
        guess = None
        for i in order:
            x_eq, c_eq = equilibrium(float(grid[i]), geom, guess)
            guess = (x_eq, c_eq)
            A, B = linearise(float(grid[i]), x_eq, c_eq, geom)
            K = (np.linalg.inv(R) @ B.T @ care(A, B, Q, R))[0]
            ratio = 1.0 / abs(path_speed_per_unit(x_eq, c_eq, float(grid[i]), geom))
            rows[i] = (x_eq, c_eq, K, ratio, A, B)
    cols = list(zip(*(rows[i] for i in range(count)), strict=True))
    return Schedule(grid, np.array(cols[0]), np.array(cols[1]), np.array(cols[2]),
                    np.array(cols[3]), np.array(cols[4]), np.array(cols[5]))


def reverse_step(state: SystemState, memory: ControllerMemory, cfg: ControllerConfig,
                 sched: Schedule, path=None, speed: float | None = None) -> LqOutput:
    """One period of LQ path following in reverse.

    Args:
        state: measured state.
        memory: the last period's.
        cfg: parameters and path (obstacles are ignored).
        sched: the gain schedule.
        path: the path instead of ``cfg.path``.
        speed: V_e, m/s, < 0, instead of ``cfg.params.path_speed``.
    """
    P = cfg.params
    geom = P.geometry
    start = start_step(state, memory, cfg, path, speed)
    Ve, m, psi, gamma, cp = start.speed, start.marv, start.psi, start.gamma, start.closest
    px, py = start.poi
    n_x, n_y = -math.sin(cp.phi), math.cos(cp.phi)
    x = np.array([(px - cp.x) * n_x + (py - cp.y) * n_y,
                  float(formation.wrap_angle(psi[-1] - cp.phi)), *gamma])
    x_eq, c_eq, K, ratio = sched.at(cp.kappa)
    c = c_eq - float(K @ (x - x_eq))
    u0r = -abs(Ve) * ratio
    w0r = c * abs(u0r)
    tractor_cmd = tractor_command(u0r, w0r, memory, m, P.pioneer_gains.ku, P.pioneer_gains.kw, P)

    u, w = chain.forward_transmission(u0r, w0r, gamma, geom)
    poi_v = np.array(chain.poi_velocity(u[-1], w[-1], psi[-1], geom.poi_offset))
    q_d, qd_dot, q, q_t = formation.errors(cp, Ve, px, py, state.uav.pos, P.shape,
                                           start.ground)
    q_ref_dot = formation.formation_law(q_t, qd_dot, np.asarray(P.formation.K1f, float),
                                        np.asarray(P.formation.K2f, float))
    uav_world, uk, uav_cmd = uav_command(state, poi_v, q, q_ref_dot, psi[-1], m.psi_rate[-1],
                                         memory, P)
    new_mem = ControllerMemory(cp.s, (u0r, w0r), float(w[-1]), tuple(float(v) for v in uk),
                               0, -1, True)
    return LqOutput(Commands(tractor_cmd, uav_cmd), q, q_d, q_t, np.array([cp.x, cp.y]), cp.s,
                    math.hypot(cp.x - px, cp.y - py), poi_v, np.array([u[-1], w[-1]]),
                    np.array([u0r, w0r]), uav_world, new_mem)


class LqController:
    """LQ path following in reverse (this module); the forward law drives forward legs."""

    name = "lq"
    signals = LQ_SIGNALS

    def __init__(self):
        self._key = None
        self._schedule = None

    def schedule_for(self, config: ControllerConfig) -> Schedule:
        """The gain schedule of a configuration (computed once per parameter set)."""
        P = config.params
        if self._key is not P:
            self._schedule = schedule(P.geometry, P.lq, config.curvature_limit)
            self._key = P
        return self._schedule

    def reset(self, config: ControllerConfig):
        """The first memory; computes the gain schedule."""
        self.schedule_for(config)
        return maneuver.first_memory(config, ControllerMemory(path_s=config.start_s))

    def step(self, state: SystemState, memory, config: ControllerConfig):
        """One period."""
        sched = self.schedule_for(config)

        def backward(state, memory, cfg, path=None, speed=None):
            return reverse_step(state, memory, cfg, sched, path, speed)

        return maneuver.step(state, memory, config, backward, forward.step)
