"""A planned path in the loop: its scenario keys, the first plan, replans, no_plan and the log.

The planner is a stand-in here (a straight backward line from the chain's PoI to
the goal, ``straight_planner``), so these tests check the loop, not the search.
"""

import copy
import json
import math
import subprocess
import sys

import numpy as np
import pytest
import tomli_w

from marv_mujoco import planning
from marv_mujoco import scenario as scn
from marv_mujoco.cli import main
from marv_mujoco.controllers import chain, maneuver
from marv_mujoco.controllers.params import DEG, Obstacle
from marv_mujoco.planned_run import Replanner
from marv_mujoco.planning.from_scenario import problem_from_scenario
from marv_mujoco.planning.problem import ChainStart, NoPlanError, Plan
from marv_mujoco.runner import simulate
from marv_mujoco.status import RunStatus

# The default chain (N = 2) straight along +x from the origin has its PoI at (-1.69, 0).
POI = (-1.69, 0.0)
DOC = {
    "run": {"name": "planned", "backend": "kinematic", "duration": 15.0,
            "goal": [POI[0] - 1.5, 0.0], "goal_heading_deg": 0.0},
    "control": {"path_speed": 0.15},
    "path": {"kind": "planned"},
    "initial": {"pose_deg": [0.0, 0.0, 0.0]},
    "planner": {"clearance": 0.1, "gamma_margin_deg": 50.0, "replan_gamma_error_deg": 20.0,
                "bounds": [-8.0, 4.0, -4.0, 4.0]},
    "obstacles": [{"x": -2.5, "y": 2.5, "radius": 0.2}],
}


def doc(**tables):
    """DOC with some tables' keys set (a value None removes the key)."""
    d = copy.deepcopy(DOC)
    for table, keys in tables.items():
        for k, v in keys.items():
            if v is None:
                d[table].pop(k, None)
            else:
                d.setdefault(table, {})[k] = v
    return d


def straight_planner(problem, spec, shift=(0.0, 0.0)):
    """A plan that reverses the PoI straight to the goal, the chain as it starts.

    Args:
        problem: the planning problem.
        spec: the [planner] table (unused).
        shift: m, the whole plan moved by this much (a plan the chain is not on).
    """
    st, g = problem.start, problem.goal
    psi = np.asarray(st.psi, float)
    poi = np.array(chain.poi_of(st.x, st.y, psi, problem.geometry)) + shift
    end = np.array([g.x, g.y]) + shift
    d = float(np.linalg.norm(end - poi))
    u = (end - poi) / d
    s = np.linspace(0.0, d, int(d / 0.02) + 2)
    axles = chain.axle_positions(st.x, st.y, psi, problem.geometry) + shift
    return Plan(segments=(maneuver.line_segment(tuple(poi), tuple(end), maneuver.BACKWARD),),
                s=s, direction=-np.ones_like(s), axles=axles[None] + s[:, None, None] * u,
                psi=np.repeat(psi[None], len(s), 0), poi=poi[None] + s[:, None] * u,
                planning_time=0.01, expansions=1)


class Counting:
    """A planner that answers with `plans[i]` on its i-th call (the last one after)."""

    def __init__(self, *plans):
        self.plans, self.problems = plans, []

    def __call__(self, problem, spec):
        self.problems.append(problem)
        make = self.plans[min(len(self.problems), len(self.plans)) - 1]
        return make(problem, spec)


def shifted(problem, spec):
    return straight_planner(problem, spec, shift=(0.0, 0.5))


def refuse(problem, spec):
    raise NoPlanError("the goal is enclosed")


# --- the scenario ---------------------------------------------------------------------------

