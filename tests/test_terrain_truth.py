"""What the loader, the environments and the outputs say on a terrain must be true there."""

import numpy as np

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
