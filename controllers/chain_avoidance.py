"""Obstacle avoidance for every element of the chain, above the PoI's law of ``avoidance``.

The paper's NSB law (eqs. (20)-(25)) keeps only the PoI clear. Here each pair
of a rectangle of an element's collision hull (tractor, trailer i; the
models' collision geoms, ``models.robots.chain_hull``) and an obstacle gets a
task on the rectangle's point closest to the obstacle's centre.

Task of element i and obstacle k. With p* that closest point (a material
point of the body, at (along, across) in the element's frame), d = |p* - o_k|
and r = (p* - o_k) / d,

    d_dot = r . p*_dot = r^T J_p V,

where J_p (``chain.body_point_jacobian``) maps the PoI velocity V through
eqs. (17)-(19) and the inverse transmission of eq. (5) to the point's velocity.
(The closest point slides along the rectangle's edge as the body moves, but
that sliding is perpendicular to r, so it adds nothing to d_dot.) The task's
potential is eq. (20)'s, isotropic, in d and scaled so that its level set
U = U_d lies at the element clearance c from the obstacle's surface:

    U_ik = exp(-(d / a_ik)^n),   a_ik = (radius_k + c) / (-ln U_d)^(1/n).

Hitch terms. Pushing the elements away can fold the chain, so each hitch angle
gets a term of the same shape in its margin m = hitch_hold - |gamma_i|, with
gamma_i_dot = w_{i-1} - w_i linear in V (``chain.element_velocity_maps``).

Composition. The terms are summed into one chain task, each faded in by the
activation weight of ``avoidance`` (sigma(U) U, C1, zero below
U_d / onset_ratio, so pruning the pairs that are out of range is exact):

    U_c = sum sigma(U) U,   J_c = sum d(sigma U)/dU dU/dd r^T J_p  (and the hitch terms').

Every term is at most U_c, so holding U_c <= U_d holds every element's
clearance at c or more and every hitch below hitch_hold. The chain task gets
the PoI law's repaired eq. (25) (``avoidance.compose``): continuous activation
sigma(U_c), the repulsive part only, and the circulation floor along its level
set, which escapes the local minimum where the PoI law drives straight into the
task. The floor runs the way along the level set that advances along the
path, so it never turns the chain back; where the level set runs nearly
across the path it keeps its previous direction (the sign of
tau = (-J_y, J_x) would not do: J_c flips where an obstacle passes beside an
axle, since there d_dot = -w_i along). There is no floor while a hitch term
leads.

The chain task sits above the PoI's: its secondary input is the PoI law's
output, so where no term is in range the result is that output exactly. Its
pseudo-inverse is damped so that the primary velocity stays below
max_speed_ratio |V_e| (|J_c| is small where an obstacle lies beside an axle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import avoidance, chain, footprints
from .params import AvoidanceDesign, MarvGeometry, Obstacle, PotentialParams

# Where |tau . path direction| is below this (the level set within about 12 deg of
# across the path) the floor keeps its previous direction.
COMMIT_SINE = 0.2


def closest_footprint_point(axle, psi_i: float, footprint,
                            centre) -> tuple[float, float, np.ndarray, float]:
    """The point of an element's footprint rectangle closest to a point.

    Args:
        axle: (2,) the element's axle midpoint, m, world.
        psi_i: its heading, rad.
        footprint: (rear, front, half_width), m, in the element's frame (x forward
            from the axle midpoint).
        centre: (2,) the point, m, world (an obstacle's centre).

    Returns:
        along and across (m, element frame), the point (2,) in the world, and its
        distance to `centre`, m (0 when `centre` is inside the rectangle).
    """
    rear, front, half_width = footprint
    c, s = math.cos(psi_i), math.sin(psi_i)
    dx, dy = centre[0] - axle[0], centre[1] - axle[1]
    along = min(max(c * dx + s * dy, rear), front)
    across = min(max(-s * dx + c * dy, -half_width), half_width)
    px = axle[0] + along * c - across * s
    py = axle[1] + along * s + across * c
    return along, across, np.array([px, py]), math.hypot(centre[0] - px, centre[1] - py)


def closest_box_point(axle, psi_i: float, footprint,
                      o) -> tuple[float, float, np.ndarray, np.ndarray, float]:
    """The point of an element's footprint rectangle closest to a box, and the box's.

    Args:
        axle: (2,) the element's axle midpoint, m, world.
        psi_i: its heading, rad.
        footprint: (rear, front, half_width), m, in the element's frame.
        o: the box (``params.Obstacle``).

    Returns:
        along and across (m, element frame) of the rectangle's point, the point (2,)
        and the box's nearest point (2,) in the world, and their distance, m (0 when
        they overlap).
    """
    corners = footprints.rect_corners(np.asarray(axle, float)[None], np.array([psi_i]),
                                      np.asarray(footprint, float)[None])[0]
    pt, q, dist = footprints.closest_points(corners, footprints.box_corners(o))
    c, s = math.cos(psi_i), math.sin(psi_i)
    dx, dy = float(pt[0]) - axle[0], float(pt[1]) - axle[1]
    return c * dx + s * dy, -s * dx + c * dy, np.asarray(pt, float), np.asarray(q, float), dist


def element_scale(radius, clearance: float, p: PotentialParams):
    """a_ik of the element potential: its U = U_d level set at `clearance` off the surface, m.

    Args:
        radius: the obstacle's radius, m (or an array of them).
        clearance: the element clearance c, m.
        p: potential parameters (n, U_d).

    Returns:
        (radius + clearance) / (-ln U_d)^(1/n), m (elementwise).
    """
    return (radius + clearance) / (-math.log(p.U_d)) ** (1.0 / p.n)


def faded(u: float, p: PotentialParams, d: AvoidanceDesign) -> tuple[float, float]:
    """sigma(U) U and its derivative with respect to U (C1 across the activation band).

    Args:
        u: a potential value.
        p: potential parameters (U_d).
        d: design parameters (onset_ratio).

    Returns:
        (sigma U, d(sigma U)/dU), both dimensionless.
    """
    sigma = avoidance.activation_weight(u, p, d)
    if u >= p.U_d or sigma <= 0.0:
        return sigma * u, sigma
    z = math.log(u * d.onset_ratio / p.U_d) / math.log(d.onset_ratio)
    return sigma * u, sigma + 6.0 * z * (1.0 - z) / math.log(d.onset_ratio)


@dataclass(frozen=True)
class ChainTask:
    """The summed element task at one instant.

    Attributes:
        U: U_c, the summed faded potential (0 when no element is in range).
        J: (2,) its gradient with respect to the PoI velocity, s/m.
        terms: number of terms in range: (hull rectangle, obstacle) pairs and hitches.
        dominant: obstacle of the largest term, -1 - i for hitch i's, or -1 for none.
        clearance: m, smallest hull-to-surface distance over the pairs in range
            (inf with none).
    """

    U: float
    J: np.ndarray
    terms: int
    dominant: int
    clearance: float


def _pairs_in_range(ax: np.ndarray, reach: np.ndarray, obstacles, c: float, lo: float,
                    p: PotentialParams) -> tuple:
    """The (rectangle, obstacle) pairs whose bounding circles reach the onset radius.

    A box's potential reads the gap to its rectangle, a cylinder's the distance to
    its centre: both scales put U = U_d at the clearance c off the surface.

    Returns:
        (Q, 2) rectangle and obstacle indices, and (M,) each obstacle's scale a, m.
    """
    if not obstacles:
        return (), np.zeros(0)
    obs = np.array([(o.x, o.y, 0.0 if o.is_box else o.radius) for o in obstacles])
    extra = np.array([footprints.bounding_radius(o) if o.is_box else 0.0 for o in obstacles])
    scale = element_scale(obs[:, 2], c, p)
    # Bounding circles against each obstacle's onset radius (U = U_d / onset_ratio).
    gap = np.hypot(ax[:, 0, None] - obs[None, :, 0], ax[:, 1, None] - obs[None, :, 1])
    return np.argwhere(gap - reach[:, None] - extra[None, :] < scale * lo ** (1.0 / p.n)), scale


def _closest_pair(axle, psi_i: float, footprint, o) -> tuple:
    """The nearest pair of an element's rectangle and an obstacle.

    Returns:
        along and across (m, element frame), the rectangle's point, the obstacle's
        reference point (its centre, or a box's nearest point), their distance and
        the gap to the obstacle's surface, m.
    """
    if o.is_box:
        along, across, pt, ref, dist = closest_box_point(axle, psi_i, footprint, o)
        return along, across, pt, ref, dist, dist
    along, across, pt, dist = closest_footprint_point(axle, psi_i, footprint, (o.x, o.y))
    return along, across, pt, (o.x, o.y), dist, dist - o.radius


def chain_task(x0: float, y0: float, psi: np.ndarray, geom: MarvGeometry, hull: chain.Hull,
               obstacles: tuple[Obstacle, ...], p: PotentialParams,
               d: AvoidanceDesign) -> ChainTask:
    """Sum the terms of every hull rectangle and obstacle in range, and of the hitches.

    Pairs whose rectangle's bounding circle lies beyond the onset radius are
    pruned before any Jacobian is built; their faded potential is exactly 0.

    Args:
        x0: tractor axle midpoint x, m, world.
        y0: tractor axle midpoint y, m, world.
        psi: (N+1,) headings, rad, tractor first.
        geom: chain lengths.
        hull: the chain's collision hull.
        obstacles: static obstacles.
        p: potential parameters.
        d: design parameters (element_clearance, onset_ratio).

    Returns:
        The chain task.
    """
    axles = chain.axle_positions(x0, y0, psi, geom)
    elem, fp, reach = hull.element, hull.rect, hull.reach
    lo = -math.log(p.U_d / d.onset_ratio)
    c = d.element_clearance
    maps = None
    total, grad = 0.0, np.zeros(2)
    terms, dominant, best, clearance = 0, -1, 0.0, math.inf
    near, scale = _pairs_in_range(axles[elem], reach, obstacles, c, lo, p)
    for j, k in near:
        o, a, i = obstacles[k], float(scale[k]), elem[j]
        along, across, pt, ref, dist, surface = _closest_pair(axles[i], psi[i], fp[j], o)
        clearance = min(clearance, surface)
        u = math.exp(-(dist / a) ** p.n)
        su, slope = faded(u, p, d)
        if su <= 0.0:
            continue
        terms += 1
        total += su
        best, dominant = (su, int(k)) if su > best else (best, dominant)
        if dist <= 1e-12:  # the centre inside the rectangle: no direction to push
            continue
        if maps is None:
            maps = chain.element_velocity_maps(psi, geom)
        r = (pt - ref) / dist
        jp = chain.body_point_jacobian(psi[i], along, across, maps[i])
        du_dd = -p.n * dist ** (p.n - 1) / a ** p.n * u
        grad += (slope * du_dd) * (r @ jp)
    # Hitch-angle terms: each |gamma_i| held at hitch_hold, so that the pushes above do
    # not fold the chain. Their potential is the same shape in the margin m:
    # U = exp(-((m + m0) / a)^n), U = U_d at m = 0 and U_d / onset_ratio at m = band.
    hold = d.hitch_hold
    m0_a = (-math.log(p.U_d)) ** (1.0 / p.n)
    a = d.hitch_band / (lo ** (1.0 / p.n) - m0_a)
    for i in range(1, len(psi)):
        g = math.remainder(float(psi[i - 1]) - float(psi[i]), 2 * math.pi)
        if abs(g) <= hold - d.hitch_band:  # margin >= band: U <= U_d / onset_ratio, sigma 0
            continue
        z = max((hold - abs(g)) / a + m0_a, 0.0)  # past the potential's centre: U = 1
        u = math.exp(-z ** p.n)
        su, slope = faded(u, p, d)
        terms += 1
        total += su
        best, dominant = (su, -1 - i) if su > best else (best, dominant)
        if maps is None:
            maps = chain.element_velocity_maps(psi, geom)
        du_dm = -p.n * z ** (p.n - 1) / a * u
        grad += (slope * du_dm * -math.copysign(1.0, g)) * (maps[i - 1][1] - maps[i][1])
    return ChainTask(total, grad, terms, dominant, clearance)


def chain_avoid(v_in: np.ndarray, task: ChainTask, progress: np.ndarray, p: PotentialParams,
                d: AvoidanceDesign, v_min: float, v_cap: float,
                prev_floor: tuple[float, float] = (0.0, 0.0),
                prev_dominant: int = -1) -> tuple[np.ndarray, float, tuple[float, float]]:
    """Put the chain task above the PoI law's velocity (module docstring).

    Args:
        v_in: (2,) the PoI law's velocity, m/s, world.
        task: the chain task.
        progress: (2,) PoI velocity along the path in the direction of V_e (any length).
        p: potential parameters.
        d: design parameters.
        v_min: tangential speed floor while avoiding, m/s.
        v_cap: m/s, cap on the primary task's velocity.
        prev_floor: (2,) unit direction of the floor at the previous call, or zeros.
        prev_dominant: obstacle that direction belongs to.

    Returns:
        (2,) velocity, m/s, world; the activation weight; the floor's unit direction
        (zeros when no floor acts).
    """
    keep = np.asarray(prev_floor, float) if prev_dominant == task.dominant \
        and task.U >= p.U_d / d.release_ratio else np.zeros(2)
    sigma = avoidance.activation_weight(task.U, p, d) if task.terms else 0.0
    if sigma <= 0.0:
        return v_in, 0.0, (float(keep[0]), float(keep[1]))
    J = task.J
    jn = math.sqrt(float(J @ J))
    side = 0
    progress = np.asarray(progress, float) / math.hypot(progress[0], progress[1])
    if jn > 1e-12:
        # The floor runs along the level set, tau = (-J_y, J_x) / |J|, the way that
        # advances along the path; where tau is (nearly) across the path, it keeps
        # its previous direction. (J flips sign as an obstacle passes an axle, where
        # d_dot = -w_i along, so the sign of tau alone would not do.)
        tau = np.array([-J[1], J[0]]) / jn
        ahead = float(tau @ progress)
        if abs(ahead) > COMMIT_SINE:
            side = 1 if ahead > 0.0 else -1
        elif keep @ keep > 0.0:
            side = 1 if float(tau @ keep) >= 0.0 else -1
    # No floor while a hitch-angle term leads: sliding along that level set folds
    # the other hitches (measured: jackknifes with N = 5).
    floor = v_min if task.dominant >= 0 else 0.0
    out, side = avoidance.compose(J, task.U, v_in, sigma, side, p, floor, v_cap)
    f = side * tau if jn > 1e-12 and floor > 0.0 else np.zeros(2)
    return out, sigma, (float(f[0]), float(f[1]))
