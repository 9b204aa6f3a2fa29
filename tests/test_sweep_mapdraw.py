"""The map.* sweep keys: a generated draw in a planned run and in its two line baselines."""

import math
import re
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.controllers import chain
from marv_mujoco.scenario.start import initial_conditions
from marv_mujoco.status import RunStatus
from marv_mujoco.sweep import planning_report
from marv_mujoco.sweep.jobs import expand
from marv_mujoco.sweep.spec import SweepError, load

BASE = Path(str(resources.files("marv_mujoco") / "studies" / "bases" / "open-planned.toml"))
SWEEP = f"""
[sweep]
base = "{BASE}"
seed = 5
samples = 1

[grid]
"marv.n_trailers" = [1]
"map.density" = ["low"]
"map.method" = ["planned", "poi", "all"]

[random]
"map.draw" = {{ integers = [0, 1000] }}
"""


def _write(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def jobs(tmp_path_factory):
    return expand(load(_write(tmp_path_factory.mktemp("sweep"), SWEEP)))


def test_one_draw_is_given_to_the_planner_and_to_both_baselines(jobs):
    planned, poi, all_ = (scn.parse(j.doc, "x") for j in jobs)
    assert [j.invalid for j in jobs] == ["", "", ""]
    assert planned.path.kind == "planned" and planned.planner.bounds == (-7.0, 7.0, -7.0, 7.0)
    assert planned.obstacles == poi.obstacles == all_.obstacles and len(planned.obstacles) == 8
    assert planned.run.goal == poi.run.goal == all_.run.goal
    assert planned.run.goal_heading == poi.run.goal_heading
    assert (poi.controller.avoidance.elements, all_.controller.avoidance.elements) == \
        ("poi", "all")
    # The plan clears the obstacles; the baselines have only the local law.
    assert not planned.controller.ablation.avoidance
    assert poi.controller.ablation.avoidance and all_.controller.ablation.avoidance
    # The baselines back along one straight line from the start's PoI to the goal ...
    seg, = poi.path.segments
    assert (seg.kind, seg.direction) == ("line", "backward") and seg.end == poi.run.goal
    # ... and their chain starts where the planned run's does.
    tractor, gamma, _uav, _yaw = initial_conditions(poi)
    ptractor, pgamma, _u, _y = initial_conditions(planned)
    assert np.allclose(tractor, ptractor, atol=1e-9) and np.allclose(gamma, pgamma)
    psi = chain.headings(tractor[2], gamma)
    assert np.allclose(chain.poi_of(tractor[0], tractor[1], psi, poi.controller.geometry),
                       seg.start, atol=1e-9)


def test_the_same_sweep_expands_to_the_same_jobs(jobs, tmp_path):
    again = expand(load(_write(tmp_path, SWEEP)))
    assert [j.key for j in again] == [j.key for j in jobs]


@pytest.mark.parametrize("old, new, message", [
    ('"poi", "all"]', '"lqr"]', "grid.map.method = 'lqr': allowed: planned, poi, all"),
    ('["low"]', '["dense"]', "grid.map.density = 'dense': allowed: low, medium, high"),
])
def test_a_bad_map_value_is_one_line(tmp_path, old, new, message):
    with pytest.raises(SweepError, match=re.escape(message)):
        load(_write(tmp_path, SWEEP.replace(old, new)))


def test_map_keys_need_a_draw(tmp_path):
    text = SWEEP.replace('[random]\n"map.draw" = { integers = [0, 1000] }', "") \
        .replace("samples = 1", "")
    with pytest.raises(SweepError, match="map.draw = None: the map.* keys need map.draw"):
        load(_write(tmp_path, text))


def test_study_success_needs_the_goal_no_contact_and_gamma_under_90_deg():
    ok = {"status": RunStatus.COMPLETED.value, "collision": False, "max_abs_gamma_deg": 45.0,
          "sim_time_s": 80.0, "planning_time_first_s": 0.5, "replans": 1}
    rows = [ok, {**ok, "max_abs_gamma_deg": 91.0}, {**ok, "collision": True},
            {**ok, "status": RunStatus.NO_PLAN.value, "planning_time_first_s": None},
            {**ok, "status": RunStatus.MISSED_GOAL.value}]
    assert [planning_report.study_success(r) for r in rows] == [True, False, False, False, False]
    c = planning_report.cell(rows)
    assert (c["runs"], c["success"], c["contact"], c["no_plan"]) == (5, 1, 1, 1)
    assert c["planning"] == "0.50 / 0.50" and c["time_to_goal"] == "80"
    assert math.isclose(float(c["replans"]), 1.0)


@pytest.mark.slow
def test_a_planned_draw_reaches_its_goal_and_its_row_is_the_same_on_a_rerun(jobs, tmp_path):
    from marv_mujoco.metrics import TIMING_KEYS
    from marv_mujoco.sweep.execute import RunContext, run_job

    ctx = RunContext(str(tmp_path))
    first, again = run_job(jobs[0], ctx), run_job(jobs[0], ctx)
    assert planning_report.study_success(first), first["reason"]
    assert first["planning_time_first_s"] > 0.0 and first["replans"] == 0

    def strip(row):
        return {k: v for k, v in row.items() if k not in TIMING_KEYS}

    assert strip(first) == strip(again)
