"""The runner's own truth follows a manoeuvre's legs as the controller does.

The judge and the log use it for every controller that is not built in, and for
any controller under sensing faults; stuck on the first leg, it saw the chain
back away from that leg's end after the cusp and called the run stalled.
"""

import pytest

from marv_mujoco import metrics, runner
from marv_mujoco import scenario as scn
from marv_mujoco.controllers.paper import PaperController


class RenamedPaper(PaperController):
    """The paper's controller as a user's class: the runner does not trust its path_s."""


def parking(**sensing):
    sc = scn.with_run(scn.load("parking"), "test", backend="kinematic")
    if sensing:
        sc = scn.with_settings(sc, {f"sensing.{k}": v for k, v in sensing.items()}, "test")
    return sc


@pytest.mark.parametrize("case", ["user-controller", "optitrack", "odometry"])
@pytest.mark.slow
def test_a_manoeuvre_judged_on_the_runners_truth_completes(case):
    # odometry: a 2 cm position bias stops the true axle 3.3 cm short of the cusp,
    # beyond the 1 cm switch distance; the tractor then reverses (runner.CUSP_BAND).
    if case == "user-controller":
        sc, controller = parking(), RenamedPaper()
    else:
        sc, controller = parking(preset=case), None
    res = runner.simulate(sc, controller=controller)
    assert res.status.value == "completed", res.reason
    s = metrics.run_summary(res, sc)
    assert s["goal_reached"] and s["segments_reached"] == 4

