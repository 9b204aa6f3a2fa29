"""Actuator limits: the saturation law, its flags, and the limits in a closed-loop run."""

import dataclasses
import math

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.actuation import ActuatorLimits, CommandChannel, limit_tractor, limit_uav
from marv_mujoco.controllers.state import Commands
from marv_mujoco.metrics import run_summary
from marv_mujoco.models import robots
from marv_mujoco.runner import simulate
from marv_mujoco.status import RunStatus

from .conftest import paper_doc

LIM = ActuatorLimits(enabled=True)
TS = 0.1


def _doc(**tables) -> dict:
    return paper_doc({"backend": tables.pop("backend", "kinematic")}, **tables)


def _wheels(c, track=None):
    track = robots.pioneer().track if track is None else track  # None: the model's track
    return np.abs([c[0] - 0.5 * track * c[1], c[0] + 0.5 * track * c[1]])


def test_speed_caps_hold_and_flag_exactly_when_exceeded():
    # Ramps off: the set-point is saturated iff the target breaks a speed cap.
    lim = dataclasses.replace(LIM, tractor_acceleration=0.0, tractor_rotation_acceleration=0.0)
    rng = np.random.default_rng(1)
    targets = rng.uniform([-2.0, -8.0], [2.0, 8.0], size=(2000, 2))
    ch = CommandChannel(0.0, lim, TS, seed=0)
    for tgt in targets:
        a = ch.transmit(Commands(tgt, np.zeros(4)))
        out = a.commands.tractor
        assert _wheels(out).max() <= lim.tractor_wheel_speed * (1 + 1e-12)
        assert abs(out[1]) <= lim.tractor_rotation_speed
        exceeds = (abs(tgt[1]) > lim.tractor_rotation_speed
                   or _wheels(tgt).max() > lim.tractor_wheel_speed)
        assert a.tractor_saturated == exceeds
        if not exceeds:
            assert np.array_equal(out, tgt)
        elif abs(tgt[1]) <= lim.tractor_rotation_speed:
            # The wheel cap keeps the commanded curvature w / u.
            assert out[1] * tgt[0] == pytest.approx(out[0] * tgt[1], abs=1e-12)


def test_ramp_limits_the_change_per_period():
    prev = np.array([0.1, 0.2])
    out = limit_tractor(np.array([0.9, -2.0]), prev, LIM, TS)
    assert out[0] == pytest.approx(prev[0] + LIM.tractor_acceleration * TS)
    assert out[1] == pytest.approx(prev[1] - LIM.tractor_rotation_acceleration * TS)
    small = prev + [0.5 * LIM.tractor_acceleration * TS, -0.5 * LIM.tractor_rotation_acceleration * TS]
    assert np.array_equal(limit_tractor(small, prev, LIM, TS), small)


def test_ramp_converges_on_a_step_at_the_acceleration_limit():
    ch = CommandChannel(0.0, LIM, TS, seed=0)
    target = Commands(np.array([0.6, 0.0]), np.zeros(4))
    u = [ch.transmit(target).commands.tractor[0] for _ in range(30)]
    n = round(0.6 / (LIM.tractor_acceleration * TS))  # 20 periods at 0.3 m/s^2
    assert u[n - 1] == pytest.approx(0.6) and u[n - 2] < 0.6
    assert np.allclose(np.diff([0.0, *u[:n]]), LIM.tractor_acceleration * TS)


def test_uav_commands_are_clipped_per_channel():
    lim = dataclasses.replace(LIM, uav_command=(1.0, 0.5, 1.0, 0.2))
    rng = np.random.default_rng(2)
    ch = CommandChannel(0.0, lim, TS, seed=0)
    for u in rng.uniform(-1.5, 1.5, size=(1000, 4)):
        a = ch.transmit(Commands(np.zeros(2), u))
        assert np.all(np.abs(a.commands.uav) <= lim.uav_command)
        assert a.uav_saturated == bool(np.any(np.abs(u) > lim.uav_command))
    assert np.array_equal(limit_uav(np.array([0.1, -0.1, 0.0, 0.1]), lim), [0.1, -0.1, 0.0, 0.1])


