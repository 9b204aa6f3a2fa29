"""Obstacle footprints seen from above: discs (cylinders) and rectangles (boxes).

The one home of the box's geometry: its corners, the offset of a point from
it (the potential of eq. (20) reads it), signed distances from points and from
convex polygons (the chain hull's rectangles) to it. Everything is in the world
frame, m; arrays broadcast over leading (batch) dimensions.

A box's offset from a point p is d(p) = p - q(p), q(p) the box's nearest point
(its centre-frame coordinates clamped to the half sides), so d = 0 inside. Its
Jacobian is the projector R diag(m_x, m_y) R^T, m = 1 where the coordinate lies
beyond its half side (0 within): along a face only the normal part of a step
changes d; beyond a corner all of it does.
"""

from __future__ import annotations

import math

import numpy as np

from .params import Obstacle


def _axes(o: Obstacle) -> tuple[float, float, float, float]:
    """The cosine and sine of a box's yaw and its half sides, m."""
    return math.cos(o.yaw), math.sin(o.yaw), 0.5 * o.size[0], 0.5 * o.size[1]


def box_corners(o: Obstacle) -> np.ndarray:
    """The box's four corners, m, world: counter-clockwise from its own (-l/2, -w/2) corner.

    Args:
        o: a box.

    Returns:
        (4, 2) corners.
    """
    c, s, hx, hy = _axes(o)
    local = np.array([(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)])
    return np.array([o.x, o.y]) + local @ np.array([[c, s], [-s, c]])


def bounding_radius(o: Obstacle) -> float:
    """Radius of the obstacle's bounding circle about its centre, m."""
    return math.hypot(0.5 * o.size[0], 0.5 * o.size[1]) if o.is_box else o.radius


def box_offset(o: Obstacle, x, y) -> tuple[np.ndarray, np.ndarray]:
    """The offset d = p - q(p) of points from the box's nearest point, m, world.

    Args:
        o: a box.
        x: points' x, m, world (any shape).
        y: points' y, same shape.

    Returns:
        (dx, dy), each of the points' shape; 0 inside the box.
    """
    c, s, hx, hy = _axes(o)
    rx, ry = np.asarray(x, float) - o.x, np.asarray(y, float) - o.y
    u, v = c * rx + s * ry, -s * rx + c * ry
    eu, ev = u - np.clip(u, -hx, hx), v - np.clip(v, -hy, hy)
    return c * eu - s * ev, s * eu + c * ev


def box_offset_jacobian(o: Obstacle, x: float, y: float) -> np.ndarray:
    """d(d)/d(p) of ``box_offset`` at one point (the module's docstring).

    Args:
        o: a box.
        x: m, world.
        y: m, world.

    Returns:
        (2, 2) Jacobian, dimensionless; rows dx, dy, columns x, y.
    """
    c, s, hx, hy = _axes(o)
    rx, ry = x - o.x, y - o.y
    mu = 1.0 if abs(c * rx + s * ry) > hx else 0.0
    mv = 1.0 if abs(-s * rx + c * ry) > hy else 0.0
    R = np.array([[c, -s], [s, c]])
    return (R * np.array([mu, mv])) @ R.T


