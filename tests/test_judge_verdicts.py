"""The judge's verdicts one instant at a time: each status, its boundary, its order and its reason.

The judge decides a run's status; these tests feed it hand-made instants (no
simulation), so each check is seen on its own, at its limit and beside the
others. The batched judge of the vector environment is held to the same
verdicts on the same instants. One short kinematic run takes a hand-laid line's
tractor goal end to end.
"""

import dataclasses
import math

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.backends.base import Contact
from marv_mujoco.controllers import chain
from marv_mujoco.controllers.state import Commands, MarvState, SystemState, UavState
from marv_mujoco.envs.batch_judge import CODES, NONE, BatchJudge
from marv_mujoco.judge import Judge, goal_error
from marv_mujoco.status import RunStatus

STILL = Commands(np.zeros(2), np.zeros(4))
LIMIT = math.radians(95.0)
TOUCH = (Contact(1, "trailer 2"),)


def state(t=1.0, psi=(0.0, 0.0, 0.0), x0=0.0, y0=0.0, uav_z=1.3):
    """The chain at an instant; the UAV still, uav_z m above the origin (its formation height)."""
    z = np.zeros(3)
    psi = np.array(psi, float)
    return SystemState(t, MarvState(x0, y0, psi, 0.0, 0.0, np.zeros(len(psi))),
                       UavState(np.array([0.0, 0.0, uav_z]), z, 0.0, 0.0))


def circle(**settings):
    """The paper's circle (closed, V_e = -0.15 m/s, T_s = 0.1 s), with run settings."""
    return scn.with_settings(scn.load("paper-circle"),
                             {f"run.{k}": v for k, v in settings.items()}, "test")


def line(speed=-0.15, **settings):
    """An open 4 m line along +x; reversing from s = 4 m to 0, or forward from 0 to 4 m."""
    return scn.with_settings(scn.load("paper-circle"), {
        "path.kind": "polyline", "path.waypoints": [[0.0, 0.0], [4.0, 0.0]],
        "control.path_speed": speed, "initial.path_s": 4.0 if speed < 0 else 0.0,
        **{f"run.{k}": v for k, v in settings.items()}}, "test")


def arrive(judge, st, end=0.0, before=0.1):
    """Judge an instant `before` m short of the end, then `st` at the end; the last verdict."""
    assert judge.check(state(st.t - 0.1, st.marv.psi), end + before, 0.0, STILL, ()) is None
    return judge.check(st, end, 0.0, STILL, ())


def moving(judge, n, s0, ds, t0=0.0, **kw):
    """n instants advancing ds each from s0; the verdicts, None while it goes on."""
    return [judge.check(state(t0 + 0.1 * (i + 1)), s0 + ds * (i + 1), 0.0, STILL,
                        kw.get("contacts", ())) for i in range(n)]


# --- jackknife, divergence, non-finite commands: they stop at once ---------------------


@pytest.mark.parametrize("worst", [0, 1])
def test_a_hitch_angle_past_the_limit_is_a_jackknife_naming_the_worst_hitch(worst):
    psi = [0.0, 0.0, 0.0]
    gammas = [0.5, 0.5]
    gammas[worst] = LIMIT + 0.01
    psi[1] = psi[0] - gammas[0]
    psi[2] = psi[1] - gammas[1]
    v = Judge(circle(), 100).check(state(2.5, psi), 0.0, 0.0, STILL, ())
    assert v.status is RunStatus.JACKKNIFE and v.stops
    assert f"|gamma_{worst + 1}| = {math.degrees(LIMIT + 0.01):.1f} deg > 95 deg" in v.reason
    assert "t = 2.5 s" in v.reason


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_hitch_angle_at_the_limit_is_no_jackknife_and_just_past_it_is(sign):
    sc = circle(jackknife_limit_deg=90.0)
    at = Judge(sc, 100).check(state(psi=(0.0, -sign * math.pi / 2, -sign * math.pi / 2)),
                              0.0, 0.0, STILL, ())
    assert at is None
    past = Judge(sc, 100).check(state(psi=(0.0, -sign * 1.5708, -sign * 1.5708)),
                                0.0, 0.0, STILL, ())
    assert past.status is RunStatus.JACKKNIFE


def test_the_path_error_past_its_limit_diverges_and_at_it_does_not():
    sc = circle(divergence_path_error=0.5)
    assert Judge(sc, 100).check(state(), 0.0, 0.5, STILL, ()) is None
    v = Judge(sc, 100).check(state(3.0), 0.0, 0.51, STILL, ())
    assert v.status is RunStatus.DIVERGED and v.stops
    assert v.reason == "diverged: PoI 0.51 m from the path at t = 3.0 s (limit 0.5 m)"


@pytest.mark.parametrize("bad", [("tractor", 0, math.nan), ("tractor", 1, math.inf),
                                 ("uav", 0, -math.inf), ("uav", 3, math.nan)])
def test_a_non_finite_command_of_either_robot_diverges(bad):
    who, i, value = bad
    cmd = {"tractor": np.zeros(2), "uav": np.zeros(4)}
    cmd[who][i] = value
    v = Judge(circle(), 100).check(state(4.0), 0.0, 0.0, Commands(**cmd), ())
    assert v.status is RunStatus.DIVERGED and v.stops
    assert v.reason == "diverged: non-finite command at t = 4.0 s"


