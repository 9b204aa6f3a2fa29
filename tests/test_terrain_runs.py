"""Kinematic closed-loop runs on a terrain: the 3D pose in the log, the formation above the ground."""

import dataclasses
import math

import numpy as np
import pytest

from marv_mujoco import log as trajectory_log
from marv_mujoco.controllers import chain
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