def point_gap(o: Obstacle, x, y) -> np.ndarray:
    """Signed distance from points to the obstacle's footprint, m (negative inside).

    Args:
        o: the obstacle.
        x: points' x, m, world (any shape).
        y: points' y, same shape.

    Returns:
        Distances, the points' shape; inside, minus the depth to the nearest side.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    if not o.is_box:
        return np.hypot(x - o.x, y - o.y) - o.radius
    c, s, hx, hy = _axes(o)
    rx, ry = x - o.x, y - o.y
    u, v = np.abs(c * rx + s * ry) - hx, np.abs(-s * rx + c * ry) - hy
    outside = np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0))
    return np.where((u < 0.0) & (v < 0.0), np.maximum(u, v), outside)


def grown_outline(o: Obstacle, margin: float, samples: int = 8) -> np.ndarray:
    """The footprint's outline grown by `margin` (a box's with rounded corners), m, world.

    Args:
        o: the obstacle.
        margin: m, >= 0.
        samples: points per quarter turn.

    Returns:
        (K, 2) outline, counter-clockwise.
    """
    if not o.is_box:
        th = np.linspace(0.0, 2 * np.pi, 4 * samples, endpoint=False)
        r = o.radius + margin
        return np.stack([o.x + r * np.cos(th), o.y + r * np.sin(th)], -1)
    c, s, hx, hy = _axes(o)
    pts = []
    for k, (u, v) in enumerate(((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))):
        th = np.linspace(k * np.pi / 2, (k + 1) * np.pi / 2, samples)
        pts.append(np.stack([u + margin * np.cos(th), v + margin * np.sin(th)], -1))
    local = np.concatenate(pts)
    return np.array([o.x, o.y]) + local @ np.array([[c, s], [-s, c]])


def rect_corners(centres: np.ndarray, psi: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """Corners of rectangles (rear, front, half_width) about points, m, world.

    Args:
        centres: (..., K, 2) each rectangle's reference point (an axle midpoint), m.
        psi: (..., K) headings, rad.
        rects: (K, 3) rear, front, half_width, m, along and across the heading.

    Returns:
        (..., K, 4, 2) corners, counter-clockwise.
    """
    rects = np.asarray(rects, float)
    a = np.stack([rects[:, 0], rects[:, 1], rects[:, 1], rects[:, 0]], -1)
    b = np.stack([-rects[:, 2], -rects[:, 2], rects[:, 2], rects[:, 2]], -1)
    c, s = np.cos(psi)[..., None], np.sin(psi)[..., None]
    cx, cy = np.asarray(centres, float)[..., 0, None], np.asarray(centres, float)[..., 1, None]
    return np.stack([cx + c * a - s * b, cy + s * a + c * b], -1)


def _vertex_edge_distance(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Smallest distance from the vertices of P to the edges of the closed polygon Q."""
    e0 = Q[..., None, :, :]
    e = np.roll(Q, -1, axis=-2)[..., None, :, :] - e0
    w = P[..., :, None, :] - e0
    ee = np.maximum(np.sum(e * e, -1), 1e-300)
    t = np.clip(np.sum(w * e, -1) / ee, 0.0, 1.0)
    return np.hypot(*np.moveaxis(w - t[..., None] * e, -1, 0)).min(axis=(-2, -1))


def _overlap(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Smallest interval overlap over P's edge normals (separating-axis test), m."""
    e = np.roll(P, -1, axis=-2) - P
    n = np.stack([-e[..., 1], e[..., 0]], -1)
    n = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-300)
    pp = np.einsum("...vd,...kd->...vk", P, n)
    qq = np.einsum("...vd,...kd->...vk", Q, n)
    ov = np.minimum(pp.max(-2) - qq.min(-2), qq.max(-2) - pp.min(-2))
    return ov.min(-1)