def test_a_jackknife_comes_before_a_divergence_and_a_divergence_before_a_collision():
    sc = circle(divergence_path_error=0.5)
    bent = state(psi=(0.0, -1.7, -1.7))
    nan = Commands(np.array([math.nan, 0.0]), np.zeros(4))
    assert Judge(sc, 9).check(bent, 0.0, 1.0, nan, TOUCH).status is RunStatus.JACKKNIFE
    v = Judge(sc, 9).check(state(), 0.0, 1.0, nan, TOUCH)
    assert v.status is RunStatus.DIVERGED and "PoI 1.00 m" in v.reason
    v = Judge(sc, 9).check(state(), 0.0, 0.0, nan, TOUCH)
    assert v.status is RunStatus.DIVERGED and "non-finite" in v.reason


# --- collisions ---------------------------------------------------------------------------


def test_a_contact_is_a_collision_that_stops_the_run_by_default():
    v = Judge(circle(), 100).check(state(5.0), 0.0, 0.0, STILL, TOUCH)
    assert v.status is RunStatus.COLLISION and v.stops
    assert v.reason == "collision: trailer 2 touched obstacle 1 at t = 5.0 s"


def test_a_collision_counts_the_other_contacts_of_its_instant():
    contacts = (Contact(0, "tractor"), Contact(2, "uav", "uav"), Contact(1, "trailer 1"))
    v = Judge(circle(), 100).check(state(5.0), 0.0, 0.0, STILL, contacts)
    assert v.reason == "collision: tractor touched obstacle 0 at t = 5.0 s (and 2 more)"
    v = Judge(circle(), 100).check(state(5.0), 0.0, 0.0, STILL, contacts[:2])
    assert v.reason.endswith("(and 1 more)")


def test_a_collision_not_in_stop_on_lets_the_run_go_on_and_is_its_status():
    judge = Judge(circle(stop_on=["stalled"]), 1100)
    assert judge.check(state(1.0), -0.015, 0.0, STILL, TOUCH) is None
    assert moving(judge, 5, -0.015, -0.015, 1.0) == [None] * 5
    assert judge.check(state(2.0), -0.1, 0.0, STILL, TOUCH) is None  # a second contact
    status, reason = judge.final("ran the full 110 s")
    assert status is RunStatus.COLLISION
    assert reason == ("collision: trailer 2 touched obstacle 1 at t = 1.0 s; the run went on "
                      "(run.stop_on = ['stalled']) and ran the full 110 s")


def test_after_a_first_failure_a_stopping_one_gives_the_status_and_both_reasons():
    judge = Judge(circle(stop_on=[], divergence_path_error=0.5), 100)
    assert judge.check(state(1.0), -0.015, 0.0, STILL, TOUCH) is None
    v = judge.check(state(2.0), -0.03, 0.6, STILL, ())
    assert v.status is RunStatus.DIVERGED and v.stops
    assert v.reason == ("diverged: PoI 0.60 m from the path at t = 2.0 s (limit 0.5 m); "
                        "earlier, collision: trailer 2 touched obstacle 1 at t = 1.0 s")


def test_with_collisions_in_stop_on_a_later_contact_still_stops_after_a_stall_on_record():
    sc = circle(stop_on=["collision"], stall_time=1.0)
    judge = Judge(sc, 100)
    verdicts = moving(judge, 11, 0.0, 0.0)  # standing still: a stall, not stopping
    assert verdicts == [None] * 11 and judge.first.status is RunStatus.STALLED
    v = judge.check(state(1.2), 0.0, 0.0, STILL, TOUCH)
    assert v.status is RunStatus.COLLISION and v.stops and "earlier, stalled" in v.reason


# --- stalls -------------------------------------------------------------------------------


def test_the_stall_window_is_the_stall_time_in_control_periods():
    assert Judge(circle(stall_time=2.0), 100).window == 20
    assert Judge(circle(stall_time=0.04), 100).window == 1
    assert Judge(circle(stall_time=0.26), 100).window == 3


def test_a_chain_that_stands_still_stalls_once_the_window_is_full():
    judge = Judge(circle(stall_time=1.0), 100)  # 10 periods; needs 0.1 * 0.15 * 1 m
    verdicts = moving(judge, 11, 0.0, 0.0)
    assert verdicts[:10] == [None] * 10  # the window spans 10 periods: 11 instants
    v = verdicts[10]
    assert v.status is RunStatus.STALLED and v.stops
    assert v.reason == ("stalled: the PoI advanced 0.00 m along the path in the 1 s to "
                        "t = 1.1 s (less than 0.01 m)")


def test_progress_of_exactly_the_stall_fraction_is_no_stall():
    # 0.1 of |V_e| over 10 periods: 0.0015 m per period, in the direction of V_e (s falls).
    judge = Judge(circle(stall_time=1.0), 100)
    assert moving(judge, 30, 0.0, -0.0015) == [None] * 30
    judge = Judge(circle(stall_time=1.0), 100)
    assert moving(judge, 11, 0.0, -0.00149)[-1].status is RunStatus.STALLED


def test_moving_against_v_e_is_no_progress():
    judge = Judge(circle(stall_time=1.0), 100)
    assert moving(judge, 11, 0.0, +0.015)[-1].status is RunStatus.STALLED
    assert judge.progress[10] == pytest.approx(-0.165)


