"""planning.maps: the study's random maps are reproducible and solvable by construction."""

import math

import numpy as np
import pytest

from marv_mujoco.controllers import chain, footprints
from marv_mujoco.planning import check, maps
from marv_mujoco.planning.problem import Limits
from marv_mujoco.scenario.planner_table import PlannerSpec

SPEC = PlannerSpec()
LIMITS = Limits(speed=0.15, wheel_speed=1.2, track=0.33, turn_rate=math.radians(300),
                gamma=math.radians(45))


def _draw(seed, density, n):
    return maps.draw(seed, density, maps.geometry_for(n), LIMITS, SPEC)


def _rolled(d):
    """The corridor's samples as a ``check.Rolled``, for the planner's independent check."""
    axles, psi = d.corridor_samples()
    poi = np.array([chain.poi_of(a[0, 0], a[0, 1], p, d.problem.geometry)
                    for a, p in zip(axles, psi, strict=True)])
    s = np.arange(len(psi), dtype=float)
    return check.Rolled(s, np.ones_like(s), axles, psi, poi, ())


def test_a_draw_is_the_same_for_the_same_seed_and_differs_for_another():
    a, b, c = _draw(3, "low", 2), _draw(3, "low", 2), _draw(4, "low", 2)
    assert a.obstacles == b.obstacles and a.start_pose == b.start_pose and a.goal == b.goal
    for pa, pb in zip(a.corridor, b.corridor, strict=True):
        assert np.array_equal(pa.axles, pb.axles) and np.array_equal(pa.psi, pb.psi)
    assert c.obstacles != a.obstacles and c.start_pose != a.start_pose


@pytest.mark.parametrize("n", [1, 2, 3])
@pytest.mark.parametrize("density", ["low", "high"])
def test_every_draw_keeps_its_corridor_start_and_goal_clear(n, density):
    d = _draw(0, density, n)
    assert len(d.obstacles) == maps.DENSITIES[density]
    assert d.problem.obstacles == d.obstacles and d.problem.bounds == maps.map_bounds()
    assert math.dist(d.start_pose[:2], (d.goal.x, d.goal.y)) >= maps.MIN_SEPARATION
    assert sum(o.is_box for o in d.obstacles) > 0 and sum(not o.is_box for o in d.obstacles) > 0
    # The corridor, rechecked by the planner's independent check (chain.Hull, hull_box_gaps).
    need = SPEC.clearance + maps.CORRIDOR_MARGIN
    assert check.violations(_rolled(d), d.problem, need) == []
    # It runs from the start's chain to the parked goal.
    axles, psi = d.corridor_samples()
    assert np.allclose(axles[0, 0], d.start_pose[:2]) and np.allclose(psi[0], d.start_pose[2])
    end_poi = chain.poi_of(axles[-1, 0, 0], axles[-1, 0, 1], psi[-1], d.problem.geometry)
    assert math.dist(end_poi, (d.goal.x, d.goal.y)) < 0.15
    # The goal's parked chain and the start's chain are clear by the clearance.
    g_tractor, g_psi = chain.place_by_poi((d.goal.x, d.goal.y), d.goal.heading, np.zeros(n),
                                          d.problem.geometry)
    g_axles = chain.axle_positions(g_tractor[0], g_tractor[1], g_psi, d.problem.geometry)
    for ax, ps in ((g_axles, g_psi), (axles[0], psi[0])):
        for o in d.obstacles:
            gap = footprints.hull_box_gaps(d.problem.hull, ax, ps, o).min() if o.is_box else \
                d.problem.hull.distances(ax, ps, (o.x, o.y)).min() - o.radius
            assert gap >= SPEC.clearance


def test_half_the_obstacles_block_the_straight_route():
    d = _draw(1, "high", 2)
    poi0 = d.corridor[0].poi[0]
    goal = np.array([d.goal.x, d.goal.y])
    u = (goal - poi0) / np.linalg.norm(goal - poi0)
    off = [abs(u[0] * (o.y - poi0[1]) - u[1] * (o.x - poi0[0])) for o in d.obstacles]
    near = sum(x < 3 * maps.LINE_SPREAD for x in off)
    assert near >= len(d.obstacles) // 2


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="density 'dense'"):
        _draw(0, "dense", 1)
    with pytest.raises(ValueError, match="seed -1"):
        _draw(-1, "low", 1)
