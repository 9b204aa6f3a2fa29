"""A user controller's path_s and path_error are its claims: the status and the summary
come from the plant (the runner's truth), never from what a controller says."""

from dataclasses import dataclass

import numpy as np
import pytest

from marv_mujoco import metrics
from marv_mujoco import scenario as scn
from marv_mujoco.controllers.state import Commands
from marv_mujoco.runner import simulate


@dataclass(frozen=True)
class Out:
    commands: Commands
    memory: object
    path_s: float
    path_error: float


class StandsStill:
    """Never moves, and after 1 s claims `s` (None: the path's end) and `error`."""

    name = "claims"
    signals = frozenset({"path_s", "path_error"})

    def __init__(self, s=None, error=0.0):
        self.s, self.error = s, error

    def reset(self, config):
        return None

    def step(self, state, memory, config):
        late = state.t > 1.0
        s = (config.path.length if self.s is None else self.s) if late else config.start_s
        return Out(Commands(np.zeros(2), np.zeros(4)), None, float(s),
                   self.error if late else 0.0)


def forward_line():
    doc = {"run": {"name": "claims", "backend": "kinematic", "duration": 4.0},
           "control": {"path_speed": 0.15},
           "path": {"kind": "polyline", "waypoints": [[0.0, 0.0], [6.0, 0.0]]}}
    return scn.parse(doc, "test")


@pytest.mark.parametrize("claim", [StandsStill(), StandsStill(error=7.0),
                                   StandsStill(s=float("nan"), error=float("nan"))],
                         ids=["at-the-end", "far-off", "nan"])
def test_a_controllers_claimed_progress_decides_nothing(claim):
    sc = forward_line()
    res = simulate(sc, controller=claim)
    # It stood still on the path for 4 s: no end reached, no divergence.
    assert res.status.value == "completed" and res.reason.startswith("ran the full"), \
        res.reason
    a = res.log.arrays()
    assert np.allclose(a["path_s"], 0.0, atol=1e-6)
    assert np.allclose(a["path_error"], 0.0, atol=1e-6)
    s = metrics.run_summary(res, sc, a)
    assert s["path_progress_m"] == pytest.approx(0.0, abs=1e-6)
    assert s["path_error_rms_m"] == pytest.approx(0.0, abs=1e-6)


def test_only_the_built_in_controllers_are_trusted():
    from marv_mujoco.controller_kinds import is_builtin
    from marv_mujoco.controllers.lq import LqController
    from marv_mujoco.controllers.paper import PaperController

    class Mine(PaperController):
        pass

    assert is_builtin(PaperController()) and is_builtin(LqController())
    assert not is_builtin(Mine()) and not is_builtin(StandsStill())