def test_progress_wraps_across_the_start_of_a_closed_path():
    sc = circle(stall_time=1.0)
    length = sc.path_geometry.length
    judge = Judge(sc, 100)
    s = [(-0.015 * (i + 1)) % length for i in range(30)]  # s jumps from 0 to ~12.5 m
    assert [judge.check(state(), v, 0.0, STILL, ()) for v in s] == [None] * 30
    assert judge.progress[29] == pytest.approx(0.45)
    assert np.diff(judge.progress[:30]) == pytest.approx(np.full(29, 0.015))


def test_a_stall_not_in_stop_on_is_the_status_of_a_run_that_goes_on():
    judge = Judge(circle(stall_time=1.0, stop_on=["collision"]), 100)
    assert moving(judge, 12, 0.0, 0.0) == [None] * 12
    status, reason = judge.final("ran the full 1.2 s")
    assert status is RunStatus.STALLED
    assert reason.startswith("stalled: the PoI advanced 0.00 m along the path in the 1 s to "
                             "t = 1.1 s") and reason.endswith("and ran the full 1.2 s")


def test_a_stall_after_a_collision_on_record_is_not_checked_unless_it_stops():
    judge = Judge(circle(stall_time=1.0, stop_on=[]), 100)
    assert judge.check(state(0.1), 0.0, 0.0, STILL, TOUCH) is None
    assert moving(judge, 20, 0.0, 0.0, 0.1) == [None] * 20
    assert judge.first.status is RunStatus.COLLISION
    judge = Judge(circle(stall_time=1.0, stop_on=["stalled"]), 100)
    assert judge.check(state(0.1), 0.0, 0.0, STILL, TOUCH) is None
    v = moving(judge, 10, 0.0, 0.0, 0.1)
    assert v[:9] == [None] * 9
    assert v[9].status is RunStatus.STALLED and "earlier, collision" in v[9].reason


# --- the end of an open path, and the goal --------------------------------------------


def test_a_closed_path_never_ends_and_its_run_completes_at_its_duration():
    judge = Judge(circle(), 10)
    assert judge.check(state(), 0.0, 0.0, STILL, ()) is None
    assert judge.final("ran the full 1 s") == (RunStatus.COMPLETED, "ran the full 1 s")


@pytest.mark.parametrize("speed, end, element", [(-0.15, 0.0, "PoI"),
                                                 (0.15, 4.0, "tractor's axle")])
def test_an_open_path_completes_where_its_element_reaches_the_end(speed, end, element):
    sc = line(speed)
    back = -math.copysign(1e-3, speed)
    judge = Judge(sc, 10)
    assert judge.check(state(), end + back, 0.0, STILL, ()) is None  # 1 mm short
    v = judge.check(state(7.0), end + back * 1e-4, 0.0, STILL, ())  # 0.1 um short: there
    assert v.status is RunStatus.COMPLETED and v.stops
    assert v.reason == f"the {element} reached the end of the path at t = 7.0 s"
    # The first instant never arrives: an element that starts at the end did not drive there.
    assert Judge(sc, 10).check(state(), end, 0.0, STILL, ()) is None
    # The far end is not the end it travels to.
    judge = Judge(sc, 10)
    assert judge.check(state(), 2.0, 0.0, STILL, ()) is None
    assert judge.check(state(), 4.0 - end, 0.0, STILL, ()) is None


def test_an_instant_at_the_end_after_one_at_the_end_does_not_arrive_again():
    # stop_on = []: a collision at the end goes on, and the next instant there is no arrival
    judge = Judge(line(stop_on=[]), 10)
    assert judge.check(state(), 0.5, 0.0, STILL, ()) is None
    assert judge.check(state(), 0.0, 0.0, STILL, TOUCH) is None  # arrived, but collided
    assert judge.check(state(), 0.0, 0.0, STILL, ()) is None


def test_an_open_path_that_completes_after_a_collision_ends_collided():
    judge = Judge(line(stop_on=[]), 10)
    assert judge.check(state(1.0), 3.0, 0.0, STILL, TOUCH) is None
    v = judge.check(state(2.0), 0.0, 0.0, STILL, ())
    assert v.status is RunStatus.COLLISION and v.stops
    assert v.reason.startswith("the PoI reached the end of the path at t = 2.0 s; earlier, "
                               "collision: trailer 2")


def test_an_open_path_that_is_not_finished_at_the_end_of_the_run_completes_without_a_goal():
    assert Judge(line(), 10).final("ran 1 s")[0] is RunStatus.COMPLETED


def goal_line(psi=(0.0, 0.0, 0.0), dx=0.0, dheading=0.0, **settings):
    """A line with its goal at the PoI of a chain at the origin, moved by dx and dheading."""
    sc = line()
    px, py = chain.poi_of(0.0, 0.0, np.array(psi), sc.controller.geometry)
    return line(goal=[px + dx, py], goal_heading_deg=math.degrees(psi[-1] + dheading),
                **settings)


def test_goal_error_is_the_distance_of_the_poi_and_the_wrapped_heading_of_the_last_trailer():
    psi = (0.3, 0.2, 0.1)
    sc = goal_line(psi, dx=0.3, dheading=0.05)
    pos, heading = goal_error(state(psi=psi), sc.controller.geometry, sc.run)
    assert pos == pytest.approx(0.3) and heading == pytest.approx(-0.05)
    sc = goal_line(psi, dheading=-0.05)
    around = state(psi=(0.3, 0.2, 0.1 + 2 * math.pi))
    assert goal_error(around, sc.controller.geometry, sc.run)[1] == pytest.approx(0.05)


