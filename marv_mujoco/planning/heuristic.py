"""The search's distance-to-go: an obstacle-aware grid distance of the PoI to the goal.

A chamfer distance (8-neighbour, exact for straight and diagonal moves) over
the map's cells, grown from the goal through the cells whose centres lie
farther than the chain's half width plus the clearance from every
obstacle. It ignores the chain's turning limits and so underestimates in
the open; it sees walls and dead ends, which a straight-line distance does not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marv_mujoco.controllers import footprints

from .problem import Problem

SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class GridDistance:
    """Distance from each cell to the goal cell, m (inf where walled off).

    Attributes:
        origin: (x_min, y_min) of the grid, m.
        cell: m.
        d: (nx, ny) distances, m.
    """

    origin: tuple[float, float]
    cell: float
    d: np.ndarray

    def at(self, x: float, y: float) -> float:
        """The distance at a point, m (the nearest cell's; inf outside the grid)."""
        i = int(math.floor((x - self.origin[0]) / self.cell))
        j = int(math.floor((y - self.origin[1]) / self.cell))
        if 0 <= i < self.d.shape[0] and 0 <= j < self.d.shape[1]:
            return float(self.d[i, j])
        return math.inf


def grid_distance(problem: Problem, clearance: float, cell: float) -> GridDistance:
    """The grid distance of a problem's map to its goal.

    Args:
        problem: the problem (its bounds, obstacles and goal).
        clearance: m.
        cell: m, the grid's spacing.
    """
    x0, x1, y0, y1 = problem.bounds
    nx, ny = max(1, math.ceil((x1 - x0) / cell)), max(1, math.ceil((y1 - y0) / cell))
    gx, gy = np.meshgrid(x0 + cell * (np.arange(nx) + 0.5), y0 + cell * (np.arange(ny) + 0.5),
                         indexing="ij")
    grow = float(np.min(problem.hull.rect[:, 2])) + clearance
    free = np.ones((nx, ny), bool)
    for o in problem.obstacles:
        free &= footprints.point_gap(o, gx, gy) > grow - 0.5 * cell
    d = np.full((nx + 2, ny + 2), np.inf)
    gi = min(max(int((problem.goal.x - x0) / cell), 0), nx - 1)
    gj = min(max(int((problem.goal.y - y0) / cell), 0), ny - 1)
    d[gi + 1, gj + 1] = 0.0
    inner = d[1:-1, 1:-1]
    moves = [(di, dj, cell * (SQRT2 if di and dj else 1.0))
             for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
    for _ in range(4 * (nx + ny) + 16):
        best = inner.copy()
        for di, dj, c in moves:
            np.minimum(best, d[1 + di:nx + 1 + di, 1 + dj:ny + 1 + dj] + c, out=best)
        best[~free] = np.inf
        best[gi, gj] = 0.0
        if np.array_equal(best, inner):
            break
        inner[...] = best
    return GridDistance((x0, y0), cell, inner.copy())
