"""The plan rolled out at 2 cm, and its independent check by ``chain.Hull``.

The search trusts its own vectorised test (``collision``); a plan is
returned only once this module has rolled its moves out again, from the
start, at ``FINAL_STEP``, and found every sample clear: each hull rectangle's
distance to each cylinder (``chain.Hull.distances``) and each box
(``footprints.hull_gaps``) at least the clearance, every corner inside
the bounds, every |gamma_i| within the limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marv_mujoco.controllers import chain, footprints, maneuver

from . import propagate
from .problem import Plan, Problem


@dataclass(frozen=True)
class Rolled:
    """A move list rolled out from the start.

    Attributes:
        s: (K,) reference-point progress, m.
        direction: (K,) +1 / -1 (the start's: the first move's).
        axles: (K, N+1, 2) m, world.
        psi: (K, N+1) rad.
        poi: (K, 2) m, world.
        refs: per move, its driven point's samples (M, 2), m, world.
    """

    s: np.ndarray
    direction: np.ndarray
    axles: np.ndarray
    psi: np.ndarray
    poi: np.ndarray
    refs: tuple


def rollout_plan(problem: Problem, moves, ds: float) -> Rolled:
    """Roll (direction, curvature, length) moves out from the problem's start.

    Args:
        problem: the problem.
        moves: the moves in order.
        ds: m, the largest step of any axle midpoint or the PoI between samples.
    """
    geom = problem.geometry
    st = problem.start
    x0, y0, psi = st.x, st.y, np.array(st.psi, float)
    theta, last = float(psi[-1]) + math.pi, 0
    first_dir = moves[0][0] if moves else 1
    axles = [chain.axle_positions(x0, y0, psi, geom)]
    heads, pois = [psi], [np.array(chain.poi_of(x0, y0, psi, geom))]
    s_list, d_list, refs = [0.0], [first_dir], []
    s = 0.0
    for direction, kappa, length in moves:
        step = ds
        for _ in range(4):  # finer until no axle (nor the PoI) moves more than ds a sample
            if direction > 0:
                r = propagate.forward(np.array([x0]), np.array([y0]), psi[None],
                                      np.array([kappa]), length, step, geom)
            else:
                th = theta if last < 0 else float(psi[-1]) + math.pi
                px, py = pois[-1]
                r = propagate.backward(np.array([px]), np.array([py]), np.array([th]), psi[None],
                                       np.array([kappa]), length, step, geom)
            moved = float(np.hypot(*np.diff(r.axles[0], axis=0).T).max())
            if moved <= ds * (1 + 1e-9):
                break
            step *= 0.98 * ds / moved
        refs.append(r.ref[0])
        k = r.psi.shape[1] - 1
        axles += list(r.axles[0, 1:])
        heads += list(r.psi[0, 1:])
        pois += list(r.poi[0, 1:])
        s_list += list(s + r.ds[0] * np.arange(1, k + 1))
        d_list += [direction] * k
        s += length
        x0, y0 = float(r.axles[0, -1, 0, 0]), float(r.axles[0, -1, 0, 1])
        psi, theta, last = r.psi[0, -1].copy(), float(r.theta[0, -1]), direction
    return Rolled(np.array(s_list), np.array(d_list), np.array(axles), np.array(heads),
                  np.array(pois), tuple(refs))


@dataclass(frozen=True)
class Relief:
    """The start's own breach of the limits, tolerated while the chain leaves it.

    A replan starts wherever the chain is, which may be nearer an obstacle
    than the clearance, or bent past the planned hitch limit. Until the
    chain first keeps both limits, the plan may keep that breach, no worse
    (by a slack of the search's); from then on the limits hold.

    Attributes:
        clearance: m, the gap kept until then.
        gamma: rad, the hitch limit until then.
    """

    clearance: float = math.inf
    gamma: float = 0.0


def _bounds_gap(r: Rolled, problem: Problem) -> np.ndarray:
    """(K,) m, how far inside the map's bounds every hull corner stays."""
    hull = problem.hull
    corners = footprints.rect_corners(r.axles[:, hull.element], r.psi[:, hull.element], hull.rect)
    x0, x1, y0, y1 = problem.bounds
    return np.minimum.reduce([corners[..., 0] - x0, x1 - corners[..., 0],
                              corners[..., 1] - y0, y1 - corners[..., 1]]).min(axis=(1, 2))


def _measure(r: Rolled, problem: Problem):
    """Each obstacle's (K,) gap, the (K,) bounds gap and the (K,) largest |gamma_i|."""
    per = [footprints.hull_gaps(problem.hull, r.axles, r.psi, o).min(axis=-1)
           for o in problem.obstacles]
    gam = (np.abs(chain.hitch_angles_batch(r.psi)).max(axis=1) if problem.geometry.n_trailers
           else np.zeros(len(r.s)))
    return per, _bounds_gap(r, problem), gam


def margins(r: Rolled, problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """(K,) the smallest gap to any obstacle or bound, m, and (K,) the largest |gamma_i|, rad."""
    per, inside, gam = _measure(r, problem)
    return np.minimum.reduce([*per, inside]), gam


def violations(r: Rolled, problem: Problem, clearance: float,
               relief: Relief = Relief()) -> list[str]:
    """What the rolled-out chain breaks, one line per kind (empty: nothing).

    Args:
        r: the rolled-out plan.
        problem: its problem.
        clearance: m.
        relief: the start's breach, tolerated over the plan's first metres.
    """
    out = []
    per, inside, gam = _measure(r, problem)
    gap = np.minimum.reduce([*per, inside])
    met = np.nonzero((gap >= clearance) & (gam <= problem.limits.gamma))[0]
    early = np.arange(len(r.s)) < (met[0] if len(met) else len(r.s))
    need = np.where(early, min(clearance, relief.clearance), clearance)
    for o, g in zip(problem.obstacles, per, strict=True):
        k = int(np.argmin(g - need))
        if g[k] < need[k] - 1e-9:
            out.append(f"{g[k]:.3f} m from the obstacle at ({o.x:g}, {o.y:g}) at "
                       f"{r.s[k]:.2f} m (clearance {need[k]:g} m)")
            break
    if (inside < need - 1e-9).any():
        k = int(np.argmin(inside - need))
        out.append(f"{inside[k]:.3f} m inside the map's bounds at {r.s[k]:.2f} m")
    if problem.geometry.n_trailers:
        limit = np.where(early, max(problem.limits.gamma, relief.gamma), problem.limits.gamma)
        if (gam > limit + 1e-9).any():
            k = int(np.argmax(gam - limit))
            out.append(f"|gamma| {math.degrees(gam[k]):.1f} deg at {r.s[k]:.2f} m "
                       f"(limit {math.degrees(limit[k]):.1f} deg)")
    return out


def to_plan(r: Rolled, moves, planning_time: float, expansions: int) -> Plan:
    """The Plan of a checked rollout: one segment per move."""
    segs = tuple(maneuver.Segment(np.asarray(ref), maneuver.FORWARD if d > 0 else maneuver.BACKWARD,
                                  "line" if k == 0.0 else "arc")
                 for (d, k, _l), ref in zip(moves, r.refs, strict=True))
    return Plan(segs, r.s, r.direction, r.axles, r.psi, r.poi, planning_time, expansions)