@pytest.mark.parametrize("dx, dheading, reached", [
    (0.0, 0.0, True), (0.149, 0.0, True), (0.0, 0.099, True), (0.0, -0.099, True),
    (0.151, 0.0, False), (0.0, 0.101, False), (0.0, -0.101, False)])
def test_the_end_of_a_path_with_a_goal_reaches_or_misses_it_by_both_tolerances(
        dx, dheading, reached):
    sc = goal_line(dx=dx, dheading=dheading)
    v = arrive(Judge(sc, 10), state(9.0))
    assert v.stops
    assert v.status is (RunStatus.COMPLETED if reached else RunStatus.MISSED_GOAL)
    what = "reached its goal" if reached else "missed its goal"
    assert v.reason == (f"the PoI {what} at t = 9.0 s: {abs(dx):.3f} m and "
                        f"{abs(dheading):.3f} rad off (tolerances 0.15 m, 0.1 rad)")


def test_the_goal_tolerances_are_inclusive():
    sc = goal_line(dx=0.2, dheading=0.2)
    pos, heading = goal_error(state(), sc.controller.geometry, sc.run)
    at = line(goal=list(sc.run.goal), goal_heading_deg=math.degrees(sc.run.goal_heading),
              goal_tolerance=pos, goal_heading_tolerance=abs(heading))
    assert arrive(Judge(at, 10), state()).status is RunStatus.COMPLETED
    just_out = line(goal=list(sc.run.goal), goal_heading_deg=math.degrees(sc.run.goal_heading),
                    goal_tolerance=pos * (1 - 1e-9), goal_heading_tolerance=abs(heading))
    assert arrive(Judge(just_out, 10), state()).status is RunStatus.MISSED_GOAL


def test_a_run_that_ends_before_the_end_of_its_goal_path_missed_the_goal():
    status, reason = Judge(goal_line(), 10).final("ran the full 1 s")
    assert status is RunStatus.MISSED_GOAL
    assert reason == "ran the full 1 s before the PoI reached the end of its path and its goal"


def test_a_goal_reached_after_a_collision_ends_collided():
    judge = Judge(goal_line(stop_on=[]), 10)
    assert judge.check(state(1.0), 3.0, 0.0, STILL, TOUCH) is None
    v = judge.check(state(2.0), 0.0, 0.0, STILL, ())
    assert v.status is RunStatus.COLLISION and "reached its goal" in v.reason


def test_a_goal_missed_after_a_collision_ends_missed():
    judge = Judge(goal_line(dx=1.0, stop_on=[]), 10)
    assert judge.check(state(1.0), 3.0, 0.0, STILL, TOUCH) is None
    v = judge.check(state(2.0), 0.0, 0.0, STILL, ())
    assert v.status is RunStatus.MISSED_GOAL and "earlier, collision" in v.reason


# --- the batched judge gives the same verdicts ---------------------------------------------


def both(sc, instants, rows=1):
    """Feed instants (psi, s, path_error, contact) to Judge and BatchJudge; their statuses."""
    judge, batch = Judge(sc, len(instants)), BatchJudge(sc, len(instants), rows)
    r = np.arange(rows)
    batch.reset_rows(r, np.full(rows, sc.initial.path_s))
    single, batched = None, None
    for i, (psi, s, err, contact) in enumerate(instants):
        v = judge.check(state(0.1 * (i + 1), psi), s, err, STILL, TOUCH if contact else ())
        poi = chain.poi_of(0.0, 0.0, np.array(psi, float), sc.controller.geometry)
        code, status = batch.check(r, np.tile(psi, (rows, 1)), np.tile(poi, (rows, 1)),
                                   np.full(rows, s), np.full(rows, err), np.zeros((rows, 6)),
                                   np.full(rows, contact))
        assert (code == code[0]).all() and (status == status[0]).all()
        first = judge.first.status if judge.first is not None else None
        assert [CODES[c] if c != NONE else None for c in batch.first] == [first] * rows
        if v is not None:
            single = v.status
        if code[0] != NONE:
            assert status[0] != NONE
            batched = CODES[status[0]]
        if v is not None or code[0] != NONE:
            break
    else:
        single, batched = judge.final("ran")[0], CODES[batch.final(r)[0]]
    # The batch keeps the last window + 1 checks' progress, a ring: the judge's same values.
    ring = batch.progress.shape[1]
    assert ring == judge.window + 1
    kept = np.arange(max(0, judge.k - ring), judge.k)
    np.testing.assert_allclose(batch.progress[0, kept % ring], judge.progress[kept])
    assert batch.last_progress(r) == pytest.approx([judge.last_progress()] * rows)
    assert batch.window == judge.window
    return single, batched


STRAIGHT = (0.0, 0.0, 0.0)


def bcheck(batch, rows, psi, path_s, path_error, contact):
    """BatchJudge.check of rows with finite (zero) commands, PoIs at the origin (no goal)."""
    return batch.check(rows, psi, np.zeros((len(rows), 2)), path_s, path_error,
                       np.zeros((len(rows), 6)), contact)