def test_limits_are_off_by_default_and_leave_the_paper_run_alone(paper_run):
    sc, res = paper_run
    assert not sc.limits.enabled
    log = res.log.arrays()
    assert not log["tractor_saturated"].any() and not log["uav_saturated"].any()
    assert np.array_equal(log["tractor_applied"], log["tractor_command"])
    assert np.array_equal(log["uav_applied"], log["uav_command"])
    # The paper run stays inside the speed caps (only the set-point ramps would bite).
    assert _wheels(log["tractor_command"].T).max() < 0.5 * LIM.tractor_wheel_speed
    assert np.abs(log["tractor_command"][:, 1]).max() < LIM.tractor_rotation_speed
    assert np.abs(log["uav_command"]).max() < 1.0


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
@pytest.mark.slow
def test_limits_in_closed_loop_are_logged_and_summarised(backend):
    # A tight Bebop cap so that both robots saturate somewhere in the lap.
    limits = {"enabled": True, "uav_command": [0.2, 0.2, 1.0, 1.0]}
    sc = scn.parse(_doc(backend=backend, limits=limits))
    res = simulate(sc)
    assert res.status is RunStatus.COMPLETED, res.reason
    log = res.log.arrays()
    for robot in ("tractor", "uav"):
        sat = log[f"{robot}_saturated"]
        assert np.array_equal(sat, np.any(log[f"{robot}_applied"] != log[f"{robot}_command"], 1))
        assert sat.any()
    assert np.all(np.abs(log["uav_applied"]) <= np.array(limits["uav_command"]))
    assert _wheels(log["tractor_applied"].T).max() <= LIM.tractor_wheel_speed
    du = np.abs(np.diff(log["tractor_applied"], axis=0))
    assert du[:, 0].max() <= LIM.tractor_acceleration * TS * (1 + 1e-9)
    assert du[:, 1].max() <= LIM.tractor_rotation_acceleration * TS * (1 + 1e-9)
    s = run_summary(res, sc)
    assert s["tractor_saturated_fraction"] == pytest.approx(log["tractor_saturated"].mean())
    assert 0.0 < s["uav_saturated_fraction"] < 1.0


def test_limit_keys_are_validated():
    with pytest.raises(scn.ScenarioError, match=r"limits.tractor_wheel_speed = -1.*> 0"):
        scn.parse(_doc(limits={"tractor_wheel_speed": -1.0}))
    sc = scn.parse(_doc(limits={"enabled": True, "tractor_rotation_speed_deg": 90.0}))
    assert sc.limits.tractor_rotation_speed == pytest.approx(math.pi / 2)


def test_the_input_range_clips_as_numpy_does_and_flags_every_change():
    from marv_mujoco.actuation import _clipped
    from marv_mujoco.models import robots
    rng = np.random.default_rng(3)
    for bounds in (robots.pioneer().ctrl_range, robots.bebop().ctrl_range):
        lo, hi = np.array(bounds[0]), np.array(bounds[1])
        n = lo.size
        edge = [np.nan, np.inf, -np.inf, 0.0, -0.0, 5e-324]
        for _ in range(2000):
            v = rng.normal(0.0, 2.0 * hi, n)
            v[rng.random(n) < 0.2] = rng.choice(edge)
            v[rng.random(n) < 0.2] = lo[0] if rng.random() < 0.5 else hi[0]
            target = v if rng.random() < 0.5 else rng.normal(0.0, hi, n)
            got, sat = _clipped(v, target, bounds)
            want = np.clip(v, lo, hi)
            assert got.dtype == want.dtype and got.tobytes() == want.tobytes()
            assert sat is bool(np.any(want != target))
