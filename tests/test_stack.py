"""The stack's wiring: each stage of ``controllers.step`` fed by the one before, exactly.

The stages themselves are tested in their own files; here each output of one
step is recomputed from the public functions of the stage that makes it.
"""

import dataclasses
import math

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.controllers import (
    avoidance,
    chain,
    compensation,
    formation,
    gain_adjust,
    paths,
    stack,
)
from marv_mujoco.controllers.params import ControllerParams, Obstacle
from marv_mujoco.controllers.state import MarvState, SystemState, UavState
from marv_mujoco.runner import make_backend

P0 = ControllerParams()
PATH = paths.CirclePath(0.0, 0.0, 2.0)
OBSTACLE = Obstacle(-1.207, -2.664, 0.15)  # 0.7 m from the PoI of state(): sigma = 0.70


def params(**changes):
    """ControllerParams with nested fields replaced: params(ablation={"avoidance": False})."""
    fields = {k: dataclasses.replace(getattr(P0, k), **v) if isinstance(v, dict) else v
              for k, v in changes.items()}
    return dataclasses.replace(P0, **fields)


def state(psi_rate=(0.05, -0.02, 0.03), u0=-0.12, w0=0.05, yaw=0.3, y0=-2.05):
    """The PoI 0.25 m outside the circle of PATH, near its bottom; the UAV above it."""
    psi = np.array([0.1, 0.05, -0.02])
    x0 = 0.9
    marv = MarvState(x0, y0, psi, u0, w0, np.asarray(psi_rate, float))
    uav = UavState(np.array([0.2, -1.5, 1.4]), np.array([0.05, -0.02, 0.01]), yaw, 0.04)
    return SystemState(3.0, marv, uav)


def config(p=P0, obstacles=(OBSTACLE,)):
    return stack.ControllerConfig(p, PATH, obstacles)


def run(p=P0, memory=None, st=None, obstacles=(OBSTACLE,)):
    return stack.step(st or state(), memory or stack.ControllerMemory(), config(p, obstacles))


def test_the_desired_formation_follows_the_direction_of_travel():
    shape = dataclasses.replace(P0.shape, alpha_offset=0.4)
    for speed, turn in ((-0.15, math.pi), (0.15, 0.0), (0.9, 0.0)):
        q_d = formation.desired_formation(1.0, -2.0, 0.3, speed, shape)
        np.testing.assert_array_equal(q_d, [1.0, -2.0, 0.0, shape.rho, 0.3 + turn + 0.4,
                                            shape.beta])


def test_q_desired_q_and_q_tilde():
    st = state()
    p = params(shape={"alpha_offset": 0.4})
    out = run(p, st=st)
    px, py = chain.poi_of(st.marv.x0, st.marv.y0, st.marv.psi, P0.geometry)
    cp = PATH.closest(px, py)
    np.testing.assert_array_equal(out.q_desired, formation.desired_formation(
        cp.x, cp.y, cp.phi, P0.path_speed, p.shape))
    np.testing.assert_array_equal(out.q, formation.forward_transform(
        np.array([px, py, 0.0, *st.uav.pos])))
    expected = out.q_desired - out.q
    expected[4:] = formation.wrap_angle(expected[4:])
    np.testing.assert_allclose(out.q_tilde, expected, rtol=0, atol=1e-15)
    assert abs(out.q_tilde[4] - out.q_tilde[5]) > 0.1  # alpha and beta errors told apart
    assert out.path_error == pytest.approx(math.hypot(cp.x - px, cp.y - py), abs=1e-15)
    assert abs(cp.x - px) > 0.01 and abs(cp.y - py) > 0.01


def test_first_step_takes_the_reference_derivatives_as_zero():
    out = run()
    u0r, w0r = out.tractor_kinematic_ref
    g = out.gains
    np.testing.assert_allclose(out.commands.tractor, compensation.pioneer_compensation(
        u0r, w0r, 0.0, 0.0, -0.12, 0.05, g[3], g[4], P0.pioneer), rtol=0, atol=1e-15)
    assert out.memory.started is True
    assert out.memory.kin_ref == (u0r, w0r)


def test_later_steps_differentiate_the_references_over_one_period():
    mem = stack.ControllerMemory(path_s=None, kin_ref=(-0.1, 0.2), w_last_ref=0.1,
                                 uav_ref=(0.01, -0.02, 0.0, 0.1), started=True)
    st = state()
    out = run(memory=mem, st=st)
    Ts = P0.sample_time
    u0r, w0r = out.tractor_kinematic_ref
    g = out.gains
    np.testing.assert_allclose(out.commands.tractor, compensation.pioneer_compensation(
        u0r, w0r, (u0r + 0.1) / Ts, (w0r - 0.2) / Ts, -0.12, 0.05, g[3], g[4], P0.pioneer),
        rtol=0, atol=1e-12)
    uk = formation.world_to_body_yaw(out.uav_velocity_ref, st.uav.yaw)
    uk_dot = (uk - np.array(mem.uav_ref)) / Ts
    vel = np.array([*st.uav.vel, st.uav.yaw_rate])
    np.testing.assert_allclose(out.commands.uav, compensation.uav_compensation(
        uk, uk_dot, vel, st.uav.yaw, np.asarray(P0.uav.Kd), P0.bebop), rtol=0, atol=1e-12)
    np.testing.assert_allclose(out.memory.uav_ref, uk, rtol=0, atol=0)