def test_planned_scenario_parses_pose_and_planner_keys_in_degrees():
    d = doc(initial={"pose_deg": [1.0, -2.0, 90.0]}, run={"goal": [1.0, -6.0]},
            planner={"bounds": [-5.0, 5.0, -9.0, 5.0]})
    sc = scn.parse(d, "t.toml")
    assert sc.initial.pose == pytest.approx((1.0, -2.0, math.pi / 2))  # x, y stay metres
    assert sc.planner.gamma_margin == pytest.approx(50 * DEG)
    assert sc.planner.replan_gamma_error == pytest.approx(20 * DEG)
    assert sc.planner.bounds == (-5.0, 5.0, -9.0, 5.0)
    tractor, gamma, _uav, yaw = scn.initial_conditions(sc)
    assert tractor == pytest.approx((1.0, -2.0, math.pi / 2)) and yaw == pytest.approx(math.pi / 2)
    # The stand-in path runs backward from the start's PoI to the goal.
    start = sc.path_geometry.at(0.0)
    assert (start.x, start.y) == pytest.approx((1.0, -2.0 - 1.69))
    # The resolved scenario loads back to itself, [planner] included.
    import tomllib
    assert scn.parse(tomllib.loads(scn.dumps(sc)), sc.source) == sc
    assert "planner" not in scn.to_dict(scn.load("parking"))  # other paths write none


BAD = [
    ({"planner": {"budget": 0.0}}, "planner.budget = 0.0: must be > 0"),
    ({"planner": {"clearance": -0.1}}, "planner.clearance = -0.1: must be >= 0"),
    ({"planner": {"clearance": math.inf}}, "planner.clearance = inf: expected a finite"),
    ({"planner": {"resolution": 0.0}}, "planner.resolution = 0.0: must be > 0"),
    ({"planner": {"bounds": [1.0, 0.0, 0.0, 1.0]}}, "planner.bounds = [1.0, 0.0, 0.0, 1.0]: "
     "expected [x_min, x_max, y_min, y_max]"),
    ({"planner": {"turn_fraction": 1.5}}, "planner.turn_fraction = 1.5: must be within 0..1"),
    ({"run": {"goal": [-2.5, 2.5]}}, "run.goal = [-2.5, 2.5]: lies inside obstacles[0]"),
    ({"run": {"goal": [-20.0, 0.0]}}, "run.goal = [-20.0, 0.0]: lies outside planner.bounds"),
    ({"run": {"goal_element": "uav"}}, "run.goal_element = 'uav': allowed: poi, tractor"),
    # A tractor goal: its own point, and its straight chain's PoI (the planner's target).
    ({"run": {"goal": [-2.5, 2.5], "goal_element": "tractor"}}, "run.goal = [-2.5, 2.5]: lies "
     "inside obstacles[0] (at (-2.5, 2.5)); the tractor's goal must be at least"),
    ({"run": {"goal": [-0.8, 2.5], "goal_element": "tractor"}}, "run.goal = [-0.8, 2.5]: the "
     "PoI of its straight chain there, (-2.490, 2.500) m, lies inside obstacles[0]"),
    ({"run": {"goal": [-7.0, 0.0], "goal_element": "tractor"}}, "run.goal = [-7.0, 0.0]: the "
     "PoI of its straight chain there, (-8.690, 0.000) m, lies outside planner.bounds"),
    ({"run": {"goal": None, "goal_heading_deg": None}}, "run.goal = None: path.kind = "
     '"planned" needs run.goal'),
    ({"run": {"goal_heading_deg": None}}, 'run.goal_heading = None: path.kind = "planned" '
     "needs run.goal_heading"),
    ({"initial": {"pose_deg": None}}, 'initial.pose = None: path.kind = "planned" needs pose'),
    ({"initial": {"path_s": 1.0}}, "initial.path_s = 1.0: must be 0"),
    ({"initial": {"pose_deg": [3.9, 0.0, 0.0]}}, "initial.pose = [3.9, 0.0, 0.0]: puts the "
     "chain's collision hull outside planner.bounds"),
    ({"initial": {"pose_deg": [-2.5, 2.4, 0.0]}}, "obstacles[0] = {"),  # start in collision
    ({"control": {"path_speed": -0.15}}, 'control.path_speed = -0.15: must be > 0 with '
     'path.kind = "planned"'),
]


