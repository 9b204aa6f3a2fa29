"""The planner's feasibility test of rollouts: clearance, bounds, hitch angles, tractor limits.

The search's own check, vectorised over primitives and samples; the final
plan is re-checked independently (``check.py``) by ``chain.Hull`` at 2 cm.
Between two samples a hull corner moves by at most a few centimetres; half
of the largest such move is added to the clearance, so that a gap that
opens only between samples is not trusted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from marv_mujoco.controllers import chain, footprints

from .problem import Problem
from .propagate import Rollout

NEAR = 0.2  # m beyond the clearance (more than half any step between samples)


@dataclass(frozen=True)
class World:
    """The obstacles and limits of a problem, as arrays.

    Attributes:
        problem: the problem.
        clearance: m.
        discs: (M, 3) cylinders' x, y, radius, m.
        boxes: (Q, 4, 2) boxes' corners, m, world.
        box_centres: (Q, 2) m.
        box_radii: (Q,) m, each box's bounding radius.
        gamma: rad, the hitch limit (the problem's, or a start's relief).
    """

    problem: Problem
    clearance: float
    discs: np.ndarray
    boxes: np.ndarray
    box_centres: np.ndarray
    box_radii: np.ndarray
    gamma: float = math.inf

    @classmethod
    def of(cls, problem: Problem, clearance: float) -> World:
        """The arrays of a problem's obstacles."""
        cyl = [o for o in problem.obstacles if not o.is_box]
        box = [o for o in problem.obstacles if o.is_box]
        discs = np.array([(o.x, o.y, o.radius) for o in cyl], float).reshape(-1, 3)
        corners = np.array([footprints.box_corners(o) for o in box], float).reshape(-1, 4, 2)
        return cls(problem, clearance, discs, corners,
                   np.array([(o.x, o.y) for o in box], float).reshape(-1, 2),
                   np.array([footprints.bounding_radius(o) for o in box], float),
                   problem.limits.gamma)

    def near(self, centre, radius: float) -> World:
        """Only the obstacles that may come within `radius` of `centre` (m)."""
        c = np.asarray(centre, float)
        dk = np.hypot(*(self.discs[:, :2] - c).T) - self.discs[:, 2] < radius
        db = np.hypot(*(self.box_centres - c).T) - self.box_radii < radius
        return replace(self, discs=self.discs[dk], boxes=self.boxes[db],
                       box_centres=self.box_centres[db], box_radii=self.box_radii[db])


def hull_corners(axles: np.ndarray, psi: np.ndarray, hull: chain.Hull) -> np.ndarray:
    """(..., P, 4, 2) corners of every hull rectangle, m, world."""
    return footprints.rect_corners(axles[..., hull.element, :], psi[..., hull.element], hull.rect)


def gaps(r: Rollout, world: World, corners: np.ndarray | None = None) -> np.ndarray:
    """(B, K+1) the smallest gap of any hull rectangle to any obstacle or bound, m.

    Args:
        r: the rollouts.
        world: the obstacles and bounds.
        corners: the rollouts' ``hull_corners``, if already computed.
    """
    p = world.problem
    hull = p.hull
    if corners is None:
        corners = hull_corners(r.axles, r.psi, hull)
    x0, x1, y0, y1 = p.bounds
    cx, cy = corners[..., 0], corners[..., 1]
    out = np.minimum.reduce([cx - x0, x1 - cx, cy - y0, y1 - cy]).min(axis=(-2, -1))
    if len(world.discs):
        d = world.discs[:, :2] - r.axles[..., hull.element, None, :]  # (B, K, P, M, 2)
        c = np.cos(r.psi[..., hull.element])[..., None]
        s = np.sin(r.psi[..., hull.element])[..., None]
        along, across = c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]
        rect = np.repeat(hull.rect[:, None, :], len(world.discs), axis=1).reshape(-1, 3)
        shape = along.shape
        dist = chain.rect_distances(along.reshape(*shape[:-2], -1),
                                    across.reshape(*shape[:-2], -1), rect).reshape(shape)
        out = np.minimum(out, (dist - world.discs[:, 2]).min(axis=(-2, -1)))
    if len(world.boxes):
        out = np.minimum(out, _box_gaps(corners, world))
    return out


def _box_gaps(corners: np.ndarray, world: World) -> np.ndarray:
    """(B, K+1) the smallest gap of the hull rectangles to the boxes, m.

    A rectangle whose bounding circle is clear of a box by more than the
    clearance plus NEAR is not tested exactly: the gap of its centre to the
    box less the circle's radius, a lower bound of the true one, stands in
    (it cannot decide feasibility).
    """
    centre = corners.mean(axis=-2)  # (B, K, P, 2)
    radius = np.hypot(*(corners[..., 0, :] - centre).T).T
    q = world.boxes
    sides = (q[:, 1] - q[:, 0], q[:, 3] - q[:, 0])  # (Q, 2) each; corners counter-clockwise
    rel = centre[..., None, :] - world.box_centres  # (B, K, P, Q, 2)
    out = []
    for e in sides:  # the centre's offset beyond the box's half length along each side
        half = 0.5 * np.hypot(*e.T)
        along = e / np.maximum(2.0 * half, 1e-300)[:, None]
        out.append(np.maximum(np.abs(np.sum(rel * along, axis=-1)) - half, 0.0))
    gap = np.hypot(*out) - radius[..., None]  # (B, K, P, Q)
    near = gap < world.clearance + NEAR
    for j in np.nonzero(near.any(axis=(0, 1, 2)))[0]:
        gap[..., j][near[..., j]] = footprints.polygon_gap(corners[near[..., j]], q[j])
    return gap.min(axis=(-2, -1))


def feasible(r: Rollout, world: World) -> np.ndarray:
    """(B,) whether each rollout keeps the clearance, the hitch-angle and tractor limits."""
    lim = world.problem.limits
    corners = hull_corners(r.axles, r.psi, world.problem.hull)
    step = np.hypot(*np.diff(corners, axis=1).T).max() if corners.shape[1] > 1 else 0.0
    ok = (gaps(r, world, corners) >= world.clearance + 0.5 * step).all(axis=1)
    gam = np.abs(r.psi[..., :-1] - r.psi[..., 1:])
    ok &= (gam <= world.gamma).all(axis=(1, 2)) if gam.size else ok
    half = 0.5 * lim.track * np.abs(r.w0)
    ok &= ((np.abs(r.u0) + half) * lim.speed <= lim.wheel_speed).all(axis=1)
    ok &= (np.abs(r.w0) * lim.speed <= lim.turn_rate).all(axis=1)
    return ok
