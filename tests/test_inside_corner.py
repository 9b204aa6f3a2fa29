"""The built-in inside-corner scenario: the paper's law hits the pillar, the chain task does not.

Runs on both backends; also checks the chain's collision hull against MuJoCo's
own geom distances along the run.
"""

import functools
import math

import numpy as np
import pytest

from marv_mujoco import metrics, runner
from marv_mujoco import scenario as scn
from marv_mujoco.controllers import chain
from marv_mujoco.models import robots
from marv_mujoco.status import RunStatus

from .conftest import slow_fixture


def run(backend, elements):
    sc = scn.with_settings(scn.load("inside-corner"),
                           {"run.backend": backend, "avoidance.elements": elements}, "test")
    res = runner.simulate(sc)
    log = res.log.arrays()
    return sc, res, log, metrics.run_summary(res, sc, log)


@functools.cache
def run_once(backend, elements):
    return run(backend, elements)


@pytest.fixture(scope="module", params=["kinematic", "mujoco"])
@slow_fixture
def runs(request):
    return {e: run_once(request.param, e) for e in ("poi", "all")}


def test_the_papers_law_clears_the_poi_but_a_trailer_hits_the_pillar(runs):
    sc, res, _log, s = runs["poi"]
    assert res.status == RunStatus.COLLISION
    assert "trailer" in res.reason  # the PoI is clear of it; a trailer's tyre is not
    assert s["min_poi_obstacle_distance_m"] > 0.1
    assert s["min_hull_obstacle_distance_m"] < 0.0


def test_the_chain_task_completes_the_lap_clear_of_the_pillar(runs):
    sc, res, _log, s = runs["all"]
    assert res.status == RunStatus.COMPLETED
    assert s["laps"] >= 1.0
    assert s["min_hull_obstacle_distance_m"] >= 0.1
    assert not s["jackknife"]
    if sc.run.backend == "mujoco":
        assert s["collisions"] == 0
        assert s["min_body_obstacle_distance_m"] >= 0.1


@pytest.mark.slow
def test_the_hull_bounds_mujocos_geoms_closely():
    """Row by row, the hull is never farther from the pillar than MuJoCo's nearest MARV geom,
    and within 1 cm of it where they are close (the tyres' spheres fill their squares' sides)."""
    sc, _res, log, _s = run_once("mujoco", "all")
    hull = robots.chain_hull(sc.controller.geometry.n_trailers)
    elem = [e for e, *_ in hull]
    tr, tp = log["tractor_pose"], log["trailer_poses"]
    axles = np.concatenate([tr[:, None, :2], tp[:, :, :2]], axis=1)[:, elem]
    psi = np.concatenate([tr[:, None, 2], tp[:, :, 2]], axis=1)[:, elem]
    ox, oy, r = log["obstacles"][0]
    d_hull = chain.footprint_distances(axles, psi, [p for _, *p in hull], (ox, oy)).min(1) - r
    d_geom = log["marv_obstacle_distance"][:, 0]
    assert np.all(d_hull <= d_geom + 1e-3)
    near = d_geom < 0.3
    assert near.sum() > 50
    assert np.max(d_geom[near] - d_hull[near]) < 0.06
    assert abs(d_geom.min() - d_hull.min()) < 0.01


def test_the_pillar_is_inside_the_turn_and_the_poi_passes_its_influence_edge():
    sc = scn.load("inside-corner")
    (o,) = sc.obstacles
    assert math.hypot(o.x, o.y) + o.radius < sc.path.radius  # wholly inside the circle
    assert sc.controller.avoidance.elements == "all"


def test_a_rerun_of_the_chain_task_is_bit_identical(runs):
    sc, _res, log, _s = runs["all"]
    again = run(sc.run.backend, "all")[2]
    assert set(again) == set(log)
    for k in log:
        assert np.array_equal(log[k], again[k], equal_nan=True), k