@pytest.mark.parametrize("case, instants, settings, expected", [
    ("moves", [(STRAIGHT, -0.015 * (i + 1), 0.0, False) for i in range(30)], {},
     RunStatus.COMPLETED),
    ("jackknife", [(STRAIGHT, -0.015, 0.0, False), ((0.0, -1.7, -1.7), -0.03, 0.0, False)],
     {}, RunStatus.JACKKNIFE),
    ("diverged", [(STRAIGHT, -0.015, 0.0, False), (STRAIGHT, -0.03, 5.01, False)], {},
     RunStatus.DIVERGED),
    ("at the divergence limit", [(STRAIGHT, -0.015 * (i + 1), 5.0, False) for i in range(3)],
     {}, RunStatus.COMPLETED),
    ("collision", [(STRAIGHT, -0.015, 0.0, True)], {}, RunStatus.COLLISION),
    ("collision goes on", [(STRAIGHT, -0.015 * (i + 1), 0.0, i == 2) for i in range(30)],
     {"stop_on": ["stalled"]}, RunStatus.COLLISION),
    ("stall", [(STRAIGHT, 0.0, 0.0, False)] * 30, {"stall_time": 1.0}, RunStatus.STALLED),
    ("stall goes on", [(STRAIGHT, 0.0, 0.0, False)] * 30,
     {"stall_time": 1.0, "stop_on": ["collision"]}, RunStatus.STALLED),
    ("stall then collision", [(STRAIGHT, 0.0, 0.0, i == 20) for i in range(30)],
     {"stall_time": 1.0, "stop_on": ["collision"]}, RunStatus.COLLISION),
    ("collision then stall", [(STRAIGHT, 0.0, 0.0, i == 0) for i in range(30)],
     {"stall_time": 1.0, "stop_on": ["stalled"]}, RunStatus.STALLED),
    ("collision then jackknife", [(STRAIGHT, 0.0, 0.0, True), ((0.0, -1.7, -1.7), 0, 0, False)],
     {"stop_on": []}, RunStatus.JACKKNIFE),
    ("a one-period window", [(STRAIGHT, 0.0, 0.0, False)] * 3, {"stall_time": 0.04},
     RunStatus.STALLED),
    ("just enough progress", [(STRAIGHT, -0.0015 * (i + 1), 0.0, False) for i in range(30)],
     {"stall_time": 1.0}, RunStatus.COMPLETED),
    ("wraps", [(STRAIGHT, (-0.015 * (i + 1)) % (4 * math.pi), 0.0, False) for i in range(30)],
     {"stall_time": 1.0}, RunStatus.COMPLETED),
    ("backwards", [(STRAIGHT, 0.015 * (i + 1), 0.0, False) for i in range(30)],
     {"stall_time": 1.0}, RunStatus.STALLED),
], ids=lambda v: v if isinstance(v, str) else "")
def test_the_batched_judge_agrees_with_the_judge_on_a_closed_path(case, instants, settings,
                                                                   expected):
    assert both(circle(**settings), instants, rows=3) == (expected, expected)


@pytest.mark.parametrize("speed", [-0.15, 0.15])
def test_the_batched_judge_completes_an_open_path_at_its_end_as_the_judge_does(speed):
    sc = line(speed)
    step = math.copysign(0.5, speed)
    s0 = sc.initial.path_s
    instants = [(STRAIGHT, s0 + step * (i + 1), 0.0, False) for i in range(8)]
    assert both(sc, instants) == (RunStatus.COMPLETED, RunStatus.COMPLETED)
    assert both(line(speed, stop_on=[]), [(*instants[0][:3], True), *instants[1:]]) == \
        (RunStatus.COLLISION, RunStatus.COLLISION)


def test_the_batched_judge_checks_only_the_rows_asked_and_resets_them():
    sc = circle(stall_time=1.0)
    batch = BatchJudge(sc, 40, 2)
    batch.reset_rows(np.arange(2), np.zeros(2))
    psi = np.zeros((1, 3))
    for i in range(10):
        code, _ = bcheck(batch, np.array([0]), psi, np.array([-0.015 * (i + 1)]), np.zeros(1),
                              np.zeros(1, bool))
        assert code[0] == NONE
    assert batch.k.tolist() == [10, 0]
    assert batch.last_progress(np.arange(2)) == pytest.approx([0.15, 0.0])
    code, status = bcheck(batch, np.array([1]), psi, np.zeros(1), np.zeros(1), np.ones(1, bool))
    assert CODES[code[0]] is RunStatus.COLLISION
    batch.reset_rows(np.array([0]), np.array([1.0]))
    assert batch.k.tolist() == [0, 1] and batch.last_progress(np.array([0]))[0] == 0.0
    assert batch.s_last[0] == 1.0 and batch.first[0] == NONE


def jump(n, at, by):
    """n instants standing at s = 0, but for one step of `by` (in the direction of V_e) at `at`."""
    return [(STRAIGHT, -by if i >= at else 0.0, 0.0, False) for i in range(n)]


EXACT = {"stall_time": 2.0, "stall_fraction": 0.5}  # with V_e = -0.125 m/s: need 0.125 m


def exact_circle(**settings):
    sc = circle(**EXACT, **settings)
    return scn.with_settings(sc, {"control.path_speed": -0.125}, "test")


