"""Tipping and the UAV's ground clearance: what the judge ends a run with, and when.

The backends' own 3D poses are other tests' business; here a stub backend (the
kinematic one, its ``pose3d`` replaced) or hand-made instants say what the
chain's roll, pitch and wheels do, so each judgement is seen on its own.
"""

import dataclasses
import json
import math
import re
import subprocess
import sys
import tomllib

import numpy as np
import pytest
import tomli_w

from marv_mujoco import scenario as scn
from marv_mujoco.backends.base import flat_pose3d
from marv_mujoco.controllers.state import Commands, MarvState, SystemState, UavState
from marv_mujoco.envs.batch_judge import CODES, NONE, BatchJudge
from marv_mujoco.judge import Judge
from marv_mujoco.models import robots
from marv_mujoco.outputs import write_run
from marv_mujoco.runner import Plant, make_backend, simulate
from marv_mujoco.status import ExitCode, RunStatus, exit_code
from marv_mujoco.terrain import TerrainSpec

STILL = Commands(np.zeros(2), np.zeros(4))
HALF = robots.bebop().hull_half_height


def kinematic(duration=4.0, **settings):
    """The paper's circle on the kinematic backend, `duration` s (T_s = 0.1 s)."""
    return scn.with_settings(scn.load("paper-circle"), {
        "run.backend": "kinematic", "run.duration": duration, **settings}, "test")


class Stub:
    """The kinematic backend, but its pose3d is `pose(t)` (the flat floor's where None)."""

    name = "stub"

    def __init__(self, sc, pose=lambda t: None):
        self.inner, self.pose, self.n = make_backend(sc), pose, sc.controller.geometry.n_trailers
        self.calls = 0

    def __getattr__(self, key):
        return getattr(self.inner, key)

    def pose3d(self):
        self.calls += 1
        p = self.pose(self.inner.t)
        return flat_pose3d(self.n + 1) if p is None else p


def rolled(element, angle, after):
    """A pose(t): `element` rolled by `angle` rad from t = `after` s on."""
    def pose(t):
        if t < after - 1e-9:
            return None
        p = flat_pose3d(3)
        p.roll[element] = angle
        return p
    return pose


def test_a_body_rolled_past_the_tip_angle_ends_the_run_tipped_there_naming_it(tmp_path):
    sc = kinematic()
    res = simulate(sc, backend=Stub(sc, rolled(2, math.radians(40.0), 2.0)))
    assert res.status is RunStatus.TIPPED and exit_code(res.status) is ExitCode.RUN_FAILED
    assert res.reason == "tipped: trailer 2 rolled 40.0 deg (left side up) at t = 2.0 s " \
                         "(run.tip_angle 30 deg)"
    assert res.log.last_time() == pytest.approx(2.0)  # it stopped at that instant
    write_run(res, sc, tmp_path, plots=False)  # a tipped run writes its files
    assert {"trajectory.npz", "summary.json", "scenario.toml"} <= \
        {p.name for p in tmp_path.iterdir()}


@pytest.mark.parametrize("angle_deg, tips", [(29.9, False), (30.1, True)])
def test_the_tip_angle_is_the_boundary_in_roll_and_in_pitch(angle_deg, tips):
    for quantity in ("roll", "pitch"):
        judge = Judge(kinematic(), 40)
        p = flat_pose3d(3)
        getattr(p, quantity)[0] = -math.radians(angle_deg)
        v = judge.check(instant(1.0), 0.0, 0.0, STILL, (), p)
        assert (v is not None) == tips
        if tips:
            word = "rolled 30.1 deg (right side up)" if quantity == "roll" else \
                "pitched 30.1 deg (nose up)"
            assert v.status is RunStatus.TIPPED and v.stops
            assert v.reason.startswith(f"tipped: tractor {word} at t = 1.0 s")


