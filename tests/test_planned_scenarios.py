"""The built-in planned scenarios are planned, followed and parked, on both backends."""

from __future__ import annotations

import math

import pytest

from marv_mujoco import scenario
from marv_mujoco.metrics import run_summary
from marv_mujoco.planning import ChainStart, plan
from marv_mujoco.planning.from_scenario import problem_from_scenario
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
@pytest.mark.parametrize("name", PLANNED)
def test_a_planned_scenario_is_bounded_by_its_node_cap_not_by_the_clock(name):
    # A search cut by the wall-clock budget would end differently on a slower machine.
    sc = scenario.load(name)
    spec = sc.planner
    start = ChainStart.from_pose(sc.initial.pose, [0.0] * sc.controller.geometry.n_trailers)
    p = plan(problem_from_scenario(sc, sc.obstacles, start), spec)
    assert spec.max_expansions > 0
    assert p.expansions <= spec.max_expansions / 3  # headroom for other plans of the run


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


PILLAR_ON_THE_PLAN = {
    "run": {"name": "planned-pillar", "backend": "kinematic", "duration": 120.0,
            "goal": [-9.0, 0.0], "goal_heading_deg": 0.0},
    "control": {"path_speed": 0.15},
    "ablation": {"avoidance": False},  # the plan alone must clear the pillar
    "path": {"kind": "planned"},
    "initial": {"pose_deg": [0.0, 0.0, 0.0]},
    "perception": {"enabled": True, "obstacles": "perceived"},
    "planner": {"bounds": [-12.0, 2.0, -4.0, 4.0]},
    # Unknown to the first plan (the map starts empty), which backs straight through it.
    "obstacles": [{"x": -5.5, "y": 0.0, "radius": 0.15}],
}


@pytest.mark.slow
@pytest.mark.parametrize("camera", [True, False], ids=["camera", "blind"])
def test_a_perceived_pillar_on_the_plan_is_planned_around_and_blind_it_is_hit(camera):
    doc = {k: (dict(v) if isinstance(v, dict) else v) for k, v in PILLAR_ON_THE_PLAN.items()}
    doc["perception"] = {**doc["perception"], "enabled": camera}
    sc = scenario.parse(doc, "pillar.toml")
    r = simulate(sc)
    if not camera:
        assert r.status is RunStatus.COLLISION and len(r.plans) == 1
        return
    assert r.status is RunStatus.COMPLETED, r.reason
    assert len(r.plans) == 2 and "newly confirmed obstacle at (-5.50, 0.00)" in r.plans[1].why
    s = run_summary(r, sc)
    assert s["min_hull_obstacle_distance_m"] >= sc.planner.clearance - 0.05
    assert s["plan_deviation_max_m"] <= FOLLOW_BOUND