def test_the_stall_distance_is_the_fraction_of_v_e_over_the_stall_time():
    # 20 periods; need 0.5 * 0.125 m/s * 2 s = 0.125 m, exactly.
    judge = Judge(exact_circle(), 100)
    assert judge.window == 20
    verdicts = [judge.check(state(), s, 0.0, STILL, ()) for _p, s, _e, _c in jump(22, 1, 0.125)]
    assert verdicts[:21] == [None] * 21  # 0.125 m in the window that holds the step
    assert verdicts[21].status is RunStatus.STALLED and "less than 0.12 m" in verdicts[21].reason
    # Half the distance is a stall as soon as the window is full.
    judge = Judge(exact_circle(), 100)
    verdicts = [judge.check(state(), s, 0.0, STILL, ()) for _p, s, _e, _c in jump(22, 1, 0.0625)]
    assert verdicts[:20] == [None] * 20 and verdicts[20].status is RunStatus.STALLED


@pytest.mark.parametrize("by, stalls_at", [(0.125, 21), (0.0625, 20)])
def test_the_batched_judge_has_the_same_stall_distance(by, stalls_at):
    sc = exact_circle()
    assert both(sc, jump(30, 1, by), rows=2) == (RunStatus.STALLED, RunStatus.STALLED)
    batch = BatchJudge(sc, 30, 1)
    batch.reset_rows(np.arange(1), np.zeros(1))
    codes = [bcheck(batch, np.arange(1), np.zeros((1, 3)), np.array([s]), np.zeros(1),
                         np.zeros(1, bool))[0][0] for _p, s, _e, _c in jump(stalls_at + 1, 1, by)]
    assert codes[:stalls_at] == [NONE] * stalls_at and CODES[codes[-1]] is RunStatus.STALLED


def test_the_goal_distance_counts_both_coordinates():
    sc = line()
    px, py = chain.poi_of(0.0, 0.0, np.zeros(3), sc.controller.geometry)
    sc = line(goal=[px, py + 0.2], goal_heading_deg=0.0)
    pos, _ = goal_error(state(), sc.controller.geometry, sc.run)
    assert pos == pytest.approx(0.2)
    assert arrive(Judge(sc, 10), state()).status is RunStatus.MISSED_GOAL


def test_the_end_of_a_path_is_within_the_end_tolerance_inclusive():
    from marv_mujoco.controllers.paths import END_TOLERANCE

    sc = line()  # reversing: the end is s = 0
    v = arrive(Judge(sc, 10), state(), before=0.1)
    assert v is not None and v.status is RunStatus.COMPLETED
    judge = Judge(sc, 10)
    assert judge.check(state(), 0.1, 0.0, STILL, ()) is None
    assert judge.check(state(), END_TOLERANCE, 0.0, STILL, ()).status is RunStatus.COMPLETED
    judge = Judge(sc, 10)
    assert judge.check(state(), 0.1, 0.0, STILL, ()) is None
    assert judge.check(state(), 2 * END_TOLERANCE, 0.0, STILL, ()) is None
    batch = BatchJudge(sc, 10, 2)
    batch.reset_rows(np.arange(2), np.full(2, 4.0))
    rows = np.arange(2)
    code, _ = bcheck(batch, rows, np.zeros((2, 3)), np.full(2, 0.1), np.zeros(2),
                     np.zeros(2, bool))
    assert code.tolist() == [NONE, NONE]
    code, status = bcheck(batch, rows, np.zeros((2, 3)),
                          np.array([END_TOLERANCE, 2 * END_TOLERANCE]), np.zeros(2),
                          np.zeros(2, bool))
    assert code.tolist() == [CODES.index(RunStatus.COMPLETED), NONE]
    assert status.tolist() == code.tolist()


@pytest.mark.parametrize("speed", [-0.15, 0.15])
def test_neither_judge_completes_a_run_at_its_first_instant_at_the_end(speed):
    # An element that starts at the end did not drive there (maneuver.end_arrivals).
    sc = line(speed)
    end = 0.0 if speed < 0 else 4.0
    assert Judge(sc, 10).check(state(), end, 0.0, STILL, ()) is None
    batch = BatchJudge(sc, 10, 2)
    batch.reset_rows(np.arange(2), np.full(2, end))
    code, _ = bcheck(batch, np.arange(2), np.zeros((2, 3)), np.full(2, end), np.zeros(2),
                     np.zeros(2, bool))
    assert code.tolist() == [NONE, NONE]
    # nor does a row reset at the end, after an earlier episode was short of it
    code, _ = bcheck(batch, np.arange(1), np.zeros((1, 3)), np.full(1, end - math.copysign(0.5, speed)),
                     np.zeros(1), np.zeros(1, bool))
    assert code.tolist() == [NONE]
    batch.reset_rows(np.arange(1), np.full(1, end))
    code, _ = bcheck(batch, np.arange(1), np.zeros((1, 3)), np.full(1, end), np.zeros(1),
                     np.zeros(1, bool))
    assert code.tolist() == [NONE]


def test_the_element_that_ends_a_manoeuvre_is_its_last_legs():
    # parking: V_e > 0 (its first leg drives forward) but the last leg reverses.
    sc = scn.with_settings(scn.load("parking"), {"run.backend": "kinematic"}, "test")
    sc = dataclasses.replace(sc, run=dataclasses.replace(sc.run, goal=(), goal_heading=None))
    assert sc.controller.path_speed > 0
    path = sc.path_geometry
    last = path.legs[-1].start
    assert 0.0 < last < path.length
    v = arrive(Judge(sc, 10), state(3.0), path.length, -0.5 * (path.length - last))
    assert v.status is RunStatus.COMPLETED
    assert v.reason == "the PoI reached the end of the path at t = 3.0 s"
    # Coming from an earlier leg is a projection onto the end, not an arrival.
    judge = Judge(sc, 10)
    assert judge.check(state(), 0.5 * last, 0.0, STILL, ()) is None
    assert judge.check(state(), path.length, 0.0, STILL, ()) is None


