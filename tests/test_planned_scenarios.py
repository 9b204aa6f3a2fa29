"""The built-in planned scenarios are planned, followed and parked, on both backends."""

from __future__ import annotations

import math

import pytest

from marv_mujoco import scenario
from marv_mujoco.metrics import run_summary
from marv_mujoco.runner import simulate
from marv_mujoco.status import RunStatus

PLANNED = ("parallel-park", "dead-end", "cluttered", "parking-planned")
# m: the executed reference point's largest distance from the plan it follows
# (measured up to 2.8 cm, on MuJoCo in dead-end).
FOLLOW_BOUND = 0.05


def test_the_planned_scenarios_are_built_in_and_plan():
    for name in PLANNED:
        sc = scenario.load(name)
        assert sc.path.kind == "planned" and name in scenario.BUILTIN


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
@pytest.mark.parametrize("name", PLANNED)
def test_a_planned_scenario_completes_on_its_plan_with_no_contact(name, backend):
    sc = scenario.with_settings(scenario.load(name), {"run.backend": backend}, "test")
    r = simulate(sc)
    assert r.status is RunStatus.COMPLETED, r.reason
    s = run_summary(r, sc)
    assert s["goal_position_error_m"] <= 0.15 and s["goal_heading_error_rad"] <= 0.1
    assert s["min_hull_obstacle_distance_m"] > 0.0
    assert s["replans"] == 0
    assert s["plan_deviation_max_m"] <= FOLLOW_BOUND
    assert max(s["max_abs_gamma_deg"]) < 90.0
    assert math.isfinite(s["planning_time_first_s"])
