"""Forward driving in closed loop, short: the fast tier's check of the forward law (kinematic)."""

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.runner import simulate

from .test_forward import tractor_radius_to_gammas


@pytest.mark.parametrize("kind", ["line", "circle"])
def test_forward_law_brings_the_axle_onto_the_path_and_the_chain_to_its_steady_turn(kind):
    sc = scn.parse({"run": {"backend": "kinematic", "duration": 40.0, "name": "fwd"},
                    "control": {"path_speed": 0.3},
                    "path": {"kind": kind, "radius": 2.0} if kind == "circle" else {"kind": "line"},
                    "initial": {"lateral_offset": 0.2}}, "test")
    res = simulate(sc)
    assert res.status.value == "completed", res.reason
    a = res.log.arrays()
    assert a["path_error"][0] == pytest.approx(0.2, abs=1e-9)
    late = a["t"] >= 25.0
    assert a["path_error"][late].max() < 0.01
    want = np.zeros(2) if kind == "line" else tractor_radius_to_gammas(2.0)
    assert np.degrees(a["gamma"][late].mean(axis=0)) == pytest.approx(np.degrees(want), abs=1.0)
    assert a["q"][-1, :2] == pytest.approx(a["tractor_pose"][-1, :2], abs=1e-12)
    assert np.degrees(np.abs(a["gamma"])).max() < 35.0