def test_first_uav_command_has_no_reference_derivative():
    st = state()
    out = run(st=st)
    uk = formation.world_to_body_yaw(out.uav_velocity_ref, st.uav.yaw)
    vel = np.array([*st.uav.vel, st.uav.yaw_rate])
    np.testing.assert_allclose(out.commands.uav, compensation.uav_compensation(
        uk, np.zeros(4), vel, st.uav.yaw, np.asarray(P0.uav.Kd), P0.bebop), rtol=0, atol=1e-12)


def test_without_compensation_the_kinematic_references_are_sent():
    st = state()
    out = run(params(ablation={"dynamic_compensation": False}), st=st)
    np.testing.assert_array_equal(out.commands.tractor, out.tractor_kinematic_ref)
    np.testing.assert_allclose(out.commands.uav,
                               formation.world_to_body_yaw(out.uav_velocity_ref, st.uav.yaw))


FAST = (0.6, 0.0, 0.0)  # the tractor turns at 34 deg/s: eq. (31)-(33) must act


@pytest.mark.parametrize(("ablate", "started", "rates", "active"), [
    (False, True, FAST, True), (True, True, FAST, False), (False, False, FAST, False),
    (False, True, (0.0, 0.0, 0.0), False)])
def test_gain_adjustment_acts_on_the_last_periods_rates(ablate, started, rates, active):
    mem = stack.ControllerMemory(kin_ref=(-0.1, 0.2), w_last_ref=0.3, started=started)
    p = params(ablation={"gain_adjustment": not ablate})
    out = run(p, memory=mem, st=state(psi_rate=rates))
    assert out.gain_adjust_active is active
    expected = gain_adjust.adjust_gains(np.asarray(P0.formation.K1f[:3]), P0.pioneer_gains.ku,
                                        P0.pioneer_gains.kw, 0.3, 0.2, active,
                                        P0.gain_adjustment)
    np.testing.assert_array_equal(out.gains, [*expected.K1f_position, expected.ku, expected.kw])
    if active:
        assert np.all(out.gains < [*P0.formation.K1f[:3], P0.pioneer_gains.ku,
                                   P0.pioneer_gains.kw])


def _secondary_velocity(out, p):
    """The path-following PoI velocity before avoidance: eq. (9) capped at 1.5 |V_e|."""
    K1 = np.concatenate([out.gains[:3], np.asarray(p.formation.K1f)[3:]])
    qd_dot = np.array([*paths.desired_velocity(PATH.closest(*out.q[:2]), p.path_speed),
                       0.0, 0.0, PATH.closest(*out.q[:2]).kappa * p.path_speed, 0.0])
    v = formation.formation_law(out.q_tilde, qd_dot, K1, np.asarray(p.formation.K2f))[:2]
    cap = p.avoidance.max_speed_ratio * abs(p.path_speed)
    n = math.hypot(*v)
    return v * cap / n if n > cap else v


@pytest.mark.parametrize("v_min", [None, 0.02])
def test_avoidance_gets_the_path_velocity_and_its_tangential_floor(v_min):
    p = params(avoidance={"min_tangential_speed": v_min})
    mem = stack.ControllerMemory(side=-1, dominant=0, started=True, kin_ref=(-0.1, 0.0))
    out = run(p, memory=mem)
    assert out.avoidance_weight > 0.0
    av = avoidance.nsb_avoid(*out.q[:2], _secondary_velocity(out, p), (OBSTACLE,),
                             p.potential, p.avoidance,
                             abs(p.path_speed) if v_min is None else v_min, -1, 0)
    np.testing.assert_allclose(out.poi_velocity_ref, av.velocity, rtol=0, atol=1e-12)
    assert out.avoidance_weight == av.weight and out.memory.side == av.side == -1


def test_the_tangential_floor_changes_the_avoided_velocity():
    mem = stack.ControllerMemory(side=-1, dominant=0, started=True, kin_ref=(-0.1, 0.0))
    fast = run(params(avoidance={"min_tangential_speed": 0.6}), memory=mem)
    default = run(memory=mem)  # |V_e| = 0.15 m/s
    assert np.abs(fast.poi_velocity_ref - default.poi_velocity_ref).max() > 1e-2


