"""The clearance-planned study's bases: the wall leaves the plan one way, past the pillar."""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.controllers import chain, footprints
from marv_mujoco.models import robots
from marv_mujoco.planning import plan
from marv_mujoco.planning.from_scenario import problem_from_scenario
from marv_mujoco.planning.problem import ChainStart

BASES = Path(str(resources.files("marv_mujoco") / "studies" / "bases"))
# m: the first base's plan passes its pillar (1.334, -2.055), r = 0.2, with its
# hull 0.24 m clear (measured); without the wall the plan goes over the top, 1.91 m clear.
PASSES_WITHIN = 0.5


def base(n: int) -> scn.Scenario:
    """corner-planned-N as the study loads it."""
    return scn.load(str(BASES / f"corner-planned-{n}.toml"))


def pillar_gap(sc: scn.Scenario) -> tuple[float, np.ndarray]:
    """The first plan's least hull gap to obstacles[0] (m) and its planned PoI (K, 2)."""
    tractor, gamma, _uav, _yaw = scn.initial_conditions(sc)
    p = plan(problem_from_scenario(sc, sc.obstacles, ChainStart.from_pose(tractor, gamma)),
             sc.planner)
    hull = chain.Hull(robots.chain_hull(sc.controller.geometry.n_trailers))
    return float(footprints.hull_gaps(hull, p.axles, p.psi, sc.obstacles[0]).min()), p.poi


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_the_wall_closes_the_upper_half_up_to_the_maps_edge(n):
    sc = base(n)
    pillar, wall = sc.obstacles  # the study draws obstacles[0]: the pillar stays first
    assert not pillar.is_box and wall.is_box and wall.yaw == 0.0 and wall.x == 0.0
    x0, x1, _y0, y1 = sc.planner.bounds
    half_length = wall.size[1] / 2
    assert wall.y - half_length == pytest.approx(0.0)  # from the circle's centre
    assert wall.y + half_length >= y1  # to the edge: no way round its top
    assert x0 < -2.0 - 1.0 and x1 > 2.0 + 1.0  # room beside the circle for the chain
    # A node count, not the clock, ends the search: the same plan on every machine.
    assert sc.planner.max_expansions > 0


def test_the_plan_passes_the_pillar_and_without_the_wall_it_goes_over_the_top():
    sc = base(1)
    gap, poi = pillar_gap(sc)
    assert sc.planner.clearance <= gap < PASSES_WITHIN
    assert poi[:, 1].max() < 0.5 and poi[:, 1].min() < -2.0  # round the lower half
    open_top = dataclasses.replace(sc, obstacles=sc.obstacles[:1])
    gap_open, poi_open = pillar_gap(open_top)
    assert gap_open > 1.5 and poi_open[:, 1].max() > 1.5
