"""Kinematic closed-loop runs on a terrain: the 3D pose in the log, the formation above the ground."""

import dataclasses
import math

import numpy as np
import pytest

from marv_mujoco import log as trajectory_log
from marv_mujoco.controllers import chain, formation, paths
from marv_mujoco.runner import simulate
from marv_mujoco.scenario import load
from marv_mujoco.scenario.io import with_run
from marv_mujoco.terrain import Surface, TerrainSpec

THETA = math.radians(10.0)
SLOPE = TerrainSpec(slope=THETA, slope_direction=0.5, center=(2.0, 1.0), size=(16.0, 16.0),
                    resolution=0.0625)
TERRAIN_KEYS = ("element_z", "element_roll", "element_pitch", "wheel_contact")


@pytest.fixture(scope="module")
def flat():
    return with_run(load("paper-circle"), "test", backend="kinematic", duration=3.0)


@pytest.fixture(scope="module")
def runs(flat):
    sloped = dataclasses.replace(flat, terrain=SLOPE)
    return simulate(flat), simulate(sloped), sloped


def test_a_terrain_run_logs_the_pose_of_every_element(runs):
    _, res, sc = runs
    a = res.log.arrays()
    assert not trajectory_log.validate(a, 2, len(sc.obstacles),
                                       sources=trajectory_log.scenario_sources(sc))
    surface = Surface(SLOPE)
    for k, t in enumerate(a["t"]):
        x, y, psi0 = a["tractor_pose"][k]
        psi = [psi0, *a["trailer_poses"][k, :, 2]]
        axles = chain.axle_positions(x, y, psi, sc.controller.geometry)
        np.testing.assert_allclose(a["element_z"][k], surface.height(axles[:, 0], axles[:, 1]),
                                   rtol=0, atol=1e-12, err_msg=f"t = {t}")
    # The plane rises along 0.5 rad: pitch -atan(tan theta cos(psi - 0.5)) (to the
    # float32 samples' rounding: this plane's are not exact).
    psi = np.column_stack([a["tractor_pose"][:, 2], a["trailer_poses"][:, :, 2]])
    np.testing.assert_allclose(a["element_pitch"], -np.arctan(math.tan(THETA) * np.cos(psi - 0.5)),
                               rtol=0, atol=1e-5)
    assert np.ptp(a["element_pitch"]) > 1e-3   # the chain turned on the slope
    assert a["wheel_contact"].shape == (len(a["t"]), 3, 2) and a["wheel_contact"].all()


def test_a_flat_run_logs_no_terrain_key(runs, flat):
    res, _, _ = runs
    a = res.log.arrays()
    assert not set(TERRAIN_KEYS) & set(a)
    assert trajectory_log.TERRAIN not in trajectory_log.scenario_sources(flat)


def test_the_uav_holds_its_formation_height_above_the_ground_under_the_poi(runs):
    flat, res, sc = runs
    a, f = res.log.arrays(), flat.log.arrays()
    surface = Surface(SLOPE)
    ground = surface.height(a["poi"][:, 0], a["poi"][:, 1])
    np.testing.assert_array_equal(a["poi"][:, 2], ground)      # the log's PoI stands on it
    assert np.ptp(ground) > 0.01 and np.all(np.abs(ground) > 0.01)  # and it rises
    assert not f["poi"][:, 2].any()
    for k in (0, 10, 20, len(a["t"]) - 1):
        want = formation.inverse_transform(f["q_desired"][k])[5] + ground[k]
        assert formation.inverse_transform(a["q_desired"][k])[5] == pytest.approx(want, abs=1e-9)
        assert a["q"][k, 2] == ground[k]                       # the measured z_f too


def test_the_formation_error_ignores_a_ground_height_the_uav_holds():
    point = paths.PathPoint(0.0, 1.0, 2.0, 0.3, 0.0)
    shape = load("paper-circle").controller.shape
    uav = formation.inverse_transform(formation.desired_formation(1.0, 2.0, 0.3, -0.1,
                                                                  shape))[3:]
    lifted = uav + np.array([0.0, 0.0, 0.7])
    _, _, _, flat = formation.errors(point, -0.1, 1.0, 2.0, uav, shape)
    _, _, q, raised = formation.errors(point, -0.1, 1.0, 2.0, lifted, shape, z_f=0.7)
    np.testing.assert_allclose(raised, flat, rtol=0, atol=1e-12)
    assert q[2] == 0.7
