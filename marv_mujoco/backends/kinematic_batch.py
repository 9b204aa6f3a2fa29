"""``KinematicBackend`` for B independent systems at once, vectorised in numpy.

Row b of the state array holds what ``KinematicBackend.x`` holds for system
b: tractor axle (x0, y0), headings psi_0..psi_N, tractor (u0, w0) of eq. (6),
UAV position, yaw and world velocity of eq. (8). The derivative and the RK4
step repeat ``KinematicBackend``'s arithmetic operation for operation, so a
row equals the single backend's state but for the last bit of numpy's and
libm's sines and cosines.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marv_mujoco.controllers.chain import heading_rates, rect_distances
from marv_mujoco.controllers.params import BebopModel, MarvGeometry, PioneerModel

from .kinematic import Bodies, chain_reach


@dataclass(frozen=True)
class BatchLayout:
    """Column indices of the state array for N trailers.

    Attributes:
        n: trailers.
    """

    n: int

    @property
    def psi(self) -> slice:
        """psi_0..psi_N."""
        return slice(2, 3 + self.n)

    @property
    def u0(self) -> int:
        """Tractor forward speed."""
        return self.n + 3

    @property
    def uav(self) -> int:
        """First UAV column (x, y, z, yaw, vx, vy, vz, yaw rate follow)."""
        return self.n + 5

    @property
    def size(self) -> int:
        """Columns."""
        return self.n + 13


class BatchKinematics:
    """The ideal chain and the identified Pioneer and Bebop models, for B rows at once.

    Args:
        geometry: chain lengths.
        pioneer: theta of eq. (7).
        bebop: K1..K8 of Table 1.
        dt: RK4 step, s (at most 0.01).
    """

    def __init__(self, geometry: MarvGeometry, pioneer: PioneerModel, bebop: BebopModel,
                 dt: float = 0.01):
        if not 0.0 < dt <= 0.01:
            raise ValueError(f"dt must be in (0, 0.01] s, got {dt}")
        self.geom, self.dt = geometry, dt
        self.layout = BatchLayout(geometry.n_trailers)
        self._th = pioneer.theta
        self._ku, self._kv = bebop.Ku, bebop.Kv
        self._links = tuple(zip(geometry.hitch_offsets, geometry.trailer_lengths, strict=True))

    def rates(self, X: np.ndarray) -> np.ndarray:
        """(B, N+1) heading rates, corrected eq. (5) forward (``chain.forward_transmission``)."""
        return np.stack(self._rates(np.ascontiguousarray(X.T)), axis=1)

    def _rates(self, x: np.ndarray) -> list[np.ndarray]:
        # x is the transposed state (size, B): one contiguous row per variable.
        L = self.layout
        return heading_rates(x[L.u0], x[L.u0 + 1], x[L.psi], self._links, cos=np.cos,
                             sin=np.sin)

    def _inputs(self, Ct: np.ndarray) -> tuple[np.ndarray, ...]:
        """The command terms of the derivative, constant over a held period."""
        ku = self._ku
        return Ct[0], Ct[1], ku[0] * Ct[2], ku[1] * Ct[3], ku[2] * Ct[4], ku[3] * Ct[5]

    def _deriv(self, x: np.ndarray, inputs: tuple, D: np.ndarray, trig: np.ndarray) -> None:
        """Write the derivative of the transposed state x (size, B) into D.

        trig is a (2, N+2, B) scratch array: the cosines and sines of psi_0, the
        N hitch angles and the UAV yaw, each taken once.
        """
        L = self.layout
        n = L.n
        t1, t2, t3, t4, t5, t6 = self._th
        c0, c1, bx, by, bz, br = inputs
        ang = trig[1]  # the angles first, then their sines in place
        ang[0] = x[2]
        np.subtract(x[2:2 + n], x[3:3 + n], out=ang[1:1 + n])
        ang[n + 1] = x[L.uav + 3]
        np.cos(ang, out=trig[0])
        np.sin(ang, out=trig[1])
        cos, sin = trig
        u0, w0 = x[L.u0], x[L.u0 + 1]
        np.multiply(u0, cos[0], out=D[0])
        np.multiply(u0, sin[0], out=D[1])
        up, wp = u0, w0
        D[2] = w0
        for i, (lp, li) in enumerate(zip(self.geom.hitch_offsets, self.geom.trailer_lengths,
                                         strict=True)):
            c, s = cos[1 + i], sin[1 + i]
            up, wp = up * c + lp * wp * s, (up * s - lp * wp * c) / li
            D[3 + i] = wp
        D[L.u0] = (t3 * w0 * w0 - t4 * u0 + c0) / t1
        D[L.u0 + 1] = (-t5 * u0 * w0 - t6 * w0 + c1) / t2
        k = L.uav
        vx, vy, vz, vr = x[k + 4], x[k + 5], x[k + 6], x[k + 7]
        kv = self._kv
        c, s = cos[n + 1], sin[n + 1]
        D[k:k + 4] = x[k + 4:k + 8]
        D[k + 4] = c * bx - s * by - kv[0] * vx
        D[k + 5] = s * bx + c * by - kv[1] * vy
        D[k + 6] = bz - kv[2] * vz
        D[k + 7] = br - kv[3] * vr

    def advance(self, X: np.ndarray, C: np.ndarray,
                duration: float) -> tuple[np.ndarray, np.ndarray]:
        """Integrate every row `duration` seconds with RK4 under held commands.

        Args:
            X: (B, size) states.
            C: (B, 6) commands: tractor (u, w), then the UAV's four.
            duration: s.

        Returns:
            (the new states, (B,) True where a row stayed finite). A row that
            did not keeps its old state, as the single backend does when it raises.
        """
        steps = max(1, round(duration / self.dt))
        h = duration / steps
        x0 = np.ascontiguousarray(X.T)
        Ct = np.ascontiguousarray(C.T)
        x = x0.copy()
        k1, k2, k3, k4, y = (np.empty_like(x0) for _ in range(5))
        trig = np.empty((2, self.layout.n + 2, x0.shape[1]))
        u = self._inputs(Ct)
        f = self._deriv
        half, sixth = 0.5 * h, h / 6.0
        with np.errstate(all="ignore"):
            for _ in range(steps):
                # The single backend's a + 0.5 * h * b, ..., in place: the same roundings.
                f(x, u, k1, trig)
                np.add(x, np.multiply(half, k1, out=y), out=y)
                f(y, u, k2, trig)
                np.add(x, np.multiply(half, k2, out=y), out=y)
                f(y, u, k3, trig)
                np.add(x, np.multiply(h, k3, out=y), out=y)
                f(y, u, k4, trig)
                k2 *= 2.0
                k3 *= 2.0
                k1 += k2
                k1 += k3
                k1 += k4
                k1 *= sixth
                x += k1
        ok = np.all(np.isfinite(x), axis=0)
        return np.where(ok[:, None], x.T, X), ok

    def axles(self, X: np.ndarray) -> np.ndarray:
        """(B, N+1, 2) axle midpoints, eq. (2) (``chain.axle_positions``)."""
        g = self.geom
        n = g.n_trailers
        out = np.empty((len(X), n + 1, 2))
        out[:, 0, 0], out[:, 0, 1] = X[:, 0], X[:, 1]
        for i in range(1, n + 1):
            lp, li = g.hitch_offsets[i - 1], g.trailer_lengths[i - 1]
            out[:, i, 0] = out[:, i - 1, 0] - lp * np.cos(X[:, 1 + i]) - li * np.cos(X[:, 2 + i])
            out[:, i, 1] = out[:, i - 1, 1] - lp * np.sin(X[:, 1 + i]) - li * np.sin(X[:, 2 + i])
        return out

    def poi(self, X: np.ndarray, axles: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(B,) PoI x and y, eqs. (1)-(2) (``chain.poi_of``)."""
        last = (self.axles(X) if axles is None else axles)[:, -1]
        psi_n = X[:, 2 + self.geom.n_trailers]
        b = self.geom.poi_offset
        return last[:, 0] - b * np.cos(psi_n), last[:, 1] - b * np.sin(psi_n)

    def contacts(self, X: np.ndarray, bodies: Bodies, obstacles: np.ndarray,
                 axles: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Which vehicles overlap an obstacle (``KinematicBackend.obstacle_contacts``).

        Args:
            X: (B, size) states.
            bodies: the hull (its obstacles are ignored).
            obstacles: (B, M, 4) per-row obstacles (x, y, radius, height): cylinders only
                (the environments, its one user, refuse boxes).
            axles: the rows' axles, if computed already.

        Returns:
            (B,) MARV contact, (B,) UAV contact.
        """
        B, M = obstacles.shape[:2]
        marv, uav = np.zeros(B, bool), np.zeros(B, bool)
        if M == 0:
            return marv, uav
        ox, oy, r, hgt = (obstacles[..., j] for j in range(4))
        # As the single backend: only rows with an obstacle within the chain's
        # reach, or a UAV below an obstacle's top, are checked in full.
        k = self.layout.uav
        reach = chain_reach(self.geom, bodies)
        near = (np.hypot(ox - X[:, :1], oy - X[:, 1:2]) < reach + r).any(axis=1)
        low = (X[:, k + 2, None] - bodies.uav_half_height < hgt).any(axis=1)
        rows = np.nonzero(near)[0]
        if len(rows):
            axles = self.axles(X[rows]) if axles is None else axles[rows]
            psi = X[rows][:, self.layout.psi]
            elem, fp = bodies.hull_arrays.element, bodies.hull_arrays.rect
            c, s = np.cos(psi[:, elem])[:, None, :], np.sin(psi[:, elem])[:, None, :]
            dx = ox[rows, :, None] - axles[:, None, elem, 0]
            dy = oy[rows, :, None] - axles[:, None, elem, 1]
            d = rect_distances(c * dx + s * dy, -s * dx + c * dy, fp)
            marv[rows] = (d < r[rows, :, None]).any(axis=(1, 2))
        rows = np.nonzero(low)[0]
        if len(rows):
            Xr = X[rows]
            ufp = np.asarray(bodies.uav_footprint, float)[None]
            cu, su = np.cos(Xr[:, k + 3])[:, None], np.sin(Xr[:, k + 3])[:, None]
            ux, uy = ox[rows] - Xr[:, k, None], oy[rows] - Xr[:, k + 1, None]
            under = Xr[:, k + 2, None] - bodies.uav_half_height < hgt[rows]
            uav[rows] = (under & (rect_distances(cu * ux + su * uy, -su * ux + cu * uy, ufp)
                                  < r[rows])).any(axis=1)
        return marv, uav