def test_the_batched_judge_judges_each_row_on_its_own():
    sc = circle(jackknife_limit_deg=90.0, stop_on=[])
    batch = BatchJudge(sc, 10, 3)  # fresh, without reset_rows: every row at s = 0
    psi = np.array([[0.0, -1.6, -1.6], [0.0, -math.pi / 2, -math.pi / 2], [0.0, 0.3, 0.3]])
    code, status = bcheck(batch, np.arange(3), psi, np.full(3, -0.015), np.zeros(3),
                               np.array([False, False, True]))
    assert [CODES[c] if c != NONE else None for c in code] == [RunStatus.JACKKNIFE, None, None]
    assert status.tolist() == code.tolist()
    assert [CODES[c] if c != NONE else None for c in batch.first] == \
        [None, None, RunStatus.COLLISION]
    assert [CODES[c] for c in batch.final(np.arange(1, 3))] == \
        [RunStatus.COMPLETED, RunStatus.COLLISION]


# --- the goal, row by row, in both judges ----------------------------------------------------

PSI0 = (0.3, 0.5, 0.1)  # distinct headings: the last trailer's is the one judged
GOAL_XY = (1.0, 0.4)    # the goal off both axes: each coordinate counts
# (psi, PoI offset from the goal in x and y): each row's PoI and last trailer's heading.
GOAL_ROWS = [
    (PSI0, 0.0, 0.0),
    (PSI0, 0.149, 0.0),
    (PSI0, 0.0, 0.151),
    (PSI0[:2] + (PSI0[2] + 2 * math.pi,), 0.0, 0.0),  # a turn more: the same heading
    (PSI0[:2] + (PSI0[2] + 0.6,), 0.0, 0.0),
    (PSI0[:2] + (PSI0[2] - 0.099,), 0.0, 0.0),
    (PSI0[:2] + (PSI0[2] + 0.101,), 0.0, 0.0),
]


def goal_scenario(heading: bool):
    settings = {"goal": list(GOAL_XY)}
    if heading:
        settings["goal_heading_deg"] = math.degrees(PSI0[2])
    return line(**settings)


def goal_states(sc, t=9.0):
    """Each row's state: the chain placed so that its PoI lies at the goal plus the offset."""
    out = []
    for psi, dx, dy in GOAL_ROWS:
        px, py = chain.poi_of(0.0, 0.0, np.array(psi), sc.controller.geometry)
        out.append(state(t, psi, GOAL_XY[0] + dx - px, GOAL_XY[1] + dy - py))
    return out


@pytest.mark.parametrize("heading, expected", [
    (True, ["reached", "reached", "missed", "reached", "missed", "reached", "missed"]),
    (False, ["reached", "reached", "missed", "reached", "reached", "reached", "reached"]),
], ids=["with goal_heading", "position only"])
def test_both_judges_reach_or_miss_the_goal_row_by_row(heading, expected):
    sc = goal_scenario(heading)
    states = goal_states(sc)
    verdicts = [arrive(Judge(sc, 10), st) for st in states]
    want = [RunStatus.COMPLETED if e == "reached" else RunStatus.MISSED_GOAL for e in expected]
    assert [v.status for v in verdicts] == want
    assert all(v.stops for v in verdicts)
    if not heading:
        assert verdicts[1].reason == ("the PoI reached its goal at t = 9.0 s: 0.149 m off "
                                      "(tolerance 0.15 m; no run.goal_heading)")
    n = len(states)
    rows = np.arange(n)
    batch = BatchJudge(sc, 10, n)
    batch.reset_rows(rows, np.full(n, 4.0))
    psi = np.array([st.marv.psi for st in states])
    poi = np.array([chain.poi_of(st.marv.x0, st.marv.y0, st.marv.psi, sc.controller.geometry)
                    for st in states])
    code, _ = batch.check(rows, psi, poi, np.full(n, 0.1), np.zeros(n), np.zeros((n, 6)),
                          np.zeros(n, bool))
    assert (code == NONE).all()
    code, status = batch.check(rows, psi, poi, np.zeros(n), np.zeros(n), np.zeros((n, 6)),
                               np.zeros(n, bool))
    assert [CODES[c] for c in code] == want
    assert status.tolist() == code.tolist()


def test_goal_error_without_a_goal_heading_is_the_distance_alone():
    sc = goal_scenario(False)
    pos, heading = goal_error(goal_states(sc)[2], sc.controller.geometry, sc.run)
    assert pos == pytest.approx(0.151) and heading is None


def test_a_run_with_a_goal_that_ends_short_of_the_path_end_missed_it_in_both_judges():
    sc = goal_scenario(True)
    batch = BatchJudge(sc, 10, 2)
    batch.reset_rows(np.arange(2), np.full(2, 4.0))
    assert Judge(sc, 10).final("ran")[0] is RunStatus.MISSED_GOAL
    assert [CODES[c] for c in batch.final(np.arange(2))] == [RunStatus.MISSED_GOAL] * 2
    assert [CODES[c] for c in BatchJudge(line(), 10, 1).final(np.arange(1))] == \
        [RunStatus.COMPLETED]


