"""Seeded random maps that a plan can solve by construction (``marv-sim study planning``).

One draw: a start (the tractor's axle pose, the chain straight) and a goal (the
PoI's position and the last trailer's heading, parked), at least
``MIN_SEPARATION`` apart inside a ``MAP_SIDE`` square map. On the *empty* map
the planner finds a corridor: start -> a random waypoint pose (not parked) ->
goal. Only then are the obstacles placed, pillars and walls (boxes), half of
them about the straight start-goal line so that they block the direct route,
the rest anywhere, each one rejected if it comes within the clearance plus
``CORRIDOR_MARGIN`` of a hull rectangle of the corridor at any of its 2 cm
samples. So the corridor stays a feasible plan on the final map, and a draw
that the planner then fails is the planner's failure, not the map's.

Pure numpy over ``controllers/`` and the planner; it knows nothing of
scenarios or the runner (``sweep.mapdraw`` writes a draw into a scenario).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np

from marv_mujoco.controllers import chain, footprints
from marv_mujoco.controllers.params import MarvGeometry, Obstacle
from marv_mujoco.models import robots

from .problem import ChainStart, Goal, Limits, NoPlanError, Plan, Problem
from .search import plan

# Obstacles per draw at each density.
DENSITIES = MappingProxyType({"low": 8, "medium": 16, "high": 24})
MAP_SIDE = 14.0           # m: the map is [-7, 7] x [-7, 7]
ENDS_HALF = 4.0           # m: start, goal and waypoint lie within |x|, |y| <= this
OBSTACLES_HALF = 6.0      # m: the uniform obstacles' centres lie within |x|, |y| <= this
MIN_SEPARATION = 4.0      # m between the start's tractor axle and the goal
PILLAR_SHARE = 0.6        # the rest are walls
PILLAR_RADIUS = (0.15, 0.35)   # m
WALL_LENGTH = (0.5, 2.5)       # m
WALL_WIDTH = 0.2               # m
WALL_HEIGHT = 0.35             # m, as a pillar's default
LINE_SPREAD = 0.7         # m, std of a blocking obstacle's offset from the start-goal line
CORRIDOR_MARGIN = 0.1     # m beyond the clearance that an obstacle keeps from the corridor
CORRIDOR_BUDGET = 30.0    # s per corridor plan: generous, so the empty map never times out
TRIES_PER_OBSTACLE = 100  # placements tried per obstacle before the draw starts afresh
MAX_ATTEMPTS = 200        # fresh starts of one draw before giving up


@dataclass(frozen=True)
class MapDraw:
    """One solvable map.

    Attributes:
        seed: the draw's seed.
        density: a key of ``DENSITIES``.
        start_pose: (x, y, heading) of the tractor's axle, m, m, rad, world; the chain straight.
        goal: the PoI's goal (parked).
        obstacles: pillars (cylinders) and walls (boxes).
        corridor: the two empty-map plans, start -> waypoint -> goal, that every
            obstacle clears by the clearance plus ``CORRIDOR_MARGIN``.
        problem: the planning problem of the final map (bounds: the map).
        attempts: fresh starts the draw needed (1: the first).
    """

    seed: int
    density: str
    start_pose: tuple[float, float, float]
    goal: Goal
    obstacles: tuple[Obstacle, ...]
    corridor: tuple[Plan, Plan]
    problem: Problem
    attempts: int

    @property
    def corridor_length(self) -> float:
        """M of reference-point travel along the corridor."""
        return sum(p.length for p in self.corridor)

    def corridor_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """The corridor's chain at every sample: (K, N+1, 2) axles, m; (K, N+1) headings, rad."""
        return (np.concatenate([p.axles for p in self.corridor]),
                np.concatenate([p.psi for p in self.corridor]))


def map_bounds() -> tuple[float, float, float, float]:
    """M, (x_min, x_max, y_min, y_max) of every draw's map."""
    h = MAP_SIDE / 2.0
    return (-h, h, -h, h)


def geometry_for(n_trailers: int) -> MarvGeometry:
    """The trailers study's chain of N: the default's last trailer repeated (marv.n_trailers)."""
    base = MarvGeometry()
    hitch = (base.hitch_offsets + (base.hitch_offsets[-1],) * n_trailers)[:n_trailers]
    lengths = (base.trailer_lengths + (base.trailer_lengths[-1],) * n_trailers)[:n_trailers]
    return MarvGeometry(hitch_offsets=hitch, trailer_lengths=lengths,
                        poi_offset=base.poi_offset)


