"""metrics.planning_summary and the planned run's summary against hand-made plans and logs.

Plan 0 reverses its PoI 2 m along y = 0 from (0, 0); plan 1 drives its tractor
forward 2 m along y = 1 from (3, 1). The log follows plan 0 for three rows and
plan 1 for two, off each plan by known distances.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from marv_mujoco import metrics
from marv_mujoco import scenario as scn
from marv_mujoco.controllers import maneuver as mv
from marv_mujoco.planned_run import PlanRecord
from marv_mujoco.planning.problem import Plan
from marv_mujoco.status import RunStatus

SC = scn.with_settings(scn.load("parking-planned"), {"run.backend": "kinematic"}, "test")


def plan(points, direction, time):
    """A straight plan: its reference point (PoI backward, tractor forward) on `points`."""
    ref = np.array(points, float)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ref, axis=0).T))])
    behind = np.array([3.0, 0.0])  # the tractor 3 m ahead of the PoI, heading +x
    tractor, poi = (ref, ref - behind) if direction > 0 else (ref + behind, ref)
    axles = np.stack([tractor, tractor - [1.0, 0.0], tractor - [2.0, 0.0]], 1)
    seg = mv.line_segment(tuple(ref[0]), tuple(ref[-1]),
                          mv.FORWARD if direction > 0 else mv.BACKWARD)
    return Plan((seg,), s, np.full(len(s), direction), axles, np.zeros((len(s), 3)), poi,
                planning_time=time, expansions=7)


BACK = plan([(0.0, 0.0), (-0.5, 0.0), (-1.0, 0.0), (-1.5, 0.0), (-2.0, 0.0)], -1, 0.4)
AHEAD = plan([(3.0, 1.0), (4.0, 1.0), (5.0, 1.0)], +1, 0.25)
RECORDS = (PlanRecord(0, 0.0, 0, BACK, "start"), PlanRecord(1, 0.3, 3, AHEAD, "obstacle"))


def log():
    return {
        "t": np.array([0.0, 0.1, 0.2, 0.3, 0.4]),
        "plan_version": np.array([0, 0, 0, 1, 1]),
        "path_s": np.array([0.0, 1.0, 2.0, 1.0, 2.0]),
        # Off plan 0's PoI by 0.1, 0.3, 0.2; plan 1's PoI rows lie 0.9 and 0.1 off, but
        # forward the tractor is the reference: 0.5 and 0.1 off.
        "poi": np.array([[0.0, 0.1, 0], [-1.0, 0.3, 0], [-2.0, 0.2, 0], [1.0, 1.9, 0],
                         [2.0, 1.1, 0]]),
        "tractor_pose": np.array([[3.0, 0.1, 0], [2.0, 0.3, 0], [1.0, 0.2, 0], [4.0, 1.5, 0],
                                  [5.0, 1.1, 0]]),
    }


def test_replans_times_the_first_plan_and_the_worst_deviation_under_each_rows_own_plan():
    s = metrics.planning_summary(log(), SC, RECORDS)
    assert s == {"replans": 1, "planning_time_first_s": 0.4, "planning_time_total_s": 0.65,
                 "plan_length_m": pytest.approx(2.0, abs=1e-12), "plan_cusps": 0,
                 "plan_deviation_max_m": pytest.approx(0.5, abs=1e-12)}


def test_a_plan_no_row_followed_yet_adds_nothing():
    late = RECORDS + (PlanRecord(2, 0.4, 5, BACK, "stall"),)
    s = metrics.planning_summary(log(), SC, late)
    assert s["replans"] == 2 and s["planning_time_total_s"] == pytest.approx(1.05)
    assert s["plan_deviation_max_m"] == pytest.approx(0.5, abs=1e-12)


def test_without_a_plan_every_planning_key_is_none_but_the_replans():
    want = {"replans": 0, "planning_time_first_s": None, "planning_time_total_s": None,
            "plan_length_m": None, "plan_cusps": None, "plan_deviation_max_m": None}
    assert metrics.planning_summary(log(), SC, ()) == want
    unlogged = {k: v for k, v in log().items() if k != "plan_version"}
    assert metrics.planning_summary(unlogged, SC, RECORDS)["plan_deviation_max_m"] is None
    assert metrics.planning_summary(log(), scn.load("parking"), RECORDS) == {}


def test_only_the_rows_of_the_last_plan_are_kept():
    rows = {**log(), "plan_version": np.array([0, 0, 0, 0, 1]),
            "trailer_poses": np.zeros((5, 2, 3))}
    kept = metrics._last_plan_rows(rows)
    assert set(kept) == {"t", "path_s", "poi", "tractor_pose", "trailer_poses"}
    assert kept["t"].tolist() == [0.4] and kept["trailer_poses"].shape == (1, 2, 3)
    plain = {"t": np.zeros(2)}
    assert metrics._last_plan_rows(plain) is plain


def test_a_result_without_plans_summarises_a_planned_scenario_as_planless():
    """A result need not carry plans (``metrics.FinishedRun``): the summary then has none."""
    from tests.test_metrics import synthetic_log

    rows = {**synthetic_log(), "plan_version": np.zeros(5, int)}
    result = SimpleNamespace(status=RunStatus.NO_PLAN, reason="no plan", wall_time=1.0,
                             log=SimpleNamespace(arrays=lambda: rows))
    s = metrics.run_summary(result, SC)
    assert s["replans"] == 0 and s["planning_time_first_s"] is None
    assert s["plan_deviation_max_m"] is None and s["status"] == "no_plan"
