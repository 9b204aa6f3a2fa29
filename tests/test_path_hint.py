"""The closest path point is searched near the last one, from the run's start onward.

On a hairpin (two 5 m legs 0.3 m apart), a point 0.16 m above the lower leg is
nearer the upper one: only the hint keeps the chain on the leg it follows.
"""

import numpy as np
import pytest

from marv_mujoco.controllers import chain, common, lq, paths
from marv_mujoco.controllers.paper import PaperController
from marv_mujoco.controllers.params import ControllerParams
from marv_mujoco.controllers.state import MarvState, SystemState, UavState

HAIRPIN = paths.polyline_path([(0.0, 0.0), (5.0, 0.0), (5.0, 0.3), (0.0, 0.3)])
X, Y = 2.0, 0.16


def test_the_hairpins_global_nearest_point_is_the_other_leg():
    assert HAIRPIN.closest(X, Y).s == pytest.approx(8.3, abs=1e-9)
    assert HAIRPIN.closest(X, Y, 2.2).s == pytest.approx(2.0, abs=1e-9)


def at_rest(x0, y0, psi):
    """The chain standing with its tractor's axle at (x0, y0), the UAV above (X, Y)."""
    marv = MarvState(x0, y0, np.asarray(psi, float), 0.0, 0.0, np.zeros(3))
    return SystemState(0.0, marv, UavState(np.array([X, Y, 1.5]), np.zeros(3), 0.0, 0.0))


def test_a_period_starts_from_the_closest_point_near_the_memorys_arc_length():
    cfg = common.ControllerConfig(ControllerParams(), HAIRPIN)
    state = at_rest(X, Y, np.zeros(3))
    start = common.start_step(state, common.ControllerMemory(path_s=2.2), cfg, from_axle=True)
    assert start.closest.s == pytest.approx(2.0, abs=1e-9)


@pytest.mark.parametrize("controller", [PaperController(), lq.LqController()], ids=lambda c: c.name)
def test_the_first_memorys_hint_is_the_runs_start(controller):
    cfg = common.ControllerConfig(ControllerParams(), HAIRPIN, start_s=2.2)
    assert controller.reset(cfg).path_s == 2.2


@pytest.mark.parametrize("controller", [PaperController(), lq.LqController()],
                         ids=lambda c: c.name)
def test_each_period_hands_its_closest_point_on_as_the_next_hint(controller):
    """Reversing, the PoI is the reference: the chain stretches along the lower leg's +x."""
    cfg = common.ControllerConfig(ControllerParams(), HAIRPIN, start_s=2.6)
    axle, psi = chain.place_by_poi((X, Y), 0.0, np.zeros(2), cfg.params.geometry)
    out = controller.step(at_rest(float(axle[0]), float(axle[1]), psi), controller.reset(cfg),
                          cfg)
    assert out.memory.path_s == pytest.approx(2.0, abs=1e-9)
