"""The environments' observation: a flat vector with a documented layout.

Everything is measured (the sensing layer's output, so its noise, delay and
drops apply) and expressed in the *travel frame*: origin at the PoI, x along
the last trailer's heading turned the way the MARV travels along the path
(backwards when V_e < 0), y to its left. Obstacles are the ones the
controller believes in (``sensing.believed_obstacles``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from marv_mujoco.controllers import ControllerConfig, chain, formation
from marv_mujoco.controllers.state import SystemState


@dataclass(frozen=True)
class Field:
    """One named block of the observation vector.

    Attributes:
        name: key of the block (``ObservationSpec.slices``).
        size: number of entries.
        unit: SI unit of the entries.
        meaning: what they are.
    """

    name: str
    size: int
    unit: str
    meaning: str


MAX_OBSERVED_OBSTACLES = 1000  # the observation's obstacle slots, as the map's tracks


@dataclass(frozen=True)
class ObservationSpec:
    """What the observation holds beyond the fixed blocks.

    Attributes:
        n_trailers: N of the chain.
        lookahead: m of arc length ahead of the PoI's closest path point, in
            the direction of travel, of each path point observed.
        n_obstacles: how many of the nearest believed obstacles are observed.
    """

    n_trailers: int
    lookahead: tuple[float, ...] = (0.25, 0.5, 1.0)
    n_obstacles: int = 2

    def __post_init__(self):
        def whole(v) -> bool:
            return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))

        if not whole(self.n_trailers) or self.n_trailers < 1:
            raise ValueError(f"observation: n_trailers = {self.n_trailers!r} must be an "
                             "integer >= 1")
        if not whole(self.n_obstacles) or not 0 <= self.n_obstacles <= MAX_OBSERVED_OBSTACLES:
            raise ValueError(f"observation: n_obstacles = {self.n_obstacles!r} must be an "
                             f"integer in 0..{MAX_OBSERVED_OBSTACLES}")
        ok = isinstance(self.lookahead, (tuple, list)) and all(
            isinstance(d, (int, float, np.number)) and not isinstance(d, (bool, np.bool_))
            and math.isfinite(d) and d > 0 for d in self.lookahead)
        if not ok:
            raise ValueError(f"observation: lookahead = {self.lookahead!r} must be a tuple of "
                             "finite arc lengths > 0 m")

    @functools.cached_property
    def fields(self) -> tuple[Field, ...]:
        """The blocks, in order."""
        n = self.n_trailers
        return (
            Field("path_lateral_error", 1, "m",
                  "signed distance of the PoI from its closest path point, + to the "
                  "left of the direction of travel"),
            Field("heading_error", 2, "1",
                  "(cos, sin) of the travel frame's heading minus the path's direction "
                  "of travel at the closest point"),
            Field("gamma", n, "rad", "hitch angles gamma_1..gamma_N (eq. 4)"),
            Field("tractor_velocity", 2, "m/s, rad/s", "tractor (u_0, w_0)"),
            Field("heading_rates", n + 1, "rad/s", "psi_0..psi_N rates, tractor first"),
            Field("path_ahead", 2 * len(self.lookahead), "m",
                  f"(x, y) in the travel frame of the path points {self.lookahead} m "
                  "ahead along the path"),
            Field("obstacles", 4 * self.n_obstacles, "m, m, m, 1",
                  "per nearest obstacle (by surface distance): (x, y) of its centre in "
                  "the travel frame, radius, 1 if present (all 0 if not)"),
            Field("uav_position_error", 3, "m",
                  "UAV minus its formation point (the desired shape about the PoI, "
                  "above the ground under the PoI), travel frame, z up"),
            Field("uav_velocity", 3, "m/s", "UAV velocity, travel frame, z up"),
            Field("uav_yaw_error", 1, "rad", "last trailer heading minus UAV yaw, wrapped"),
        )

    @functools.cached_property
    def size(self) -> int:
        """Length of the vector."""
        return sum(f.size for f in self.fields)

    @functools.cached_property
    def slices(self) -> dict[str, slice]:
        """Block name -> its slice of the vector."""
        out, i = {}, 0
        for f in self.fields:
            out[f.name] = slice(i, i + f.size)
            i += f.size
        return out


def _along(path, s: float, ds: float) -> float:
    """Arc length ds past s, wrapped on a closed path, clamped on an open one."""
    if path.closed:
        return s + ds
    return min(max(s + ds, 0.0), path.length)


def observe(state: SystemState, cfg: ControllerConfig, spec: ObservationSpec,
            hint: float | None) -> tuple[np.ndarray, float]:
    """The observation of a measured state.

    Args:
        state: what the sensing layer measured.
        cfg: the controller's parameters, path and believed obstacles.
        spec: the layout.
        hint: arc length of the last closest point, m (search hint).

    Returns:
        (the vector, float64, length ``spec.size``; the closest point's arc length, m).
    """
    P = cfg.params
    m = state.marv
    psi = np.asarray(m.psi, float)
    px, py = chain.poi_of(m.x0, m.y0, psi, P.geometry)
    cp = cfg.path.closest(px, py, hint)
    sign = 1.0 if P.path_speed > 0 else -1.0
    turn = 0.0 if sign > 0 else math.pi
    travel = float(psi[-1]) + turn
    c, s = math.cos(travel), math.sin(travel)
    phi_travel = cp.phi + turn
    vec = [-math.sin(phi_travel) * (px - cp.x) + math.cos(phi_travel) * (py - cp.y)]
    dh = travel - phi_travel
    vec += [math.cos(dh), math.sin(dh), *chain.hitch_angles(psi), m.u0, m.w0, *m.psi_rate]
    for d in spec.lookahead:
        pt = cfg.path.at(_along(cfg.path, cp.s, sign * d))
        dx, dy = pt.x - px, pt.y - py
        vec += [c * dx + s * dy, -s * dx + c * dy]
    obs = cfg.obstacles
    near = sorted(range(len(obs)), key=lambda j: math.hypot(obs[j].x - px, obs[j].y - py)
                  - obs[j].radius)[:spec.n_obstacles]  # sorted() is stable
    for j in near:
        dx, dy = obs[j].x - px, obs[j].y - py
        vec += [c * dx + s * dy, -s * dx + c * dy, obs[j].radius, 1.0]
    vec += [0.0] * (4 * (spec.n_obstacles - len(near)))
    sh = P.shape
    al, rho = phi_travel + sh.alpha_offset, sh.rho
    u = state.uav
    ex = u.pos[0] - (px + rho * math.cos(al) * math.cos(sh.beta))
    ey = u.pos[1] - (py + rho * math.sin(al) * math.cos(sh.beta))
    vx, vy = u.vel[0], u.vel[1]
    yaw_err = float(formation.wrap_angle(psi[-1] - u.yaw))
    # z_f is the ground under the PoI (0 on the flat floor), as the formation law's.
    vec += [c * ex + s * ey, -s * ex + c * ey, u.pos[2] - (m.poi_z + rho * math.sin(sh.beta)),
            c * vx + s * vy, -s * vx + c * vy, u.vel[2], yaw_err]
    return np.array(vec, float), cp.s


@dataclass(frozen=True)
class BatchState:
    """The measured state of B systems, one row each (``SystemState``'s fields as arrays).

    Attributes:
        x0: (B,) tractor axle x, m.
        y0: (B,) tractor axle y, m.
        psi: (B, N+1) headings, rad.
        u0: (B,) m/s.
        w0: (B,) rad/s.
        psi_rate: (B, N+1) rad/s.
        poi: (B, 2) the PoI, m (eqs. (1)-(2) of the row's chain).
        uav_pos: (B, 3) m.
        uav_vel: (B, 3) m/s.
        uav_yaw: (B,) rad.
    """

    x0: np.ndarray
    y0: np.ndarray
    psi: np.ndarray
    u0: np.ndarray
    w0: np.ndarray
    psi_rate: np.ndarray
    poi: np.ndarray
    uav_pos: np.ndarray
    uav_vel: np.ndarray
    uav_yaw: np.ndarray


def observe_batch(st: BatchState, cfg: ControllerConfig, obstacles: np.ndarray,
                  spec: ObservationSpec, hint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``observe`` for B rows at once, operation for operation.

    Args:
        st: the rows' measured states.
        cfg: parameters and path (its obstacles are ignored).
        obstacles: (B, M, 3) each row's believed obstacles (x, y, radius), m.
        spec: the layout.
        hint: (B,) arc lengths of the last closest points, m.

    Returns:
        ((B, spec.size) observations, (B,) closest points' arc lengths).
    """
    P = cfg.params
    path = cfg.path
    B = len(st.x0)
    px, py = st.poi[:, 0], st.poi[:, 1]
    cp = path.closest_batch(px, py, hint)
    sign = 1.0 if P.path_speed > 0 else -1.0
    turn = 0.0 if sign > 0 else math.pi
    travel = st.psi[:, -1] + turn
    c, s = np.cos(travel), np.sin(travel)
    phi_travel = cp.phi + turn

    def frame(dx, dy):
        return c * dx + s * dy, -s * dx + c * dy

    out = np.empty((B, spec.size))
    sl = spec.slices
    out[:, sl["path_lateral_error"]] = (-np.sin(phi_travel) * (px - cp.x)
                                        + np.cos(phi_travel) * (py - cp.y))[:, None]
    dh = travel - phi_travel
    out[:, sl["heading_error"]] = np.stack([np.cos(dh), np.sin(dh)], axis=1)
    out[:, sl["gamma"]] = chain.hitch_angles_batch(st.psi)
    out[:, sl["tractor_velocity"]] = np.stack([st.u0, st.w0], axis=1)
    out[:, sl["heading_rates"]] = st.psi_rate
    ahead = []
    for d in spec.lookahead:
        target = cp.s + sign * d
        if not path.closed:
            target = np.minimum(np.maximum(target, 0.0), path.length)
        pt = path.at_batch(target)
        ahead.extend(frame(pt.x - px, pt.y - py))
    out[:, sl["path_ahead"]] = np.stack(ahead, axis=1)
    ob = np.zeros((B, spec.n_obstacles, 4))
    if spec.n_obstacles and obstacles.shape[1]:
        dx, dy = obstacles[..., 0] - px[:, None], obstacles[..., 1] - py[:, None]
        order = np.argsort(np.hypot(dx, dy) - obstacles[..., 2], axis=1,
                           kind="stable")[:, :spec.n_obstacles]
        rows = np.arange(B)[:, None]
        cc, ss = c[:, None], s[:, None]
        ddx, ddy = dx[rows, order], dy[rows, order]
        k = order.shape[1]
        ob[:, :k, 0] = cc * ddx + ss * ddy
        ob[:, :k, 1] = -ss * ddx + cc * ddy
        ob[:, :k, 2] = obstacles[rows, order, 2]
        ob[:, :k, 3] = 1.0
    out[:, sl["obstacles"]] = ob.reshape(B, -1)
    al = phi_travel + P.shape.alpha_offset
    rho, be = P.shape.rho, P.shape.beta
    target = np.stack([px + rho * np.cos(al) * math.cos(be), py + rho * np.sin(al) * math.cos(be),
                       np.full(B, 0.0 + rho * math.sin(be))], axis=1)
    err = st.uav_pos - target
    out[:, sl["uav_position_error"]] = np.stack([*frame(err[:, 0], err[:, 1]), err[:, 2]], axis=1)
    v = st.uav_vel
    out[:, sl["uav_velocity"]] = np.stack([*frame(v[:, 0], v[:, 1]), v[:, 2]], axis=1)
    out[:, sl["uav_yaw_error"]] = formation.wrap_angle(st.psi[:, -1] - st.uav_yaw)[:, None]
    return out, cp.s
