"""What the loader, the environments and the outputs say on a terrain must be true there."""

import numpy as np
import pytest

from marv_mujoco import scenario as scn


def _slope(**terrain):
    doc = {"path": {"kind": "circle", "radius": 2.0},
           "run": {"backend": "kinematic", "duration": 2.0},
           "terrain": {"slope_deg": 10.0, **terrain}}
    return scn.parse(doc)


def test_env_formation_error_is_measured_above_the_ground():
    """The UAV starts on its formation point above the slope: its observed error is 0 there."""
    from marv_mujoco.envs import MarvFormationEnv, PaperPolicy
    env = MarvFormationEnv(_slope())
    obs, _ = env.reset(seed=1)
    err = obs[env.obs_spec.slices["uav_position_error"]]
    assert np.allclose(err, 0.0, atol=1e-9), err
    _, _, _, _, info = env.step(PaperPolicy(env)(obs))
    assert info["reward_terms"]["formation"] > -0.1   # not the -4 of a UAV 0.35 m off


def test_uav_start_check_uses_the_start_above_the_terrain():
    """The loader judges the UAV where the backends start it: above the ground under the PoI."""
    # The plane is 2.1 m high under the start: the flat formation height is underground
    # there, but the UAV starts 1.3 m above the slope, a valid start.
    sc = _slope(slope_origin=[-10.0, 0.0])
    z = scn.initial_conditions(sc)[2][2]
    assert z > 2.0
    # An obstacle standing on the ground, as tall as the UAV's flat start: on a
    # plane rising 0.13 m from the PoI to the UAV its top reaches the UAV's hull.
    doc = {"path": {"kind": "circle", "radius": 2.0},
           "run": {"backend": "kinematic", "duration": 2.0},
           "terrain": {"slope_deg": 10.0, "slope_direction_deg": 270.0},
           "obstacles": [{"x": 2.0, "y": -0.75, "radius": 0.05, "height": 1.2}]}
    with pytest.raises(scn.ScenarioError, match=r"obstacles\[0\].*overlaps the UAV's start"):
        scn.parse(doc)
