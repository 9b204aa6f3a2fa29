"""Kinematics of the MARV chain with N off-axle trailers, eqs. (1)-(5), (17)-(19).

Frames: world x-y plane. Element 0 is the tractor, elements 1..N the trailers.
psi_i is the heading of element i, (x_i, y_i) the midpoint of its axle,
u_i its forward speed (m/s), w_i its yaw rate (rad/s), gamma_i = psi_{i-1} - psi_i.

Velocity transmission (docs/paper-errata.md, erratum 1: the printed eq. (5)
lost the division by L_{i-1,0}). The hitch of trailer i sits L_{i-1,0} behind axle i-1
and moves with v_h = u_{i-1} e_{i-1} - L_{i-1,0} w_{i-1} n_{i-1}, where
e = (cos psi, sin psi) and n = (-sin psi, cos psi). Axle i sits L_i behind the
hitch, v_i = v_h - L_i w_i n_i, and it cannot slip sideways, v_i . n_i = 0. So

    u_i = u_{i-1} cos g_i + L_{i-1,0} w_{i-1} sin g_i
    w_i = (u_{i-1} sin g_i - L_{i-1,0} w_{i-1} cos g_i) / L_i

and, solving the same two equations the other way,

    u_{i-1} = cos g_i u_i + L_i sin g_i w_i
    w_{i-1} = (sin g_i u_i - L_i cos g_i w_i) / L_{i-1,0}.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .params import MarvGeometry


def hitch_angles(psi: np.ndarray) -> np.ndarray:
    """Relative angles gamma_i = psi_{i-1} - psi_i, eq. (3), wrapped to (-pi, pi].

    Args:
        psi: (N+1,) headings, rad, tractor first.

    Returns:
        (N,) hitch angles, rad.
    """
    return np.array(hitch_list(psi))


def hitch_list(psi) -> list[float]:
    """``hitch_angles`` as a list of plain floats, the same values.

    The judge and the log read it every instant.

    Args:
        psi: (N+1,) headings, rad, tractor first (an array or a sequence of floats).
    """
    p = np.asarray(psi, float).tolist()
    return [math.remainder(a - b, 2 * math.pi) for a, b in zip(p, p[1:], strict=False)]


def hitch_angles_batch(psi: np.ndarray) -> np.ndarray:
    """``hitch_angles`` of each row of a (B, N+1) array: (B, N), rad, the same values.

    A difference within (-pi, pi) is its own remainder; only the others go
    through ``math.remainder``.
    """
    d = psi[:, :-1] - psi[:, 1:]
    wrap = ~(np.abs(d) < math.pi)
    if wrap.any():
        d[wrap] = [math.remainder(float(v), 2 * math.pi) for v in d[wrap]]
    return d


def headings(psi0: float, gamma) -> np.ndarray:
    """Headings of every element from the tractor's and the hitch angles, eq. (3) inverted.

    Args:
        psi0: tractor heading, rad.
        gamma: (N,) hitch angles gamma_i = psi_{i-1} - psi_i, rad.

    Returns:
        (N+1,) headings psi_i = psi_{i-1} - gamma_i, rad, tractor first.
    """
    psi = np.empty(len(gamma) + 1)
    psi[0] = psi0
    for i, g in enumerate(gamma, start=1):
        psi[i] = psi[i - 1] - g
    return psi


def axle_positions(x0: float, y0: float, psi: np.ndarray, geom: MarvGeometry) -> np.ndarray:
    """Axle midpoints of every element from the tractor's, eq. (2).

    Args:
        x0: tractor axle midpoint x, m, world.
        y0: tractor axle midpoint y, m, world.
        psi: (N+1,) headings, rad.
        geom: chain lengths.

    Returns:
        (N+1, 2) axle midpoints, m, world.
    """
    return np.array(axle_list(x0, y0, psi, geom))


def axle_list(x0: float, y0: float, psi, geom: MarvGeometry) -> list[tuple[float, float]]:
    """``axle_positions`` as N+1 (x, y) pairs of plain floats, the same values.

    Args:
        x0: tractor axle midpoint x, m, world.
        y0: tractor axle midpoint y, m, world.
        psi: (N+1,) headings, rad (an array or a sequence of floats).
        geom: chain lengths.
    """
    x, y = float(x0), float(y0)
    out = [(x, y)]
    p = np.asarray(psi, float).tolist()  # plain floats: called several times each instant
    for l_prev, l_i, a, b in zip(geom.hitch_offsets, geom.trailer_lengths, p, p[1:],
                                 strict=False):
        x = x - l_prev * math.cos(a) - l_i * math.cos(b)
        y = y - l_prev * math.sin(a) - l_i * math.sin(b)
        out.append((x, y))
    return out


def hitch_positions(axles: np.ndarray, psi: np.ndarray, geom: MarvGeometry) -> np.ndarray:
    """Hitch points, L_{i-1,0} behind axle i-1 (eq. (2), first half).

    Leading dimensions are batch dimensions (time, say).

    Args:
        axles: (..., N+1, 2) axle midpoints, m.
        psi: (..., N+1) headings, rad.
        geom: chain lengths.

    Returns:
        (..., N, 2) hitch points, m, world.
    """
    axles, psi = np.asarray(axles, float), np.asarray(psi, float)
    offs = np.asarray(geom.hitch_offsets)[:, None]
    dirs = np.stack([np.cos(psi[..., :-1]), np.sin(psi[..., :-1])], axis=-1)
    return axles[..., :-1, :] - offs * dirs


def poi_position(x_n: float, y_n: float, psi_n: float, b: float) -> tuple[float, float]:
    """PoI at distance b behind the last trailer's axle, eq. (1).

    Args:
        x_n: last axle midpoint x, m.
        y_n: last axle midpoint y, m.
        psi_n: last trailer heading, rad.
        b: PoI offset, m.

    Returns:
        (x_marv, y_marv), m, world.
    """
    return x_n - b * math.cos(psi_n), y_n - b * math.sin(psi_n)


def poi_of(x0: float, y0: float, psi: np.ndarray, geom: MarvGeometry) -> tuple[float, float]:
    """PoI of the chain whose tractor axle is at (x0, y0), eqs. (1)-(2).

    Args:
        x0: tractor axle midpoint x, m, world.
        y0: tractor axle midpoint y, m, world.
        psi: (N+1,) headings, rad.
        geom: chain lengths.

    Returns:
        (x_marv, y_marv), m, world.
    """
    last = axle_positions(x0, y0, psi, geom)[-1]
    return poi_position(last[0], last[1], psi[-1], geom.poi_offset)


def place_by_poi(poi, psi_n: float, gamma, geom: MarvGeometry) -> tuple[np.ndarray, np.ndarray]:
    """The chain with its PoI at `poi`, last heading psi_n and hitch angles gamma.

    Eqs. (1)-(3) walked from the PoI to the tractor: the inverse of
    ``axle_positions`` and ``poi_position``.

    Args:
        poi: (2,) PoI, m, world.
        psi_n: last trailer heading, rad.
        gamma: (N,) hitch angles, rad.
        geom: chain lengths.

    Returns:
        (2,) tractor axle midpoint, m, and (N+1,) headings, rad, tractor first.
    """
    n = geom.n_trailers
    psi = np.empty(n + 1)
    psi[-1] = psi_n
    for i in range(n, 0, -1):
        psi[i - 1] = psi[i] + gamma[i - 1]
    p = np.asarray(poi, float) + geom.poi_offset * np.array([math.cos(psi_n), math.sin(psi_n)])
    for i in range(n, 0, -1):
        p = p + geom.trailer_lengths[i - 1] * np.array([math.cos(psi[i]), math.sin(psi[i])])
        p = p + geom.hitch_offsets[i - 1] * np.array([math.cos(psi[i - 1]), math.sin(psi[i - 1])])
    return p, psi


def centre_line(axles: np.ndarray, psi: np.ndarray, geom: MarvGeometry,
                poi: np.ndarray | None = None) -> np.ndarray:
    """The chain's centre line: tractor axle, hitch 1, axle 1, ..., hitch N, axle N, PoI.

    Leading dimensions are batch dimensions (time, say).

    Args:
        axles: (..., N+1, 2) axle midpoints, m.
        psi: (..., N+1) headings, rad.
        geom: chain lengths.
        poi: (..., 2) PoI, m, where already known; by default eq. (1) from the last axle.

    Returns:
        (..., 2N+2, 2) the polyline's vertices, m, world.
    """
    axles, psi = np.asarray(axles, float), np.asarray(psi, float)
    n = geom.n_trailers
    hitches = hitch_positions(axles, psi, geom)
    if poi is None:
        b = geom.poi_offset
        poi = axles[..., -1, :] - b * np.stack([np.cos(psi[..., -1]), np.sin(psi[..., -1])], -1)
    out = np.empty((*axles.shape[:-2], 2 * n + 2, 2))
    out[..., 0:2 * n + 1:2, :] = axles
    out[..., 1:2 * n:2, :] = hitches
    out[..., -1, :] = poi
    return out


def polyline_distance(line: np.ndarray, point) -> np.ndarray:
    """Smallest distance from a point to a polyline, m.

    Args:
        line: (..., K, 2) vertices, m; leading dimensions are batch dimensions.
        point: (2,) the point, m.

    Returns:
        (...) distances, m.
    """
    line = np.asarray(line, float)
    c = np.asarray(point, float)
    a, ab = line[..., :-1, :], np.diff(line, axis=-2)
    t = np.clip(np.einsum("...j,...j->...", c - a, ab)
                / np.maximum(np.einsum("...j,...j->...", ab, ab), 1e-18), 0.0, 1.0)
    return np.linalg.norm(a + t[..., None] * ab - c, axis=-1).min(axis=-1)


def footprint_distances(axles: np.ndarray, psi: np.ndarray, footprints,
                        point) -> np.ndarray:
    """Distance from a point to each element's footprint rectangle (0 inside), m.

    Args:
        axles: (..., K, 2) axle midpoints (or body origins), m, world; leading
            dimensions are batch dimensions (time, say).
        psi: (..., K) headings, rad.
        footprints: K (rear, front, half_width) rectangles in each element's frame
            (x forward from the axle midpoint), m.
        point: (2,) the point, m, world.

    Returns:
        (..., K) distances, m.
    """
    axles, psi = np.asarray(axles, float), np.asarray(psi, float)
    fp = np.asarray(footprints, float).reshape(-1, 3)
    d = np.asarray(point, float) - axles
    c, s = np.cos(psi), np.sin(psi)
    return rect_distances(c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1], fp)


def rect_distances(along: np.ndarray, across: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """Distance from points to rectangles given in each rectangle's own frame (0 inside), m.

    The one home of the rectangle gap: ``footprint_distances`` and the batched
    kinematic backend's contact check both call it.

    Args:
        along: (..., K) each point's coordinate along its rectangle's x axis, m.
        across: (..., K) the coordinate across it (y), m.
        rects: (K, 3) (rear, front, half_width) rectangles, m.

    Returns:
        (..., K) distances, m.
    """
    centre, half_len = 0.5 * (rects[:, 0] + rects[:, 1]), 0.5 * (rects[:, 1] - rects[:, 0])
    gx = np.maximum(np.abs(along - centre) - half_len, 0.0)
    gy = np.maximum(np.abs(across) - rects[:, 2], 0.0)
    return np.hypot(gx, gy)


@dataclass(frozen=True, eq=False)
class Hull:
    """A chain's collision hull, with the arrays its distance checks read.

    Attributes:
        parts: (element, rear, front, half_width) rectangles, m, each about its
            element's axle midpoint (element 0 the tractor), as
            ``models.robots.chain_hull`` gives them.
        element: (P,) element of each rectangle.
        rect: (P, 3) rear, front, half_width, m.
        reach: (P,) radius of each rectangle's bounding circle about its axle
            midpoint, m.
    """

    parts: tuple[tuple[int, float, float, float], ...]
    element: np.ndarray = field(init=False, repr=False)
    rect: np.ndarray = field(init=False, repr=False)
    reach: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        parts = np.asarray(self.parts, float).reshape(-1, 4)
        rect = parts[:, 1:]
        reach = np.hypot(np.maximum(-rect[:, 0], rect[:, 1]), rect[:, 2])
        for name, a in (("element", parts[:, 0].astype(int)), ("rect", rect), ("reach", reach)):
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    def distances(self, axles: np.ndarray, psi: np.ndarray, point) -> np.ndarray:
        """Distance from a point to each rectangle (0 inside), m (``footprint_distances``).

        Args:
            axles: (..., N+1, 2) axle midpoints, m, world, tractor first; leading
                dimensions are batch dimensions (time, say).
            psi: (..., N+1) headings, rad.
            point: (2,) the point, m, world.

        Returns:
            (..., P) distances, m, one per rectangle.
        """
        axles, psi = np.asarray(axles, float), np.asarray(psi, float)
        return footprint_distances(axles[..., self.element, :], psi[..., self.element],
                                   self.rect, point)


def forward_transmission(u0: float, w0: float, gamma,
                         geom: MarvGeometry) -> tuple[list[float], list[float]]:
    """Velocities of every element from the tractor's (corrected eq. (5), forward).

    Plain floats: the kinematic backend evaluates this four times per RK4 step.

    Args:
        u0: tractor forward speed, m/s.
        w0: tractor yaw rate, rad/s.
        gamma: (N,) hitch angles, rad.
        geom: chain lengths.

    Returns:
        u (N+1,), m/s and w (N+1,), rad/s, tractor first.
    """
    u, w = [u0], [w0]
    up, wp = u0, w0
    for lp, li, g in zip(geom.hitch_offsets, geom.trailer_lengths, gamma, strict=True):
        c, s = math.cos(g), math.sin(g)
        up, wp = up * c + lp * wp * s, (up * s - lp * wp * c) / li
        u.append(up)
        w.append(wp)
    return u, w


def heading_rates(u0: float, w0: float, psi, links, *, cos=math.cos,
                  sin=math.sin) -> list[float]:
    """Yaw rates of every element from the tractor's and the headings (corrected eq. (5)).

    ``forward_transmission``'s w, operation for operation, on the headings
    instead of the hitch angles (gamma_i = psi_{i-1} - psi_i, unwrapped): the
    kinematic backend's RK4 evaluates it four times a step, on plain floats;
    the batched backend on (B,) arrays, with numpy's cos and sin.

    Args:
        u0: tractor forward speed, m/s (a float, or a (B,) array).
        w0: tractor yaw rate, rad/s (likewise).
        psi: (N+1,) headings, rad, tractor first (a sequence of floats, or of
            (B,) arrays).
        links: N (L_{i-1,0}, L_i) pairs, m (``MarvGeometry`` hitch_offsets and
            trailer_lengths, zipped).
        cos: the cosine to use (``np.cos`` for arrays).
        sin: the sine to use.

    Returns:
        w (N+1,), rad/s, tractor first.
    """
    out = [w0]
    up, wp = u0, w0
    it = iter(psi)
    prev = next(it)
    for (lp, li), cur in zip(links, it, strict=True):
        g = prev - cur
        c, s = cos(g), sin(g)
        lw = lp * wp
        up, wp = up * c + lw * s, (up * s - lw * c) / li
        out.append(wp)
        prev = cur
    return out


def inverse_transmission(u_n: float, w_n: float, gamma,
                         geom: MarvGeometry) -> tuple[list[float], list[float]]:
    """Velocities of every element from the last trailer's (corrected eq. (5)).

    This is how the PoI command reaches the tractor (end of Section 3.2).

    Args:
        u_n: last trailer forward speed, m/s.
        w_n: last trailer yaw rate, rad/s.
        gamma: (N,) hitch angles, rad.
        geom: chain lengths.

    Returns:
        u (N+1,), m/s and w (N+1,), rad/s, tractor first.
    """
    n = geom.n_trailers
    u = [0.0] * (n + 1)
    w = [0.0] * (n + 1)
    u[n], w[n] = u_n, w_n
    g = np.asarray(gamma, float).tolist()  # plain floats: the stacks call this every step
    for i in range(n, 0, -1):
        c, s = math.cos(g[i - 1]), math.sin(g[i - 1])
        l_prev, l_i = geom.hitch_offsets[i - 1], geom.trailer_lengths[i - 1]
        u[i - 1] = c * u[i] + l_i * s * w[i]
        w[i - 1] = (s * u[i] - l_i * c * w[i]) / l_prev
    return u, w


def inverse_heading_rates(u_n, w_n, psi, links, *, cos=math.cos,
                          sin=math.sin) -> tuple[list, list]:
    """Speeds and yaw rates of every element from the last trailer's (corrected eq. (5)).

    ``inverse_transmission`` on the headings instead of the hitch angles, for
    (B,) arrays as well as floats: the planner rolls out many primitives at once.

    Args:
        u_n: last trailer forward speed, m/s (a float, or a (B,) array).
        w_n: last trailer yaw rate, rad/s (likewise).
        psi: (N+1,) headings, rad, tractor first (a sequence of floats, or of
            (B,) arrays).
        links: N (L_{i-1,0}, L_i) pairs, m (``MarvGeometry`` hitch_offsets and
            trailer_lengths, zipped).
        cos: the cosine to use (``np.cos`` for arrays).
        sin: the sine to use.

    Returns:
        u (N+1,), m/s and w (N+1,), rad/s, tractor first.
    """
    n = len(links)
    u, w = [u_n] * (n + 1), [w_n] * (n + 1)
    for i in range(n, 0, -1):
        g = psi[i - 1] - psi[i]
        c, s = cos(g), sin(g)
        l_prev, l_i = links[i - 1]
        u[i - 1] = c * u[i] + l_i * s * w[i]
        w[i - 1] = (s * u[i] - l_i * c * w[i]) / l_prev
    return u, w


def poi_inverse_kinematics(vx: float, vy: float, psi_n: float, b: float, *,
                           cos=math.cos, sin=math.sin) -> tuple[float, float]:
    """Last-trailer (u_N, w_N) that give the PoI the world velocity (vx, vy).

    Eqs. (17)-(19) with the PoI behind the axle (alpha = pi, erratum 5 of docs/paper-errata.md).

    Args:
        vx: PoI velocity x, m/s, world (a float, or a (B,) array).
        vy: PoI velocity y, m/s, world.
        psi_n: last trailer heading, rad.
        b: PoI offset, m.
        cos: the cosine to use (``np.cos`` for arrays).
        sin: the sine to use.

    Returns:
        (u_N, w_N): m/s, rad/s.
    """
    c, s = cos(psi_n), sin(psi_n)
    return vx * c + vy * s, (vx * s - vy * c) / b


def poi_velocity(u_n: float, w_n: float, psi_n: float, b: float) -> tuple[float, float]:
    """World velocity of the PoI from the last trailer's (u_N, w_N): eqs. (17)-(19) forward.

    The PoI lies b behind the last axle, so p = x_N - b (cos psi_N, sin psi_N).

    Args:
        u_n: last trailer forward speed, m/s.
        w_n: last trailer yaw rate, rad/s.
        psi_n: last trailer heading, rad.
        b: PoI offset, m.

    Returns:
        (vx, vy): m/s, world; ``poi_inverse_kinematics`` undoes it.
    """
    c, s = math.cos(psi_n), math.sin(psi_n)
    return u_n * c + b * w_n * s, u_n * s - b * w_n * c


def element_velocity_maps(psi: np.ndarray, geom: MarvGeometry) -> np.ndarray:
    """The linear maps from the PoI's world velocity V to every element's (u_i, w_i).

    (u_N, w_N) = M V by eqs. (17)-(19), with M = [[c, s], [s / b, -c / b]] at
    psi_N; then each step of the corrected eq. (5) backwards is linear in the
    trailer's (u_i, w_i): (u_{i-1}, w_{i-1}) = A_i (u_i, w_i) with
    A_i = [[cos g_i, L_i sin g_i], [sin g_i / L_{i-1,0}, -L_i cos g_i / L_{i-1,0}]].
    ``inverse_transmission(*poi_inverse_kinematics(V))`` equals ``maps @ V``.

    Args:
        psi: (N+1,) headings, rad, tractor first.
        geom: chain lengths.

    Returns:
        (N+1, 2, 2): row i maps V (m/s, world) to (u_i m/s, w_i rad/s).
    """
    n = geom.n_trailers
    c, s = math.cos(psi[n]), math.sin(psi[n])
    b = geom.poi_offset
    out = np.empty((n + 1, 2, 2))
    out[n] = ((c, s), (s / b, -c / b))
    for i in range(n, 0, -1):
        g = float(psi[i - 1]) - float(psi[i])
        cg, sg = math.cos(g), math.sin(g)
        l_prev, l_i = geom.hitch_offsets[i - 1], geom.trailer_lengths[i - 1]
        a = np.array(((cg, l_i * sg), (sg / l_prev, -l_i * cg / l_prev)))
        out[i - 1] = a @ out[i]
    return out


def body_point_jacobian(psi_i: float, along: float, across: float,
                        velocity_map: np.ndarray) -> np.ndarray:
    """Jacobian from the PoI velocity V to the world velocity of a point fixed on element i.

    The point sits at (along, across) in the element's frame (x forward from the
    axle midpoint). The axle midpoint cannot slip sideways, so it moves at
    u_i e_i, and the point adds w_i x (along e_i + across n_i):

        p_dot = [e_i, along n_i - across e_i] (u_i, w_i) = J V.

    Args:
        psi_i: the element's heading, rad.
        along: m, forward of the axle midpoint.
        across: m, to the left.
        velocity_map: (2, 2) row i of ``element_velocity_maps``.

    Returns:
        (2, 2) J, (m/s) per (m/s), world.
    """
    c, s = math.cos(psi_i), math.sin(psi_i)
    g = np.array(((c, -along * s - across * c), (s, along * c - across * s)))
    return g @ velocity_map


def steady_state_gammas(curvature: float, geom: MarvGeometry) -> np.ndarray:
    """Hitch angles of the chain turning steadily with last-axle curvature kappa.

    In a steady turn every axle moves on a circle about one centre C, each axle
    midpoint on its own axle line. With R_i the radius of axle i, the hitch of
    trailer i is at R_h^2 = R_i^2 + L_i^2 = R_{i-1}^2 + L_{i-1,0}^2, and
    |gamma_i| = atan(L_i / R_i) + atan(L_{i-1,0} / R_{i-1}).

    Args:
        curvature: |w_N / u_N| of the last trailer, 1/m (> 0).
        geom: chain lengths.

    Returns:
        (N,) magnitudes of gamma_i, rad.
    """
    r = 1.0 / curvature
    out = np.empty(geom.n_trailers)
    for i in range(geom.n_trailers, 0, -1):
        l_prev, l_i = geom.hitch_offsets[i - 1], geom.trailer_lengths[i - 1]
        r_prev = math.sqrt(max(r * r + l_i * l_i - l_prev * l_prev, 1e-12))
        out[i - 1] = math.atan(l_i / r) + math.atan(l_prev / r_prev)
        r = r_prev
    return out


def curvature_for_gamma_limit(gamma_limit: float, geom: MarvGeometry) -> float:
    """Largest steady last-axle curvature whose hitch angles all stay below gamma_limit.

    Args:
        gamma_limit: rad, in (0, pi/2).
        geom: chain lengths.

    Returns:
        kappa_max, 1/m (geometric bisection, converged to a few ulp).
    """
    lo, hi = 1e-6, 1e3
    for _ in range(100):
        mid = math.sqrt(lo * hi)
        if np.max(steady_state_gammas(mid, geom)) < gamma_limit:
            lo = mid
        else:
            hi = mid
    return lo
