"""How close the chain came to each obstacle, from a run's log: its centre line and its hull.

Both backends log the same poses, so both report these numbers the same way
(``metrics.run_summary`` puts them in the summary; a study may read each
obstacle's gap).
"""

from __future__ import annotations

import math

import numpy as np

from marv_mujoco.controllers import chain, footprints
from marv_mujoco.models import robots


def logged_chain(log: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(T, N+1, 2) axle midpoints, m, world, and (T, N+1) headings, rad, tractor first."""
    tr, tp = log["tractor_pose"], log["trailer_poses"]
    return (np.concatenate([tr[:, None, :2], tp[:, :, :2]], axis=1),
            np.concatenate([tr[:, None, 2], tp[:, :, 2]], axis=1))


def chain_obstacle_clearance(log: dict[str, np.ndarray], geometry) -> float:
    """Smallest distance from an obstacle's surface to the chain's centre line, m.

    The centre line runs tractor axle -> hitch -> trailer axle -> ... -> PoI
    (``chain.centre_line``). The paper's law only keeps the PoI clear; this
    shows how close the rest of the vehicle came. It ignores the bodies' width.

    Args:
        log: trajectory arrays.
        geometry: the chain's ``MarvGeometry``.

    Returns:
        Minimum over time, obstacles and segments (inf without obstacles).
    """
    obs = footprints.log_obstacles(log)
    if not len(obs) or not len(log["t"]):
        return math.inf
    axles, psi = logged_chain(log)
    line = chain.centre_line(axles, psi, geometry, poi=log["poi"][:, :2])
    segments = np.stack([line[:, :-1], line[:, 1:]], axis=-2)  # (T, S, 2, 2)
    return min(float(footprints.polygon_gap(segments, footprints.box_corners(o)).min())
               if o.is_box else float(chain.polyline_distance(line, (o.x, o.y)).min() - o.radius)
               for o in obs)


def hull_obstacle_gaps(log: dict[str, np.ndarray], n_trailers: int) -> list[float]:
    """Each obstacle's smallest distance from its surface to the chain's collision hull, m.

    The hull is ``models.robots.chain_hull``'s rectangles (the collision geoms
    seen from above), placed from the logged poses, so both backends report it.

    Args:
        log: trajectory arrays.
        n_trailers: N.

    Returns:
        One minimum over time and rectangles per logged obstacle, in their order
        (inf without a logged step); negative where a rectangle reached into it.
    """
    obs = footprints.log_obstacles(log)
    if not len(log["t"]):
        return [math.inf] * len(obs)
    hull = chain.Hull(robots.chain_hull(n_trailers))
    axles, psi = logged_chain(log)
    return [float(footprints.hull_gaps(hull, axles, psi, o).min()) for o in obs]


def hull_obstacle_clearance(log: dict[str, np.ndarray], n_trailers: int) -> float:
    """The least of ``hull_obstacle_gaps``, m (inf without obstacles)."""
    return min(hull_obstacle_gaps(log, n_trailers), default=math.inf)