def instant(t, uav=(0.0, 0.0, 1.3)):
    """The chain straight at the origin; the UAV still at `uav`, m."""
    z = np.zeros(3)
    return SystemState(t, MarvState(0.0, 0.0, z, 0.0, 0.0, z), UavState(np.array(uav), z, 0.0,
                                                                        0.0))


def wheel_off(periods, start=1.0, element=1, side=1, terrain=True):
    """The verdicts of instants T_s apart from t = 0; one wheel off for `periods` + 1 of them.

    The wheel is seen off from t = `start` to `start` + `periods` T_s, down after; on a
    1 deg slope (a terrain scene), or on the flat floor.
    """
    judge = Judge(kinematic(**({"terrain.slope_deg": 1.0} if terrain else {})), 40)
    verdicts = []
    for k in range(40):
        t = 0.1 * k
        p = flat_pose3d(3)
        p.wheel_contact[element, side] = not (start - 1e-9 <= t <= start + 0.1 * periods + 1e-9)
        verdicts.append((t, judge.check(instant(t), 0.0, 0.0, STILL, (), p)))
    return [(t, v) for t, v in verdicts if v is not None]


def test_a_wheel_off_the_ground_one_period_longer_than_allowed_tips_and_no_shorter():
    # wheel_off_time 0.5 s, T_s 0.1 s: seen off for 0.5 s (6 instants) is allowed,
    # 0.6 s tips at the instant the 0.6 s is reached.
    assert wheel_off(5) == []
    (t, v), = wheel_off(6)
    assert t == pytest.approx(1.6) and v.status is RunStatus.TIPPED and v.stops
    assert v.reason == "tipped: trailer 1's right wheel was off the ground for 0.60 s at " \
                       "t = 1.6 s (run.wheel_off_time 0.5 s)"


def test_on_the_flat_floor_a_lifted_wheel_is_not_tipping():
    """The flat scene's hitches have no roll hinge: a wheel lifts where a patch's edge rolls
    the tractor. There only the angles are judged."""
    assert wheel_off(20, terrain=False) == []


def test_a_wheel_that_lands_starts_its_time_off_afresh():
    judge = Judge(kinematic(**{"terrain.slope_deg": 1.0}), 40)
    for k in range(20):  # off 0.4 s, down one instant, off 0.4 s, ...
        p = flat_pose3d(3)
        p.wheel_contact[0, 0] = k % 5 == 4
        assert judge.check(instant(0.1 * k), 0.0, 0.0, STILL, (), p) is None


def bumped(height=0.4):
    """A kinematic line along +x with the UAV 0.3 m up and 1.47 m to one side, and a bump.

    The bump (radius 0.3 m) stands 1.5 m ahead of the start, under the UAV's track
    and away from the chain's.
    """
    sc = scn.with_settings(scn.load("paper-circle"), {
        "run.backend": "kinematic", "run.duration": 30.0,
        "path.kind": "polyline", "path.waypoints": [[-6.0, 0.0], [6.0, 0.0]],
        "control.path_speed": -0.15, "initial.path_s": 12.0,
        "shape.beta": 0.2, "shape.alpha_offset_deg": 90.0}, "test")
    x0, y0, z0 = make_backend(sc).observe().uav.pos
    bump = (x0 - 1.5, y0, 0.3, height)
    return dataclasses.replace(sc, obstacles=(), terrain=TerrainSpec(bumps=(bump,))), \
        (x0, y0, z0)


def test_a_uav_flown_low_over_a_bump_collides_with_the_ground():
    sc, (x0, y0, z0) = bumped()
    assert z0 == pytest.approx(1.5 * math.sin(0.2)) and abs(y0) > 1.0  # beside the chain
    res = simulate(sc)
    assert res.status is RunStatus.COLLISION
    assert res.reason.startswith("collision: the UAV's hull was ")
    assert " m above the ground at t = " in res.reason or " m into the ground" in res.reason
    # The same flight with the bump lower than the hull by more than the clearance:
    low, _ = bumped(z0 - HALF - 0.06)
    assert simulate(low).status is RunStatus.COMPLETED


