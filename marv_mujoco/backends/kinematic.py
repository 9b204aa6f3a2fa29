"""The paper's own simulation: exact chain kinematics plus identified dynamics.

State (flat, for speed): tractor axle (x0, y0), headings psi_0..psi_N, tractor
(u0, w0) of eq. (6), UAV position (x, y, z), yaw, and world velocity
(vx, vy, vz, yaw rate) of eq. (8). Trailers have no state of their own beyond
their heading: their axles follow from eq. (2) and their rates from the
corrected eq. (5), so no axle can slip sideways. Integration is classical RK4
with a fixed step under a zero-order-hold command.

On a terrain (a ``terrain.Surface`` other than the flat floor) the same state
moves on the surface as ``kinematic_terrain`` derives it (u0 along the
surface, w0 about its normal, the chain planar in the ground plane), in
Python; on the flat floor the kernels below run unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from marv_mujoco.controllers import chain, footprints
from marv_mujoco.controllers.params import BebopModel, MarvGeometry, Obstacle, PioneerModel
from marv_mujoco.controllers.state import Commands, MarvState, SystemState, UavState
from marv_mujoco.terrain import obstacle_top

from . import kinematic_terrain, rk4_kernel
from .base import BackendDivergedError, Contact, Pose3D, flat_pose3d


@dataclass(frozen=True)
class Bodies:
    """What the ideal backend's contact check knows of the bodies and the obstacles.

    Attributes:
        obstacles: the true obstacles.
        hull: the chain's collision hull, (element, rear, front, half_width)
            rectangles, m, each about its element's axle midpoint, element 0 the
            tractor (``models.robots.chain_hull``).
        uav_footprint: (rear, front, half_width) of the UAV's hull about its centre, m.
        uav_half_height: m, half the UAV hull's height.
        hull_arrays: the hull as the contact checks read it, derived from `hull`.
    """

    obstacles: tuple[Obstacle, ...] = ()
    hull: tuple[tuple[int, float, float, float], ...] = ()
    uav_footprint: tuple[float, float, float] = (0.0, 0.0, 0.0)
    uav_half_height: float = 0.0
    hull_arrays: chain.Hull = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "hull_arrays", chain.Hull(self.hull))


def chain_reach(geometry: MarvGeometry, bodies: Bodies) -> float:
    """No part of the chain lies farther than this from the tractor's axle, m.

    A cheap first test before the hull in the contact checks.
    """
    return sum(geometry.hitch_offsets) + sum(geometry.trailer_lengths) + \
        float(bodies.hull_arrays.reach.max(initial=0.0))


class KinematicBackend:
    """Ideal kinematics plus the identified Pioneer and Bebop models.

    Args:
        geometry: chain lengths.
        pioneer: theta of eq. (7).
        bebop: K1..K8 of Table 1.
        tractor_pose: (x0, y0, psi0) initial tractor axle pose, m, rad.
        gamma: (N,) initial hitch angles, rad.
        uav_pos: (3,) initial UAV position, m.
        uav_yaw: initial UAV yaw, rad.
        dt: RK4 step, s (at most 0.01).
        bodies: the hull and obstacles of the contact check (none by default).
        surface: the ground (a ``terrain.Surface``); None or a flat one: the floor z = 0.
        stance: the wheels' track and the caster, for ``pose3d`` on a terrain
            (``kinematic_terrain.Stance``; needed with a surface that is not flat).
    """

    name = "kinematic"

    def __init__(self, geometry: MarvGeometry, pioneer: PioneerModel, bebop: BebopModel,
                 tractor_pose, gamma, uav_pos, uav_yaw: float, dt: float = 0.01,
                 bodies: Bodies = Bodies(), surface=None,
                 stance: kinematic_terrain.Stance | None = None):
        if not 0.0 < dt <= 0.01:
            raise ValueError(f"dt must be in (0, 0.01] s, got {dt}")
        self.surface = None if surface is None or surface.spec.flat else surface
        if self.surface is not None and stance is None:
            raise ValueError("a kinematic backend on a terrain needs the stance (tracks, caster)")
        self.stance = stance
        self.geom = geometry
        self.dt = dt
        self.bodies = bodies
        self._reach = chain_reach(geometry, bodies)
        self._tops = tuple(obstacle_top(self.surface, o.x, o.y, o.height) for o in bodies.obstacles)
        self._radii = tuple(footprints.bounding_radius(o) for o in bodies.obstacles)
        hull = bodies.hull_arrays
        self._element_reach = tuple(float(hull.reach[hull.element == e].max(initial=-math.inf))
                                    for e in range(geometry.n_trailers + 1))
        self.t = 0.0
        n = geometry.n_trailers
        self._n = n
        psi = chain.headings(float(tractor_pose[2]), [float(g) for g in gamma]).tolist()
        self.x = [float(tractor_pose[0]), float(tractor_pose[1]), *psi, 0.0, 0.0,
                  *[float(v) for v in uav_pos], float(uav_yaw), 0.0, 0.0, 0.0, 0.0]
        self._links = tuple(zip(geometry.hitch_offsets, geometry.trailer_lengths, strict=True))
        self._th = pioneer.theta
        self._ku = bebop.Ku
        self._kv = bebop.Kv

    def _rates(self, x):
        """Heading rates of every element, corrected eq. (5) forward."""
        n = self._n
        if self.surface is not None:
            return kinematic_terrain.heading_rates(x, n, self._links, self.surface)
        return chain.heading_rates(x[n + 3], x[n + 4], x[2:3 + n], self._links)

    def _coefficients(self, cmd) -> tuple:
        """What ``_derivative`` reads besides the state, constant over a held period."""
        t1, t2, t3, t4, t5, t6 = self._th
        ku = self._ku
        return (self._links, t1, t2, t3, t4, -t5, t6, cmd[0], cmd[1], ku[0] * cmd[2],
                ku[1] * cmd[3], ku[2] * cmd[4], ku[3] * cmd[5], *self._kv)

    def advance(self, commands: Commands, duration: float) -> None:
        """Integrate `duration` seconds with RK4 under the held commands."""
        cmd = (float(commands.tractor[0]), float(commands.tractor[1]),
               *[float(v) for v in commands.uav])
        steps = max(1, round(duration / self.dt))
        k, h = self._coefficients(cmd), duration / steps
        small = self._n < rk4_kernel.MAX_ELEMENTS
        if self.surface is not None:
            c_rk4 = rk4_kernel.load_terrain(kinematic_terrain.rk4) if small else None
            kernel = None if c_rk4 is None else partial(c_rk4, surface=self.surface)
            rk4 = partial(kinematic_terrain.rk4, surface=self.surface)
        else:
            kernel = rk4_kernel.load(_rk4) if small else None
            rk4 = _rk4
        x = kernel(self.x, self._n, k, steps, h) if kernel is not None else None
        if x is None or not all(map(math.isfinite, x)):  # Python says how it blew up
            try:
                x = rk4(self.x, self._n, k, steps, h)
            except (ValueError, OverflowError):  # math.cos(inf) and the like
                raise BackendDivergedError(f"state overflowed within t = {self.t:.2f} .. "
                                           f"{self.t + duration:.2f} s") from None
            if not all(map(math.isfinite, x)):
                raise BackendDivergedError(f"non-finite state at t = {self.t + duration:.2f} s")
        self.x = x
        self.t += duration

    def observe(self) -> SystemState:
        """Exact state at the current time."""
        x, n = self.x, self._n
        psi = np.array(x[2:3 + n])
        k = n + 5
        marv = MarvState(x[0], x[1], psi, x[n + 3], x[n + 4], np.array(self._rates(x)))
        uav = UavState(np.array(x[k:k + 3]), np.array(x[k + 4:k + 7]), x[k + 3], x[k + 7])
        return SystemState(self.t, marv, uav)

    def extra_log(self) -> dict[str, np.ndarray]:
        """The ideal backend has nothing beyond the common schema."""
        return {}

    def pose3d(self) -> Pose3D:
        """The chain standing on the surface (``kinematic_terrain.pose3d``); flat: all zero."""
        if self.surface is None:
            return flat_pose3d(self._n + 1)
        x = self.x
        return kinematic_terrain.pose3d(x[0], x[1], x[2:3 + self._n], self.geom, self.stance,
                                        self.surface)

    def obstacle_contacts(self) -> tuple[Contact, ...]:
        """Hull rectangles overlapping an obstacle's disc (the UAV: below its top, too).

        The ideal backend has no bodies to collide; it reports a contact where a
        rectangle of an element's collision hull (``Bodies``) reaches into an
        obstacle, one per element.
        """
        b = self.bodies
        x, n, k = self.x, self._n, self._n + 5
        near = [j for j, o in enumerate(b.obstacles)
                if math.hypot(o.x - x[0], o.y - x[1]) < self._reach + self._radii[j]]
        low = [j for j, top in enumerate(self._tops) if x[k + 2] - b.uav_half_height < top]
        if not (near or low):
            return ()
        psi = x[2:3 + n]
        centres = chain.axle_list(x[0], x[1], psi, self.geom)
        axles = None  # the hull's array, built only for an obstacle within reach
        names = ["tractor", *(f"trailer {i}" for i in range(1, n + 1))]
        out = []
        for j in near:
            o, r = b.obstacles[j], self._radii[j]
            # An element's rectangles lie within its reach of its axle midpoint: an
            # obstacle beyond every element's reach (with a margin for rounding) touches none.
            if all(math.hypot(o.x - cx, o.y - cy) >= er + r + 1e-9
                   for (cx, cy), er in zip(centres, self._element_reach, strict=True)):
                continue
            axles = np.array(centres) if axles is None else axles
            if o.is_box:  # rectangle against rectangle: overlapping, not touching
                inside = footprints.hull_box_gaps(b.hull_arrays, axles, psi, o) < 0.0
            else:
                inside = b.hull_arrays.distances(axles, psi, (o.x, o.y)) < o.radius
            hit = sorted({int(e) for e in b.hull_arrays.element[inside]})
            out += [Contact(j, names[i]) for i in hit]
        for j in low:
            o = b.obstacles[j]
            if o.is_box:
                uav = footprints.rect_corners(np.array([x[k:k + 2]]), np.array([x[k + 3]]),
                                              np.array([b.uav_footprint]))[0]
                touch = float(footprints.polygon_gap(uav, footprints.box_corners(o))) < 0.0
            else:
                touch = chain.footprint_distances([x[k:k + 2]], [x[k + 3]], [b.uav_footprint],
                                                  (o.x, o.y))[0] < o.radius
            if touch:
                out.append(Contact(j, "uav", "uav"))
        return tuple(sorted(out, key=lambda c: c.obstacle))


def _stage_rates(u: float, psi: list, d: list, a: float, w: float, links: tuple,
                 cos=math.cos, sin=math.sin) -> tuple[float, float, list]:
    """The rates of eq. (6)'s positions and eq. (8)'s headings at one RK4 stage.

    The stage headings are built as the textbook RK4 builds them (psi_i + a d_i,
    element by element), and their rates are ``chain.heading_rates``'.

    Args:
        u: the stage's tractor u0 of eq. (6), m/s.
        psi: headings psi_0..psi_N at the step's start, rad.
        d: their rates at the previous stage, rad/s.
        a: the stage's fraction of the step times the step, s (h/2 or h).
        w: the stage's tractor w0 of eq. (6), rad/s.
        links: ``KinematicBackend._links``.
        cos: math.cos, bound here so that the hot loop looks it up locally.
        sin: math.sin, likewise.

    Returns:
        (x0', y0', [psi_0'..psi_N']).
    """
    staged = [p + a * dp for p, dp in zip(psi, d, strict=True)]
    p0 = staged[0]
    return u * cos(p0), u * sin(p0), chain.heading_rates(u, w, staged, links)


def _rk4(x: list, n: int, k: tuple, steps: int, h: float) -> list:
    """`steps` classical RK4 steps of h seconds from the flat state x; the new state.

    The arithmetic is the textbook RK4's, component by component, as
    ``BatchKinematics.advance`` repeats it (a + h/2 k1, ..., a + h/6 (k1 + 2 k2 +
    2 k3 + k4)), on plain floats held in locals: no stage state is built for
    the positions, whose stage values no rate reads, and the rates of eqs. (6)
    and (8) are written out in place (the chain's through ``_stage_rates``).
    """
    links, t1, t2, t3, t4, nt5, t6, c0, c1, bx, by, bz, br, kv0, kv1, kv2, kv3 = k
    cos, sin, rates, stage = math.cos, math.sin, chain.heading_rates, _stage_rates
    half, sixth = 0.5 * h, h / 6.0
    X, Y = x[0], x[1]
    psi = x[2:3 + n]
    u, w = x[n + 3], x[n + 4]
    px, py, pz, yaw, vx, vy, vz, vr = x[n + 5:n + 13]
    for _ in range(steps):
        p0 = psi[0]
        X1, Y1, P1 = u * cos(p0), u * sin(p0), rates(u, w, psi, links)
        U1, W1 = (t3 * w * w - t4 * u + c0) / t1, (nt5 * u * w - t6 * w + c1) / t2
        c, s = cos(yaw), sin(yaw)
        A1, B1 = c * bx - s * by - kv0 * vx, s * bx + c * by - kv1 * vy
        C1, D1 = bz - kv2 * vz, br - kv3 * vr

        u2, w2, yw = u + half * U1, w + half * W1, yaw + half * vr
        vx2, vy2, vz2, vr2 = vx + half * A1, vy + half * B1, vz + half * C1, vr + half * D1
        X2, Y2, P2 = stage(u2, psi, P1, half, w2, links)
        U2, W2 = (t3 * w2 * w2 - t4 * u2 + c0) / t1, (nt5 * u2 * w2 - t6 * w2 + c1) / t2
        c, s = cos(yw), sin(yw)
        A2, B2 = c * bx - s * by - kv0 * vx2, s * bx + c * by - kv1 * vy2
        C2, D2 = bz - kv2 * vz2, br - kv3 * vr2

        u3, w3, yw = u + half * U2, w + half * W2, yaw + half * vr2
        vx3, vy3, vz3, vr3 = vx + half * A2, vy + half * B2, vz + half * C2, vr + half * D2
        X3, Y3, P3 = stage(u3, psi, P2, half, w3, links)
        U3, W3 = (t3 * w3 * w3 - t4 * u3 + c0) / t1, (nt5 * u3 * w3 - t6 * w3 + c1) / t2
        c, s = cos(yw), sin(yw)
        A3, B3 = c * bx - s * by - kv0 * vx3, s * bx + c * by - kv1 * vy3
        C3, D3 = bz - kv2 * vz3, br - kv3 * vr3

        u4, w4, yw = u + h * U3, w + h * W3, yaw + h * vr3
        vx4, vy4, vz4, vr4 = vx + h * A3, vy + h * B3, vz + h * C3, vr + h * D3
        X4, Y4, P4 = stage(u4, psi, P3, h, w4, links)
        U4, W4 = (t3 * w4 * w4 - t4 * u4 + c0) / t1, (nt5 * u4 * w4 - t6 * w4 + c1) / t2
        c, s = cos(yw), sin(yw)
        A4, B4 = c * bx - s * by - kv0 * vx4, s * bx + c * by - kv1 * vy4
        C4, D4 = bz - kv2 * vz4, br - kv3 * vr4

        X += sixth * (X1 + 2.0 * X2 + 2.0 * X3 + X4)
        Y += sixth * (Y1 + 2.0 * Y2 + 2.0 * Y3 + Y4)
        psi = [a + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
               for a, b1, b2, b3, b4 in zip(psi, P1, P2, P3, P4, strict=True)]
        u += sixth * (U1 + 2.0 * U2 + 2.0 * U3 + U4)
        w += sixth * (W1 + 2.0 * W2 + 2.0 * W3 + W4)
        px += sixth * (vx + 2.0 * vx2 + 2.0 * vx3 + vx4)
        py += sixth * (vy + 2.0 * vy2 + 2.0 * vy3 + vy4)
        pz += sixth * (vz + 2.0 * vz2 + 2.0 * vz3 + vz4)
        yaw += sixth * (vr + 2.0 * vr2 + 2.0 * vr3 + vr4)
        vx += sixth * (A1 + 2.0 * A2 + 2.0 * A3 + A4)
        vy += sixth * (B1 + 2.0 * B2 + 2.0 * B3 + B4)
        vz += sixth * (C1 + 2.0 * C2 + 2.0 * C3 + C4)
        vr += sixth * (D1 + 2.0 * D2 + 2.0 * D3 + D4)
    return [X, Y, *psi, u, w, px, py, pz, yaw, vx, vy, vz, vr]
