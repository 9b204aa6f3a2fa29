"""Obstacles stand on the ground: both backends put an obstacle's top at ground + height."""

import dataclasses

import mujoco
import pytest

from marv_mujoco.runner import make_backend
from marv_mujoco.scenario import load
from marv_mujoco.scenario.io import with_run
from marv_mujoco.terrain import Surface, TerrainSpec, obstacle_top


@pytest.fixture(scope="module")
def raised():
    """paper-circle with a 0.4 m mound under obstacle 0."""
    sc = with_run(load("paper-circle"), "test", backend="kinematic", duration=1.0)
    o = sc.obstacles[0]
    spec = TerrainSpec(bumps=((o.x, o.y, 0.8, 0.4),), size=(8.0, 8.0), resolution=0.05)
    return dataclasses.replace(sc, terrain=spec)


def test_the_kinematic_uav_meets_an_obstacle_top_raised_by_the_ground(raised):
    backend = make_backend(raised)
    o = raised.obstacles[0]
    top = obstacle_top(Surface(raised.terrain), o.x, o.y, o.height)
    assert top == pytest.approx(o.height + 0.4, abs=5e-3)  # the grid samples the mound
    k = len(raised.controller.geometry.hitch_offsets) + 5     # the UAV's state slot
    half = backend.bodies.uav_half_height
    for z, touching in ((o.height + half + 0.1, True), (top + half + 0.01, False)):
        backend.x[k:k + 3] = (o.x, o.y, z)
        hits = [c for c in backend.obstacle_contacts() if c.vehicle == "uav"]
        assert bool(hits) == touching, z


def test_the_mujoco_obstacle_top_is_the_same(raised):
    backend = make_backend(with_run(raised, "test", backend="mujoco"))
    m, d = backend.model, backend.data
    g = m.geom("obstacle0").id
    mujoco.mj_forward(m, d)
    o = raised.obstacles[0]
    assert d.geom_xpos[g][2] + m.geom_size[g][1] == pytest.approx(
        obstacle_top(Surface(raised.terrain), o.x, o.y, o.height), abs=1e-9)


def test_the_chase_camera_looks_at_the_ground_the_chain_is_on():
    """On a terrain the chase camera's target rises with the ground under the PoI."""
    import numpy as np

    from marv_mujoco.runner import simulate
    from marv_mujoco.video.frames import CHASE_UAV_WEIGHT, _chase_views
    from marv_mujoco.video.options import VideoOptions

    sc = with_run(load("paper-circle"), "test", backend="kinematic", duration=2.0)
    log = simulate(sc).log.arrays()
    times = np.array([0.5, 1.0, 1.5])
    flat = _chase_views(sc, log, times, VideoOptions())
    lifted = dict(log, poi=log["poi"] + [0.0, 0.0, 2.0])
    high = _chase_views(sc, lifted, times, VideoOptions())
    # The target is smoothed; the ground's 2 m reach it as (1 - w) 2 m, less the lag.
    for a, b in zip(flat, high, strict=True):
        assert 1.0 < b.lookat[2] - a.lookat[2] <= 2.0 * (1.0 - CHASE_UAV_WEIGHT) + 1e-9