def polygon_gap(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Signed distance between convex polygons, m: the gap, or minus the penetration.

    Disjoint polygons are as far apart as their nearest vertex-edge pair;
    overlapping ones get minus their smallest separating-axis overlap (the
    penetration depth). A two-vertex polygon is a segment.

    Args:
        P: (..., V, 2) vertices in order, m, world.
        Q: (..., W, 2) vertices in order, broadcasting with P's batch dimensions.

    Returns:
        (...) signed distances, m.
    """
    P, Q = np.asarray(P, float), np.asarray(Q, float)
    depth = np.minimum(_overlap(P, Q), _overlap(Q, P))
    gap = np.minimum(_vertex_edge_distance(P, Q), _vertex_edge_distance(Q, P))
    return np.where(depth > 0.0, -depth, gap)


def _closest_on_polygon(pt: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """The point of the closed polygon Q's boundary nearest to pt."""
    e0, e = Q, np.roll(Q, -1, axis=0) - Q
    t = np.clip(np.sum((pt - e0) * e, -1) / np.maximum(np.sum(e * e, -1), 1e-300), 0.0, 1.0)
    c = e0 + t[:, None] * e
    return c[int(np.argmin(np.hypot(*(c - pt).T)))]


def closest_points(P: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The nearest pair of points of two disjoint convex polygons, and their distance, m.

    Disjoint convex polygons are nearest at a vertex of one and the other's
    boundary. Overlapping ones have no such pair: the distance is 0 and the
    points are P's and Q's first vertices (callers test the distance first).

    Args:
        P: (V, 2) vertices in order, m, world.
        Q: (W, 2) vertices in order.

    Returns:
        (2,) point of P, (2,) point of Q, distance.
    """
    if float(polygon_gap(P, Q)) <= 0.0:
        return P[0], Q[0], 0.0
    best = (P[0], Q[0], math.inf)
    for A, B, flip in ((P, Q, False), (Q, P, True)):
        for v in A:
            c = _closest_on_polygon(v, B)
            dist = math.hypot(*(c - v))
            if dist < best[2]:
                best = (c, v, dist) if flip else (v, c, dist)
    return best


def hull_box_gaps(hull, axles, psi, o: Obstacle) -> np.ndarray:
    """Signed distance of each rectangle of a chain's hull to a box, m (negative: overlap).

    Args:
        hull: the chain's ``chain.Hull`` (its element and rect arrays).
        axles: (..., N+1, 2) axle midpoints, m, world, tractor first.
        psi: (..., N+1) headings, rad.
        o: a box.

    Returns:
        (..., P) signed distances, one per rectangle.
    """
    axles, psi = np.asarray(axles, float), np.asarray(psi, float)
    corners = rect_corners(axles[..., hull.element, :], psi[..., hull.element], hull.rect)
    return polygon_gap(corners, box_corners(o))


def hull_gaps(hull, axles, psi, o: Obstacle) -> np.ndarray:
    """Signed distance of each rectangle of a chain's hull to any obstacle, m (negative: overlap).

    The one home of the hull-to-footprint gap: a box's by ``hull_box_gaps``, a
    cylinder's as the rectangle's distance to its centre less its radius.

    Args:
        hull: the chain's ``chain.Hull``.
        axles: (..., N+1, 2) axle midpoints, m, world, tractor first.
        psi: (..., N+1) headings, rad.
        o: the obstacle.

    Returns:
        (..., P) signed distances, one per rectangle.
    """
    if o.is_box:
        return hull_box_gaps(hull, axles, psi, o)
    return hull.distances(axles, psi, (o.x, o.y)) - o.radius


def obstacle_table(obstacles) -> np.ndarray:
    """(M, 3) x, y, radius of obstacles (the ``obstacles`` key; a box's radius is NaN)."""
    return np.array([[o.x, o.y, np.nan if o.is_box else o.radius] for o in obstacles],
                    float).reshape(-1, 3)


def log_tables(obstacles) -> dict[str, np.ndarray]:
    """The log's ``obstacles`` table, and ``obstacle_boxes`` (length, width, yaw) with a box."""
    out = {"obstacles": obstacle_table(obstacles)}
    if any(o.is_box for o in obstacles):
        out["obstacle_boxes"] = np.array(
            [[*o.size, o.yaw] if o.is_box else [np.nan] * 3 for o in obstacles], float)
    return out


def log_obstacles(arrays: dict[str, np.ndarray]) -> tuple:
    """The obstacles' footprints from a run's log (its ``obstacles`` and ``obstacle_boxes``).

    Args:
        arrays: trajectory arrays.

    Returns:
        One ``Obstacle`` per row (heights are not logged: the default).
    """
    table = np.asarray(arrays["obstacles"], float).reshape(-1, 3)
    boxes = np.asarray(arrays.get("obstacle_boxes", np.full((len(table), 3), np.nan)),
                       float).reshape(-1, 3)
    return tuple(Obstacle(float(x), float(y), float(r)) if np.isnan(b[0]) else
                 Obstacle(float(x), float(y), shape="box", size=(float(b[0]), float(b[1])),
                          yaw=float(b[2]))
                 for (x, y, r), b in zip(table, boxes, strict=True))