def test_without_avoidance_the_obstacles_are_only_measured():
    p = params(ablation={"avoidance": False})
    out = run(p, memory=stack.ControllerMemory(side=1, dominant=0, started=True))
    assert out.avoidance_weight == 0.0 and out.avoidance_active is False
    assert (out.memory.side, out.memory.dominant) == (0, -1)
    np.testing.assert_allclose(out.poi_velocity_ref, _secondary_velocity(out, p), atol=1e-15)
    px, py = out.q[:2]
    assert out.U.tolist() == [avoidance.potential(px, py, OBSTACLE, p.potential)]
    assert out.U[0] > P0.potential.U_d / P0.avoidance.onset_ratio  # it would have acted


def test_the_path_velocity_is_capped_at_its_ratio_of_the_path_speed():
    near, far = run(st=state(y0=-1.8), obstacles=()), run(obstacles=())
    cap = P0.avoidance.max_speed_ratio * abs(P0.path_speed)
    for out in (near, far):
        np.testing.assert_allclose(out.poi_velocity_ref, _secondary_velocity(out, P0),
                                   rtol=0, atol=1e-15)
    assert math.hypot(*far.poi_velocity_ref) == pytest.approx(cap, abs=1e-15)
    assert math.hypot(*near.poi_velocity_ref) < cap


def test_soft_limit_is_tanh_and_zero_without_a_limit():
    assert stack._soft_limit(0.3, 0.5) == 0.5 * math.tanh(0.6)
    assert stack._soft_limit(0.3, 0.0) == 0.0


def test_a_given_poi_velocity_replaces_formation_law_and_avoidance():
    """step(..., poi_velocity=V) runs eqs. (17)-(34) below V: the paper's own V gives its commands."""
    sc = scn.load("paper-circle")
    cfg = stack.ControllerConfig(sc.controller, sc.path_geometry, sc.obstacles)
    be = make_backend(dataclasses.replace(sc, run=dataclasses.replace(sc.run,
                                                                      backend="kinematic")))
    mem = mem_v = stack.ControllerMemory(path_s=0.0)
    for _ in range(300):
        st = be.observe()
        out = stack.step(st, mem, cfg)
        got = stack.step(st, mem_v, cfg, poi_velocity=out.poi_velocity_ref)
        np.testing.assert_array_equal(got.commands.tractor, out.commands.tractor)
        np.testing.assert_array_equal(got.commands.uav, out.commands.uav)
        assert got.avoidance_weight == 0.0 and not got.avoidance_active
        np.testing.assert_array_equal(got.poi_velocity_ref, out.poi_velocity_ref)
        mem, mem_v = out.memory, got.memory
        be.advance(out.commands, sc.controller.sample_time)
    # Any other V reaches the trailer through eqs. (17)-(19).
    v = (0.05, -0.12)
    got = stack.step(st, mem_v, cfg, poi_velocity=v)
    psi = np.asarray(st.marv.psi)
    want = chain.poi_inverse_kinematics(*v, psi[-1], sc.controller.geometry.poi_offset)
    assert got.trailer_ref[0] == pytest.approx(want[0], abs=1e-12)
    assert abs(got.trailer_ref[1]) <= abs(want[1]) + 1e-12  # the soft limit only shrinks w_N


def _uav_command_in_arrays(st, point_velocity, q, q_ref_dot, heading, heading_rate, memory, P):
    """common.uav_command as written on numpy arrays throughout (its former body)."""
    Jinv = formation.inverse_jacobian(q)
    v_uav = np.array([point_velocity[0], point_velocity[1], q_ref_dot[2]]) + \
        Jinv[3:, 3:] @ q_ref_dot[3:]
    yaw_err = float(formation.wrap_angle(heading - st.uav.yaw))
    uav_world = np.array([*v_uav, heading_rate + P.uav.yaw_gain * yaw_err])
    uk = formation.world_to_body_yaw(uav_world, st.uav.yaw)
    uk_dot = (uk - np.asarray(memory.uav_ref)) / P.sample_time if memory.started \
        else np.zeros_like(uk)
    vel_w = np.array([*st.uav.vel, st.uav.yaw_rate])
    cmd = compensation.uav_compensation(uk, uk_dot, vel_w, st.uav.yaw, np.asarray(P.uav.Kd),
                                        P.bebop)
    return uav_world, uk, np.asarray(cmd, float)


def test_uav_command_on_plain_floats_is_the_array_formulation_bit_for_bit():
    from marv_mujoco.controllers import common
    rng = np.random.default_rng(6)
    for i in range(300):
        st = state(yaw=rng.uniform(-3, 3))
        q = np.array([*rng.normal(size=3), rng.uniform(0.3, 3), *rng.uniform(-3, 3, 2)])
        memory = stack.ControllerMemory(uav_ref=tuple(rng.normal(size=4).tolist()),
                                        started=bool(i % 2))
        args = (st, rng.normal(size=2), q, rng.normal(size=6), rng.uniform(-3, 3),
                rng.normal(), memory, P0)
        for got, want in zip(common.uav_command(*args), _uav_command_in_arrays(*args),
                             strict=True):
            assert got.dtype == want.dtype and got.tobytes() == want.tobytes()