@pytest.mark.parametrize(("change", "message"), BAD, ids=[m.split(":")[0] for _c, m in BAD])
def test_bad_planned_input_is_one_line_exit_2(tmp_path, capsys, change, message):
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(doc(**change)))
    rc = main(["run", str(path), "--quiet", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert message in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("table", [{"planner": {"budget": 1.0}}, {"initial": {"pose": [0, 0, 0]}}])
def test_planned_keys_refused_on_another_path(table):
    d = {"path": {"kind": "line"}, **table}
    with pytest.raises(scn.ScenarioError, match='only with path.kind = "planned"'):
        scn.parse(d, "t.toml")


def test_console_script_refuses_a_zero_budget_in_one_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(doc(planner={"budget": 0.0})))
    r = subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "run", str(path), "--quiet",
                        "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert "planner.budget = 0.0: must be > 0" in r.stderr


# --- the problem ----------------------------------------------------------------------------

def test_problem_from_scenario_limits_bounds_and_obstacles():
    sc = scn.parse(doc(planner={"bounds": None, "margin": 2.0}), "t.toml")
    start = ChainStart.from_pose(sc.initial.pose, (0.0, 0.0))
    p = problem_from_scenario(sc, sc.obstacles, start)
    assert p.limits.gamma == pytest.approx(sc.run.jackknife_limit - 50 * DEG)
    assert p.limits.speed == 0.15 and p.limits.track == pytest.approx(0.33)
    assert p.limits.turn_rate == sc.limits.tractor_rotation_speed
    assert (p.goal.x, p.goal.y, p.goal.heading) == (POI[0] - 1.5, 0.0, 0.0)
    x0, x1, y0, y1 = p.bounds  # the start, the goal and the obstacle, grown by the margin
    assert x0 == pytest.approx(POI[0] - 1.5 - 2.0) and x1 == pytest.approx(2.0)
    assert y0 == pytest.approx(-2.0) and y1 == pytest.approx(2.5 + 0.2 + 2.0)
    assert set(p.hull.element) == {0, 1, 2}


def test_a_tractor_goal_is_planned_as_its_straight_chains_poi():
    # The tractor at (-4, 1) facing -x: its straight chain's PoI lies 1.69 m ahead of it.
    sc = scn.parse(doc(run={"goal": [-4.0, 1.0], "goal_heading_deg": 180.0,
                            "goal_element": "tractor"},
                       planner={"bounds": None, "margin": 0.5}), "t.toml")
    start = ChainStart.from_pose(sc.initial.pose, (0.0, 0.0))
    p = problem_from_scenario(sc, sc.obstacles, start)
    assert p.goal.element == "tractor"
    assert (p.goal.x, p.goal.y, abs(p.goal.heading)) == pytest.approx((-4.0 + 1.69, 1.0, math.pi))
    # The automatic box holds the tractor's goal beyond its PoI target, and the start's chain.
    assert p.bounds == pytest.approx((-4.0 - 0.5, 0.5, -0.5, 2.5 + 0.2 + 0.5))
    # Before it is planned, the stand-in path backs the PoI to that target.
    end = sc.path_geometry.at(sc.path_geometry.length)
    assert (end.x, end.y) == pytest.approx((-4.0 + 1.69, 1.0))


def test_perceived_first_plan_knows_only_the_prior_map():
    d = doc(perception={"obstacles": "perceived"})
    d["obstacles"].append({"x": -2.5, "y": -2.5, "radius": 0.2, "known": True})
    planner = Counting(straight_planner)
    r = simulate(scn.parse(d, "t.toml"), planner=planner)
    assert r.status is RunStatus.COMPLETED, r.reason
    assert [(o.x, o.y) for o in planner.problems[0].obstacles] == [(-2.5, -2.5)]
    oracle = Counting(straight_planner)
    simulate(scn.parse(doc(), "t.toml"), planner=oracle)
    assert [(o.x, o.y) for o in oracle.problems[0].obstacles] == [(-2.5, 2.5)]


# --- in the loop ----------------------------------------------------------------------------

def test_planned_run_follows_its_plan_and_logs_the_version(tmp_path, monkeypatch):
    monkeypatch.setattr(planning, "plan", straight_planner)  # the runner's default planner
    path = tmp_path / "ok.toml"
    path.write_text(tomli_w.dumps(doc()))
    rc = main(["run", str(path), "--quiet", "--no-plots", "--out", str(tmp_path / "out")])
    assert rc == 0
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["status"] == "completed" and s["goal_reached"] is True
    assert s["replans"] == 0 and s["plan_cusps"] == 0
    assert s["plan_length_m"] == pytest.approx(1.5)
    assert s["planning_time_first_s"] == s["planning_time_total_s"] == 0.01
    assert 0.0 <= s["plan_deviation_max_m"] < 0.02  # on the plan, samples 2 cm apart
    assert s["path_progress_m"] == pytest.approx(1.5, abs=0.01)
    z = np.load(tmp_path / "out" / "trajectory.npz")
    assert z["plan_version"].shape == z["t"].shape and not z["plan_version"].any()
    loaded = scn.load(str(tmp_path / "out" / "scenario.toml"))
    assert loaded.path.kind == "planned"


def test_unplanned_run_has_no_plan_keys(paper_short):
    s, arrays = paper_short
    assert "plan_version" not in arrays
    assert not {"replans", "plan_length_m", "plan_deviation_max_m"} & s.keys()


@pytest.fixture(scope="module")
def paper_short():
    from marv_mujoco.metrics import run_summary
    sc = scn.with_run(scn.load("parking"), "test", backend="kinematic", duration=2.0)
    r = simulate(sc)
    return run_summary(r, sc), r.log.arrays()


def test_no_plan_at_the_start_ends_the_run_exit_1(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(planning, "plan", refuse)
    path = tmp_path / "enclosed.toml"
    path.write_text(tomli_w.dumps(doc()))
    rc = main(["run", str(path), "--quiet", "--out", str(tmp_path / "out")])
    assert rc == 1
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["status"] == "no_plan" and "the goal is enclosed" in s["reason"]
    assert s["replans"] == 0 and s["plan_length_m"] is None
    assert (tmp_path / "out" / "trajectory.npz").exists()
    assert capsys.readouterr().out.startswith("no_plan: ")


def test_replan_on_path_error_counts_and_versions():
    sc = scn.parse(doc(), "t.toml")
    planner = Counting(shifted, straight_planner)  # the first plan lies 0.5 m off the chain
    r = simulate(sc, planner=planner)
    assert r.status is RunStatus.COMPLETED, r.reason
    v = r.log.arrays()["plan_version"]
    assert v[0] == 0 and v[-1] == 1 and np.all(np.diff(v) >= 0)
    assert [p.version for p in r.plans] == [0, 1] and "replan_path_error" in r.plans[1].why
    assert r.plans[1].row == int(np.argmax(v == 1)) == 1  # the first instant that could see it
    # The replan starts where the chain is (its measured state).
    assert planner.problems[1].start.x == pytest.approx(r.log.arrays()["tractor_pose"][1, 0])
    from marv_mujoco.metrics import run_summary
    s = run_summary(r, sc)
    assert s["replans"] == 1 and s["planning_time_total_s"] == pytest.approx(0.02)
    # Row 0 followed the shifted plan, 0.5 m off; each row is measured against its own plan.
    assert s["plan_deviation_max_m"] == pytest.approx(0.5, abs=0.011)


def veering(problem, spec):
    """The straight plan whose PoI samples drift sideways, 0.5 m by its end."""
    p = straight_planner(problem, spec)
    poi = p.poi + np.outer(p.s / p.s[-1], (0.0, 0.5))
    return Plan(p.segments, p.s, p.direction, p.axles, p.psi, poi, planning_time=0.01)


def split(problem, spec):
    """The straight plan in two segments, split halfway."""
    p = straight_planner(problem, spec)
    a, b = p.segments[0].points[0], p.segments[0].points[-1]
    mid = tuple(0.5 * (a + b))
    segs = (maneuver.line_segment(tuple(a), mid, maneuver.BACKWARD),
            maneuver.line_segment(mid, tuple(b), maneuver.BACKWARD))
    return Plan(segs, p.s, p.direction, p.axles, p.psi, p.poi, planning_time=0.01)


@pytest.mark.parametrize("sensing", [{}, {"delay_steps": 1}], ids=["controller", "truth"])
def test_progress_adds_up_over_plans(sensing):
    # A short stall window: the judge's progress must not fall back where a plan starts.
    d = doc(run={"stall_time": 2.0, "duration": 25.0}, **({"sensing": sensing} if sensing else {}))
    sc = scn.parse(d, "t.toml")
    r = simulate(sc, planner=Counting(veering, split))
    assert r.status is RunStatus.COMPLETED, r.reason
    a = r.log.arrays()
    k = r.plans[1].row
    assert a["path_s"][k - 1] > 0.8 and a["path_s"][k] < 0.1  # the new plan starts at 0
    from marv_mujoco.metrics import run_summary
    s = run_summary(r, sc)
    assert s["replans"] == 1 and s["path_progress_m"] == pytest.approx(1.5, abs=0.02)
    assert s["goal_reached"] is True and s["segments_reached"] == 2
    # The last plan's first segment ended after it was made, not where an older plan passed.
    assert s["segment_end_times_s"][0] > a["t"][k]


def test_replanning_off_plans_once():
    sc = scn.parse(doc(planner={"replan": False}, run={"duration": 3.0}), "t.toml")
    r = simulate(sc, planner=Counting(shifted, straight_planner))
    assert len(r.plans) == 1 and not r.log.arrays()["plan_version"].any()


def test_no_plan_at_a_replan_keeps_what_was_driven():
    sc = scn.parse(doc(), "t.toml")
    r = simulate(sc, planner=Counting(shifted, refuse))
    assert r.status is RunStatus.NO_PLAN
    assert r.reason.startswith("no_plan: replanning (the PoI is 0.")
    assert "the goal is enclosed" in r.reason
    assert r.log.n == 1  # the instant before the replan


def test_past_max_replans_is_no_plan():
    sc = scn.parse(doc(planner={"max_replans": 2}), "t.toml")
    planner = Counting(shifted)  # every plan lies off the chain
    r = simulate(sc, planner=planner)
    assert r.status is RunStatus.NO_PLAN and "planner.max_replans = 2" in r.reason
    assert len(r.plans) == 3 and len(planner.problems) == 3


def test_over_budget_is_no_plan():
    def slow(problem, spec):
        p = straight_planner(problem, spec)
        return Plan(p.segments, p.s, p.direction, p.axles, p.psi, p.poi, planning_time=9.0)

    r = simulate(scn.parse(doc(planner={"budget": 1.0}), "t.toml"), planner=slow)
    assert r.status is RunStatus.NO_PLAN and "planner.budget = 1 s" in r.reason


def test_replan_triggers_obstacle_gamma_and_stall():
    from marv_mujoco.controllers.state import MarvState

    sc = scn.parse(doc(planner={"replan_path_error": 1.0}), "t.toml")
    rp = Replanner(sc, straight_planner)
    rp.first(ChainStart.from_pose((0.0, 0.0, 0.0), (0.0, 0.0)), ())

    def marv(gamma):
        psi = chain.headings(0.0, np.asarray(gamma, float))
        return MarvState(x0=0.0, y0=0.0, psi=tuple(psi), u0=0.0, w0=0.0,
                         psi_rate=(0.0, 0.0, 0.0))

    ok = marv((0.0, 0.0))
    assert rp.why(5, ok, 0.0, (), math.inf) is None
    on_path = Obstacle(POI[0] - 1.0, 0.0, 0.1)  # across what is left of the plan
    assert "newly confirmed obstacle" in rp.why(5, ok, 0.0, (on_path,), math.inf)
    assert rp.why(5, ok, 1.4, (Obstacle(POI[0] - 1.0, 3.0, 0.1),), math.inf) is None
    assert "gamma_2 is 30.0 deg" in rp.why(5, marv((0.0, 30 * DEG)), 0.0, (), math.inf)
    assert rp.why(rp.stall_rows - 1, ok, 0.0, (), 0.0) is None  # too soon after the plan
    assert "a stall" in rp.why(rp.stall_rows, ok, 0.0, (), 0.0)
    assert rp.why(rp.stall_rows, ok, 1.3, (), 0.0) is None  # slowing onto the plan's end
    assert rp.why(5, ok, math.nan, (on_path,), 0.0) is None  # before the first check


def test_environments_refuse_a_planned_path():
    from marv_mujoco.envs.formation_env import MarvFormationEnv

    with pytest.raises(scn.ScenarioError, match="path.kind = 'planned': the environments"):
        MarvFormationEnv(scn.parse(doc(), "t.toml"))


PERCEIVED = {
    "run": {"name": "planned-pillar", "backend": "kinematic", "duration": 40.0,
            "goal": [-9.0, 0.0], "goal_heading_deg": 0.0},
    "control": {"path_speed": 0.15},
    "path": {"kind": "planned"},
    "initial": {"pose_deg": [0.0, 0.0, 0.0]},
    "perception": {"enabled": True, "obstacles": "perceived"},
    "planner": {"bounds": [-12.0, 2.0, -4.0, 4.0]},
    "obstacles": [{"x": -5.5, "y": 0.0, "radius": 0.15}],  # on the first plan's line
}


@pytest.mark.slow
@pytest.mark.parametrize("camera", [True, False], ids=["camera", "blind"])
def test_a_confirmed_pillar_on_the_plan_replans(camera):
    d = copy.deepcopy(PERCEIVED)
    d["perception"]["enabled"] = camera
    r = simulate(scn.parse(d, "t.toml"), planner=Counting(straight_planner))
    if not camera:  # nothing is seen, nothing replans: the plan drives into the pillar
        assert r.status is RunStatus.COLLISION and len(r.plans) == 1
        return
    assert len(r.plans) >= 2 and "newly confirmed obstacle at (-5.50" in r.plans[1].why
    v = r.log.arrays()["plan_version"]
    assert v[r.plans[1].row] == 1 and not v[:r.plans[1].row].any()


def test_the_uav_starts_over_the_first_legs_reference_element():
    sc = scn.parse(doc(), "t.toml")
    forward = maneuver.Maneuver((maneuver.line_segment((0.0, 0.0), (2.0, 0.0),
                                                       maneuver.FORWARD),), free_cusps=True)
    for path, ref in ((None, POI), (forward, (0.0, 0.0))):
        planned = sc if path is None else sc.with_plan(path)
        tractor, _gamma, uav, _yaw = scn.initial_conditions(planned)
        assert tractor == pytest.approx((0.0, 0.0, 0.0))  # the chain starts at its pose
        other = (0.0, 0.0) if path is None else POI
        assert math.dist(uav[:2], ref) < math.dist(uav[:2], other)


def forward_planner(problem, spec):
    """Drive the tractor's axle 1 m forward, straight; the plan's PoI samples lie 0.5 m off."""
    st = problem.start
    psi = np.asarray(st.psi, float)
    a = np.array([st.x, st.y])
    u = np.array([math.cos(psi[0]), math.sin(psi[0])])
    s = np.linspace(0.0, 1.0, 51)
    axles = chain.axle_positions(st.x, st.y, psi, problem.geometry)[None] \
        + s[:, None, None] * u
    poi = np.array(chain.poi_of(st.x, st.y, psi, problem.geometry)) + s[:, None] * u + (0, 0.5)
    return Plan((maneuver.line_segment(tuple(a), tuple(a + u), maneuver.FORWARD),), s,
                np.ones_like(s), axles, np.repeat(psi[None], len(s), 0), poi)


def test_forward_legs_are_measured_at_the_tractors_axle():
    from marv_mujoco.controllers.state import MarvState
    from marv_mujoco.planned_run import deviation

    sc = scn.parse(doc(), "t.toml")
    rp = Replanner(sc, forward_planner)
    plan = rp.first(ChainStart.from_pose((0.0, 0.0, 0.0), (0.0, 0.0)), ())
    marv = MarvState(x0=0.3, y0=0.0, psi=(0.0, 0.0, 0.0), u0=0.1, w0=0.0,
                     psi_rate=(0.0, 0.0, 0.0))
    assert rp.why(5, marv, 0.3, (), math.inf) is None  # the axle is on the plan
    off = replace_y(marv, 0.4)
    assert "the tractor's axle is 0.400 m from the plan" in rp.why(5, off, 0.3, (), math.inf)
    poi = (POI[0] + 0.3, 0.0)
    d = deviation(plan, [poi, poi], [(0.3, 0.0), (0.3, 0.0)], [0.3, math.nan])
    assert d == pytest.approx([0.0, 0.5], abs=1e-9)  # unknown progress: the PoI


def replace_y(marv, y):
    import dataclasses
    return dataclasses.replace(marv, y0=y)


def test_the_planner_in_the_loop_reaches_the_goal():
    """planning.plan itself, followed by the paper's stack on the kinematic backend."""
    sc = scn.parse(doc(run={"goal": [-4.0, 1.5], "duration": 90.0}), "t.toml")
    r = simulate(sc)
    assert r.status is RunStatus.COMPLETED, r.reason
    from marv_mujoco.metrics import run_summary
    s = run_summary(r, sc)
    assert s["goal_reached"] and s["replans"] == 0
    assert s["min_hull_obstacle_distance_m"] >= sc.planner.clearance - 0.02
    assert s["plan_deviation_max_m"] < 0.05


def test_a_planned_tractor_goal_ends_with_the_tractor_there_and_a_poi_goal_does_not():
    # The real planner, a 3.3-5 m straight reverse: the same goal of either element.
    ends = {}
    for element in ("tractor", "poi"):
        sc = scn.parse(doc(run={"goal": [-5.0, 0.0], "goal_element": element,
                                "duration": 40.0}), "t.toml")
        r = simulate(sc)
        assert r.status is RunStatus.COMPLETED, r.reason
        name = "tractor" if element == "tractor" else "PoI"
        assert r.reason.startswith(f"the {name} reached its goal"), r.reason
        ends[element] = r.log.arrays()["tractor_pose"][-1]
        plan = r.plans[-1].plan
        assert plan.axles[-1, 0] == pytest.approx((-5.0, 0.0) if element == "tractor" else
                                                  (-5.0 + 1.69, 0.0), abs=0.03)
    tractor = ends["tractor"]
    assert math.hypot(tractor[0] + 5.0, tractor[1]) <= sc.run.goal_tolerance
    assert abs(math.remainder(tractor[2], 2 * math.pi)) <= sc.run.goal_heading_tolerance
    assert ends["poi"][:2] == pytest.approx((-5.0 + 1.69, 0.0), abs=0.05)  # 1.69 m short
