"""The paper's own simulation: exact chain kinematics plus identified dynamics.

State (flat, for speed): tractor axle (x0, y0), headings psi_0..psi_N, tractor
(u0, w0) of eq. (6), UAV position (x, y, z), yaw, and world velocity
(vx, vy, vz, yaw rate) of eq. (8). Trailers have no state of their own beyond
their heading: their axles follow from eq. (2) and their rates from the
corrected eq. (5), so no axle can slip sideways. Integration is classical RK4
with a fixed step under a zero-order-hold command.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field

import numpy as np

from marv_mujoco.controllers import chain
from marv_mujoco.controllers.params import BebopModel, MarvGeometry, Obstacle, PioneerModel
from marv_mujoco.controllers.state import Commands, MarvState, SystemState, UavState

from .base import BackendDivergedError, Contact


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
    """

    name = "kinematic"

    def __init__(self, geometry: MarvGeometry, pioneer: PioneerModel, bebop: BebopModel,
                 tractor_pose, gamma, uav_pos, uav_yaw: float, dt: float = 0.01,
                 bodies: Bodies = Bodies()):
        if not 0.0 < dt <= 0.01:
            raise ValueError(f"dt must be in (0, 0.01] s, got {dt}")
        self.geom = geometry
        self.dt = dt
        self.bodies = bodies
        self._reach = chain_reach(geometry, bodies)
        self.t = 0.0
        n = geometry.n_trailers
        self._n = n
        psi = chain.headings(float(tractor_pose[2]), [float(g) for g in gamma]).tolist()
        self.x = [float(tractor_pose[0]), float(tractor_pose[1]), *psi, 0.0, 0.0,
                  *[float(v) for v in uav_pos], float(uav_yaw), 0.0, 0.0, 0.0, 0.0]
        th = pioneer.theta
        self._th = th
        self._ku = bebop.Ku
        self._kv = bebop.Kv

    def _rates(self, x):
        """Heading rates of every element, corrected eq. (5) forward."""
        n = self._n
        gamma = map(operator.sub, x[2:2 + n], x[3:3 + n])  # psi_{i-1} - psi_i, unwrapped
        return chain.forward_transmission(x[n + 3], x[n + 4], gamma, self.geom)[1]

    def _deriv(self, x, cmd):
        n = self._n
        t1, t2, t3, t4, t5, t6 = self._th
        u0, w0 = x[n + 3], x[n + 4]
        psi0 = x[2]
        d = [u0 * math.cos(psi0), u0 * math.sin(psi0)]
        d.extend(self._rates(x))
        d.append((t3 * w0 * w0 - t4 * u0 + cmd[0]) / t1)
        d.append((-t5 * u0 * w0 - t6 * w0 + cmd[1]) / t2)
        k = n + 5
        yaw = x[k + 3]
        vx, vy, vz, vr = x[k + 4], x[k + 5], x[k + 6], x[k + 7]
        c, s = math.cos(yaw), math.sin(yaw)
        ku, kv = self._ku, self._kv
        bx, by = ku[0] * cmd[2], ku[1] * cmd[3]
        d.extend((vx, vy, vz, vr,
                  c * bx - s * by - kv[0] * vx, s * bx + c * by - kv[1] * vy,
                  ku[2] * cmd[4] - kv[2] * vz, ku[3] * cmd[5] - kv[3] * vr))
        return d

    def advance(self, commands: Commands, duration: float) -> None:
        """Integrate `duration` seconds with RK4 under the held commands."""
        cmd = (float(commands.tractor[0]), float(commands.tractor[1]),
               *[float(v) for v in commands.uav])
        steps = max(1, round(duration / self.dt))
        h = duration / steps
        x = self.x
        f = self._deriv
        try:
            for _ in range(steps):
                k1 = f(x, cmd)
                k2 = f([a + 0.5 * h * b for a, b in zip(x, k1, strict=True)], cmd)
                k3 = f([a + 0.5 * h * b for a, b in zip(x, k2, strict=True)], cmd)
                k4 = f([a + h * b for a, b in zip(x, k3, strict=True)], cmd)
                x = [a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                     for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)]
        except (ValueError, OverflowError):  # math.cos(inf) and the like: the state blew up
            raise BackendDivergedError(
                f"state overflowed within t = {self.t:.2f} .. {self.t + duration:.2f} s") from None
        if not all(math.isfinite(v) for v in x):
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

    def obstacle_contacts(self) -> tuple[Contact, ...]:
        """Hull rectangles overlapping an obstacle's disc (the UAV: below its top, too).

        The ideal backend has no bodies to collide; it reports a contact where a
        rectangle of an element's collision hull (``Bodies``) reaches into an
        obstacle, one per element.
        """
        b = self.bodies
        x, n, k = self.x, self._n, self._n + 5
        near = [j for j, o in enumerate(b.obstacles)
                if math.hypot(o.x - x[0], o.y - x[1]) < self._reach + o.radius]
        low = [j for j, o in enumerate(b.obstacles) if x[k + 2] - b.uav_half_height < o.height]
        if not (near or low):
            return ()
        psi = x[2:3 + n]
        axles = chain.axle_positions(x[0], x[1], psi, self.geom)
        names = ["tractor", *(f"trailer {i}" for i in range(1, n + 1))]
        out = []
        for j in near:
            o = b.obstacles[j]
            d = b.hull_arrays.distances(axles, psi, (o.x, o.y))
            hit = sorted({int(e) for e in b.hull_arrays.element[d < o.radius]})
            out += [Contact(j, names[i]) for i in hit]
        for j in low:
            o = b.obstacles[j]
            if chain.footprint_distances([x[k:k + 2]], [x[k + 3]], [b.uav_footprint],
                                         (o.x, o.y))[0] < o.radius:
                out.append(Contact(j, "uav", "uav"))
        return tuple(sorted(out, key=lambda c: c.obstacle))
