"""Which point of the chain a run's goal is of, and that point's pose.

A goal (``[run] goal``, ``goal_heading``) is of the PoI, ``run.goal_element =
"poi"`` (the default: the PoI's position and the last trailer's heading), or of
the tractor, ``"tractor"`` (its axle midpoint, the point ``[initial] pose``
places, and its heading psi_0). This module is the one home of that choice: the
judge, the summary and the batched judge read the element's pose from a state
with :func:`element_pose`, and the planner and the planned scenario's checks
place a tractor goal's straight chain with :func:`poi_goal`.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from marv_mujoco.controllers import chain
from marv_mujoco.controllers.params import MarvGeometry

POI = "poi"
TRACTOR = "tractor"
ELEMENTS = (POI, TRACTOR)
# How a verdict or a message names each element.
NAMES = MappingProxyType({POI: "PoI", TRACTOR: "tractor"})


def element_pose(element: str, tractor, psi, poi) -> tuple[np.ndarray, np.ndarray]:
    """The goal element's position and heading, of one chain or of a batch.

    Args:
        element: ``POI`` or ``TRACTOR``.
        tractor: (..., 2) the tractor's axle midpoint, m, world (a heading column
            beyond, as the log's ``tractor_pose``, is ignored).
        psi: (..., N+1) headings, rad, tractor first.
        poi: (..., 2) the PoI, m, world (a height column beyond is ignored).

    Returns:
        ((..., 2) position, m, world; (...,) heading, rad): the tractor's axle
        and psi_0, or the PoI and the last trailer's psi_N.
    """
    psi = np.asarray(psi, float)
    if element == TRACTOR:
        return np.asarray(tractor, float)[..., :2], psi[..., 0]
    return np.asarray(poi, float)[..., :2], psi[..., -1]


def poi_goal(element: str, x: float, y: float, heading: float,
             geometry: MarvGeometry) -> tuple[float, float]:
    """Where the PoI is when the goal's element is at (x, y), the chain straight.

    A PoI goal is its own answer. For a tractor goal it is the PoI of the
    straight chain (every hitch angle 0, every heading ``heading``) whose
    tractor axle is at (x, y): the pose a parked arrival has exactly, and one
    way of arriving where the hitches may stay bent.

    Args:
        element: ``POI`` or ``TRACTOR``.
        x: m, world, the goal's position.
        y: m, world.
        heading: rad, the goal's heading (a straight chain's every heading).
        geometry: the chain's lengths.

    Returns:
        (x, y) of the PoI, m, world.
    """
    if element != TRACTOR:
        return float(x), float(y)
    psi = np.full(geometry.n_trailers + 1, float(heading))
    px, py = chain.poi_of(float(x), float(y), psi, geometry)
    return float(px), float(py)