@pytest.mark.parametrize("column", [0, 1, 2, 5])
def test_the_batched_judge_diverges_only_the_row_with_a_non_finite_command(column):
    batch = BatchJudge(circle(), 10, 3)
    commands = np.zeros((3, 6))
    commands[1, column] = math.nan if column % 2 else math.inf
    code, status = batch.check(np.arange(3), np.zeros((3, 3)), np.zeros((3, 2)),
                               np.full(3, -0.015), np.zeros(3), commands, np.zeros(3, bool))
    assert [CODES[c] if c != NONE else None for c in code] == [None, RunStatus.DIVERGED, None]
    assert status.tolist() == code.tolist()


def test_the_progress_before_any_instant_is_zero_and_then_the_sum_of_the_steps():
    judge = Judge(circle(), 10)
    assert judge.last_progress() == 0.0
    judge.check(state(), -0.015, 0.0, STILL, ())
    assert judge.last_progress() == pytest.approx(0.015)
    batch = BatchJudge(circle(), 10, 2)
    assert batch.last_progress(np.arange(2)).tolist() == [0.0, 0.0]


# --- the goal's element: the PoI (default) or the tractor ----------------------------------

BENT = (0.3, 0.2, 0.1)  # psi: the tractor faces 0.3 rad, the last trailer 0.1 rad
BENT_POI = (-1.6586776097, -0.3000689080)  # its PoI, m, the tractor's axle at the origin
BENT_SPAN = 1.6856016025  # m, from that PoI to the tractor's axle


def element_goal(element, at):
    """A line whose goal is the bent chain's PoI pose (at="poi") or tractor pose, of `element`."""
    goal, heading = (BENT_POI, BENT[2]) if at == "poi" else ((0.0, 0.0), BENT[0])
    return line(goal=list(goal), goal_heading_deg=math.degrees(heading), goal_element=element)


@pytest.mark.parametrize("element, at, pos, heading", [
    ("poi", "poi", 0.0, 0.0), ("tractor", "poi", BENT_SPAN, 0.2),
    ("tractor", "tractor", 0.0, 0.0), ("poi", "tractor", BENT_SPAN, -0.2)])
def test_goal_error_is_of_the_goal_element(element, at, pos, heading):
    # The PoI at the goal and the tractor not, or the other way round: the element decides.
    sc = element_goal(element, at)
    assert sc.run.goal_element == element
    got = goal_error(state(psi=BENT), sc.controller.geometry, sc.run)
    assert got == pytest.approx((pos, heading), abs=1e-9)


@pytest.mark.parametrize("element, at, reason", [
    ("tractor", "tractor", "the tractor reached its goal at t = 9.0 s: 0.000 m and 0.000 rad "
     "off"),
    ("tractor", "poi", "the tractor missed its goal at t = 9.0 s: 1.686 m and 0.200 rad off"),
    ("poi", "tractor", "the PoI missed its goal at t = 9.0 s: 1.686 m and 0.200 rad off"),
    ("poi", "poi", "the PoI reached its goal at t = 9.0 s: 0.000 m and 0.000 rad off")])
def test_both_judges_judge_the_goal_element_and_the_verdict_names_it(element, at, reason):
    sc = element_goal(element, at)
    st = state(9.0, BENT)
    v = arrive(Judge(sc, 10), st)
    reached = at == element
    assert v.status is (RunStatus.COMPLETED if reached else RunStatus.MISSED_GOAL)
    assert v.reason.startswith(reason), v.reason
    batch = BatchJudge(sc, 10, 1)
    rows = np.arange(1)
    batch.reset_rows(rows, np.full(1, 4.0))
    psi, poi = np.array([BENT]), np.array([BENT_POI])
    for s in (0.1, 0.0):  # short of the end, then at it
        code, _ = batch.check(rows, psi, poi, np.full(1, s), np.zeros(1), np.zeros((1, 6)),
                              np.zeros(1, bool), tractor=np.zeros((1, 2)))
    assert CODES[code[0]] is v.status


def test_the_batched_judge_needs_the_tractor_for_a_tractor_goal():
    batch = BatchJudge(element_goal("tractor", "tractor"), 10, 1)
    batch.reset_rows(np.arange(1), np.full(1, 4.0))
    with pytest.raises(ValueError, match="run.goal_element = 'tractor'"):  # at once
        batch.check(np.arange(1), np.array([BENT]), np.array([BENT_POI]), np.full(1, 0.1),
                    np.zeros(1), np.zeros((1, 6)), np.zeros(1, bool))


def test_a_hand_laid_line_with_a_tractor_goal_is_run_to_it():
    # Reversing the 4 m line ends with the PoI at (0, 0) and the tractor 1.69 m ahead.
    from marv_mujoco.metrics import run_summary
    from marv_mujoco.runner import simulate
    for element, completed in (("tractor", True), ("poi", False)):
        sc = line(goal=[1.69, 0.0], goal_heading_deg=0.0, goal_element=element,
                  backend="kinematic", duration=30.0)
        r = simulate(sc)
        s = run_summary(r, sc)
        assert (r.status is RunStatus.COMPLETED) is completed, r.reason
        assert s["goal_reached"] is completed
        assert (s["goal_position_error_m"] < 0.05) is completed
