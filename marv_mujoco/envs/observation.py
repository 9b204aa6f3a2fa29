"""The environments' observation: a flat vector with a documented layout.

Everything is measured (the sensing layer's output, so its noise, delay and
drops apply) and expressed in the *travel frame*: origin at the PoI, x along
the last trailer's heading turned the way the MARV travels along the path
(backwards when V_e < 0), y to its left. Obstacles are the ones the
controller believes in (``sensing.believed_obstacles``).
"""

from __future__ import annotations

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
        if self.n_obstacles < 0 or any(not d > 0 for d in self.lookahead):
            raise ValueError(f"observation: n_obstacles = {self.n_obstacles} must be >= 0 and "
                             f"lookahead = {self.lookahead} must be > 0 m")

    @property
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
                  "UAV minus its formation point (the desired shape about the PoI), "
                  "travel frame, z up"),
            Field("uav_velocity", 3, "m/s", "UAV velocity, travel frame, z up"),
            Field("uav_yaw_error", 1, "rad", "last trailer heading minus UAV yaw, wrapped"),
        )

    @property
    def size(self) -> int:
        """Length of the vector."""
        return sum(f.size for f in self.fields)

    @property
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
    travel = psi[-1] + (0.0 if sign > 0 else math.pi)
    c, s = math.cos(travel), math.sin(travel)
    phi_travel = cp.phi + (0.0 if sign > 0 else math.pi)

    def frame(dx: float, dy: float) -> tuple[float, float]:
        return c * dx + s * dy, -s * dx + c * dy

    lateral = -math.sin(phi_travel) * (px - cp.x) + math.cos(phi_travel) * (py - cp.y)
    dh = travel - phi_travel
    ahead = []
    for d in spec.lookahead:
        pt = cfg.path.at(_along(cfg.path, cp.s, sign * d))
        ahead.extend(frame(pt.x - px, pt.y - py))
    obstacles = np.zeros((spec.n_obstacles, 4))
    if spec.n_obstacles and cfg.obstacles:
        gaps = [math.hypot(o.x - px, o.y - py) - o.radius for o in cfg.obstacles]
        for row, j in enumerate(np.argsort(gaps, kind="stable")[:spec.n_obstacles]):
            o = cfg.obstacles[j]
            obstacles[row] = (*frame(o.x - px, o.y - py), o.radius, 1.0)
    q_d = formation.desired_formation(cp.x, cp.y, cp.phi, P.path_speed, P.shape)
    target = formation.inverse_transform(np.array([px, py, 0.0, *q_d[3:]]))[3:]
    u = state.uav
    err = np.asarray(u.pos, float) - target
    vel = np.asarray(u.vel, float)
    vec = np.concatenate([
        [lateral, math.cos(dh), math.sin(dh)], chain.hitch_angles(psi), [m.u0, m.w0],
        np.asarray(m.psi_rate, float), ahead, obstacles.ravel(),
        [*frame(err[0], err[1]), err[2]], [*frame(vel[0], vel[1]), vel[2]],
        [float(formation.wrap_angle(psi[-1] - u.yaw))]])
    return vec, cp.s