@pytest.mark.parametrize("gap, collides", [(0.049, True), (0.051, False)])
def test_the_uav_clearance_is_the_boundary_above_the_terrain_under_the_uav(gap, collides):
    sc, _ = bumped(0.4)
    bx, by = sc.terrain.bumps[0][:2]
    judge = Judge(sc, 40)
    top = float(judge.surface.height(bx, by))
    v = judge.check(instant(1.0, (bx, by, top + HALF + gap)), 0.0, 0.0, STILL, ())
    assert (v is not None and v.status is RunStatus.COLLISION) == collides
    if collides:
        assert v.reason == "collision: the UAV's hull was 0.049 m above the ground at t = " \
                           "1.0 s, closer than run.uav_clearance = 0.05 m"
    # On the flat floor the plane z = 0 is the ground.
    flat = Judge(kinematic(), 40)
    v = flat.check(instant(1.0, (0.0, 0.0, HALF + gap)), 0.0, 0.0, STILL, ())
    assert (v is not None) == collides


def test_the_batched_judge_holds_the_uav_to_the_same_clearance_above_the_floor():
    sc = kinematic()
    batch = BatchJudge(sc, 40, 2)
    batch.reset_rows(np.arange(2), np.zeros(2))
    z = np.array([HALF + 0.049, HALF + 0.051])
    code, _ = batch.check(np.arange(2), np.zeros((2, 3)), np.zeros((2, 2)), np.zeros(2),
                          np.zeros(2), np.zeros((2, 6)), np.zeros(2, bool), z)
    assert [CODES[c] if c != NONE else None for c in code] == [RunStatus.COLLISION, None]
    single = [Judge(sc, 40).check(instant(0.0, (0.0, 0.0, h)), 0.0, 0.0, STILL, ()) for h in z]
    assert [v.status if v else None for v in single] == [RunStatus.COLLISION, None]


def test_flat_kinematic_runs_read_no_pose_and_a_flat_pose_changes_nothing():
    sc = kinematic(6.0)
    assert not Plant(sc).judges_pose
    plain = simulate(sc)
    stub = Stub(sc)
    judged = simulate(sc, backend=stub)
    assert stub.calls == 61  # every instant judged on the (flat) pose
    assert (plain.status, plain.reason) == (judged.status, judged.reason)
    a, b = plain.log.arrays(), judged.log.arrays()
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_the_kinematic_chain_on_a_slope_steeper_than_the_tip_angle_tips_exit_1(tmp_path):
    """End to end: [terrain] and [run] keys from a file, the backend's own pose, the CLI."""
    doc = tomllib.loads(scn.scenario_path("paper-circle").read_text())
    doc["run"].update(tip_angle_deg=10.0, duration=10.0)
    doc["terrain"] = {"slope_deg": 12.0, "slope_direction_deg": 45.0}  # 8.5 deg at the start
    p = tmp_path / "steep.toml"
    p.write_text(tomli_w.dumps(doc))
    out = tmp_path / "o"
    r = subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "run", str(p), "--backend",
                        "kinematic", "--no-plots", "--quiet", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "tipped"
    assert re.fullmatch(r"tipped: (tractor|trailer [12]) (rolled|pitched) 1[0-2]\.\d deg "
                        r"\(.+\) at t = \d+\.\d s \(run\.tip_angle 10 deg\)", s["reason"])
    # The closing line says the status once, then the reason.
    assert r.stdout.strip().splitlines()[-1] == f"{s['reason']}; outputs in {out}"
    with np.load(out / "trajectory.npz") as z:
        worst = np.degrees(np.fmax(np.abs(z["element_roll"]), np.abs(z["element_pitch"])))
        assert worst[:-1].max() <= 10.0 < worst[-1].max()  # it stopped at the first instant past