def draw(seed: int, density: str, geometry: MarvGeometry, limits: Limits, spec) -> MapDraw:
    """The solvable map of a seed, a density and a chain.

    Deterministic for its arguments, provided no corridor plan runs out of
    ``CORRIDOR_BUDGET`` (an empty map plans in well under a second).

    Args:
        seed: the draw's seed (>= 0).
        density: a key of ``DENSITIES``.
        geometry: the chain's lengths (``geometry_for``).
        limits: the planner's limits (``from_scenario.limits`` of the study's scenario).
        spec: the ``PlannerSpec`` whose clearance the obstacles keep from the corridor;
            its search settings plan the corridor (with ``CORRIDOR_BUDGET``).

    Raises:
        ValueError: an unknown density or a negative seed.
        RuntimeError: no draw within ``MAX_ATTEMPTS`` (not seen in practice).
    """
    if density not in DENSITIES:
        raise ValueError(f"density {density!r}: allowed: " + ", ".join(DENSITIES))
    if seed < 0:
        raise ValueError(f"seed {seed}: must be >= 0")
    n = geometry.n_trailers
    rng = np.random.default_rng([seed, n, DENSITIES[density]])
    hull = chain.Hull(robots.chain_hull(n))
    corridor_spec = replace(spec, budget=CORRIDOR_BUDGET)
    for attempt in range(1, MAX_ATTEMPTS + 1):
        start_pose, goal, waypoint = _ends(rng)
        empty = Problem(ChainStart.from_pose(start_pose, np.zeros(n)), goal, (), geometry, hull,
                        limits, map_bounds())
        corridor = _corridor(empty, waypoint, corridor_spec)
        if corridor is None:
            continue
        axles = np.concatenate([p.axles for p in corridor])
        psi = np.concatenate([p.psi for p in corridor])
        poi0 = corridor[0].poi[0]
        obstacles = _place(rng, DENSITIES[density], poi0, np.array([goal.x, goal.y]),
                           _Swept(hull, axles, psi), spec.clearance + CORRIDOR_MARGIN)
        if obstacles is None:
            continue
        problem = Problem(empty.start, goal, obstacles, geometry, hull, limits, map_bounds())
        return MapDraw(seed, density, start_pose, goal, obstacles, corridor, problem, attempt)
    raise RuntimeError(f"no map drawn for seed {seed}, density {density!r}, N = {n} in "
                       f"{MAX_ATTEMPTS} attempts")


def _ends(rng: np.random.Generator) -> tuple[tuple[float, float, float], Goal, Goal]:
    """A start pose, a parked goal at least MIN_SEPARATION away, and a waypoint (not parked)."""
    while True:
        sx, sy = rng.uniform(-ENDS_HALF, ENDS_HALF, 2)
        start = (float(sx), float(sy), float(rng.uniform(-math.pi, math.pi)))
        gx, gy = rng.uniform(-ENDS_HALF, ENDS_HALF, 2)
        goal = Goal(float(gx), float(gy), float(rng.uniform(-math.pi, math.pi)), parked=True)
        wx, wy = rng.uniform(-ENDS_HALF, ENDS_HALF, 2)
        waypoint = Goal(float(wx), float(wy), float(rng.uniform(-math.pi, math.pi)),
                        parked=False)
        if math.dist(start[:2], (goal.x, goal.y)) >= MIN_SEPARATION:
            return start, goal, waypoint


def _corridor(empty: Problem, waypoint: Goal, spec) -> tuple[Plan, Plan] | None:
    """Start -> waypoint -> goal on the empty map, or None where either leg has no plan."""
    try:
        first = plan(Problem(empty.start, waypoint, (), empty.geometry, empty.hull,
                             empty.limits, empty.bounds), spec)
        mid = ChainStart(float(first.axles[-1, 0, 0]), float(first.axles[-1, 0, 1]),
                         tuple(float(p) for p in first.psi[-1]))
        second = plan(Problem(mid, empty.goal, (), empty.geometry, empty.hull, empty.limits,
                              empty.bounds), spec)
    except NoPlanError:
        return None
    return first, second


class _Swept:
    """The corridor's hull rectangles at every sample, for gaps to candidate obstacles."""

    def __init__(self, hull: chain.Hull, axles: np.ndarray, psi: np.ndarray):
        self.hull, self.axles, self.psi = hull, axles, psi
        corners = footprints.rect_corners(axles[:, hull.element], psi[:, hull.element],
                                          hull.rect)          # (K, P, 4, 2)
        self.centres = corners.mean(axis=2)                   # (K, P, 2)
        self.radii = np.linalg.norm(corners - self.centres[:, :, None], axis=-1).max(axis=2)

    def gap(self, o: Obstacle, need: float) -> float:
        """M, the obstacle's least gap to the corridor's rectangles (exact where under `need`).

        Rectangles whose bounding circle keeps `need` from the obstacle's are not
        measured exactly; the answer is exact whenever it is under `need`.
        """
        d = np.hypot(self.centres[..., 0] - o.x, self.centres[..., 1] - o.y) \
            - self.radii - footprints.bounding_radius(o)
        near = (d < need).any(axis=1)
        if not near.any():
            return float(d.min())
        axles, psi = self.axles[near], self.psi[near]
        return float(footprints.hull_gaps(self.hull, axles, psi, o).min())


def _obstacle(rng: np.random.Generator, cx: float, cy: float) -> Obstacle:
    """A pillar or a wall at (cx, cy), m, its size and yaw drawn."""
    if rng.random() < PILLAR_SHARE:
        return Obstacle(cx, cy, radius=float(rng.uniform(*PILLAR_RADIUS)))
    size = (float(rng.uniform(*WALL_LENGTH)), WALL_WIDTH)
    return Obstacle(cx, cy, height=WALL_HEIGHT, shape="box", size=size,
                    yaw=float(rng.uniform(0.0, math.pi)))


def _place(rng: np.random.Generator, count: int, poi0: np.ndarray, goal: np.ndarray,
           swept: _Swept, need: float) -> tuple[Obstacle, ...] | None:
    """`count` obstacles clear of the corridor by `need`, m; None if one cannot be placed.

    The first half lie about the straight line from the start's PoI to the goal
    (blocking the direct route), the rest uniformly over the map.
    """
    out: list[Obstacle] = []
    blocking = count // 2
    while len(out) < count:
        for _ in range(TRIES_PER_OBSTACLE):
            if len(out) < blocking:
                c = poi0 + (goal - poi0) * rng.uniform(0.0, 1.0) + rng.normal(0.0, LINE_SPREAD, 2)
            else:
                c = rng.uniform(-OBSTACLES_HALF, OBSTACLES_HALF, 2)
            o = _obstacle(rng, float(c[0]), float(c[1]))
            if swept.gap(o, need) >= need:
                out.append(o)
                break
        else:
            return None
    return tuple(out)
