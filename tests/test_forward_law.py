"""One period of the forward law on hand-made states: what it commands and what it reports.

``forward.step`` logs the velocities its commands imply (the PoI's, the last
trailer's, the UAV's), the PoI's potentials and the memory the next period
reads. Each is checked here against the chain's kinematics by central
differences, or against the law's contract (the look-ahead point's speed cap,
the formation point at the axle, no avoidance forward), without a simulation.
"""

import dataclasses
import math

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.controllers import avoidance, chain, formation, forward, paths
from marv_mujoco.controllers.common import ControllerConfig, ControllerMemory
from marv_mujoco.controllers.params import Obstacle
from marv_mujoco.controllers.state import MarvState, SystemState, UavState

SPEED = 0.3
PSI = np.array([0.3, 0.1, -0.25])  # distinct headings: each element's is its own
PSI_RATE = np.array([0.05, -0.02, 0.01])
OBSTACLES = (Obstacle(1.5, 0.8), Obstacle(-0.5, -1.2))


def params(**control):
    sc = scn.parse({"run": {"backend": "kinematic", "name": "fwd"},
                    "control": {"path_speed": SPEED, **control}, "path": {"kind": "line"}},
                   "test")
    return sc.controller, sc.path_geometry


def config(obstacles=OBSTACLES, **control):
    p, path = params(**control)
    return ControllerConfig(p, path, obstacles)


def marv_state(x0=0.2, y0=0.15, psi=PSI, uav=(0.0, 0.0, 1.0), yaw=0.3, t=1.0):
    m = MarvState(x0, y0, np.array(psi, float), 0.1, 0.02, np.array(PSI_RATE))
    return SystemState(t, m, UavState(np.array(uav, float), np.zeros(3), yaw, 0.0))


def chain_at(x0, y0, psi, u0, w0, geom, h):
    """(PoI, last axle, headings) after h s of the tractor driving (u0, w0), eq. (5)."""
    gamma = chain.hitch_angles(psi)
    _u, w = chain.forward_transmission(u0, w0, gamma, geom)
    x = x0 + u0 * math.cos(psi[0]) * h
    y = y0 + u0 * math.sin(psi[0]) * h
    p = psi + np.array(w) * h
    return (np.array(chain.poi_of(x, y, p, geom)), chain.axle_positions(x, y, p, geom)[-1], p)


def test_the_poi_and_trailer_references_are_the_velocities_the_commands_imply():
    cfg = config()
    st = marv_state()
    out = forward.step(st, ControllerMemory(), cfg)
    u0, w0 = out.tractor_kinematic_ref
    geom, h = cfg.params.geometry, 1e-6
    ahead = chain_at(0.2, 0.15, PSI, u0, w0, geom, h)
    behind = chain_at(0.2, 0.15, PSI, u0, w0, geom, -h)
    assert out.poi_velocity_ref == pytest.approx((ahead[0] - behind[0]) / (2 * h), abs=1e-7)
    axle_v = (ahead[1] - behind[1]) / (2 * h)
    w_last = (ahead[2][-1] - behind[2][-1]) / (2 * h)
    heading = np.array([math.cos(PSI[-1]), math.sin(PSI[-1])])
    assert out.trailer_ref == pytest.approx([axle_v @ heading, w_last], abs=1e-7)
    # the last axle moves along its own heading (no side slip)
    assert axle_v == pytest.approx((axle_v @ heading) * heading, abs=1e-7)
    assert abs(out.trailer_ref[0]) > 0.05 and abs(out.trailer_ref[1]) > 1e-3


def test_the_reports_are_the_axles_and_the_poi_potentials_with_no_avoidance():
    cfg = config()
    st = marv_state()
    out = forward.step(st, ControllerMemory(), cfg)
    cp = cfg.path.closest(0.2, 0.15)
    assert out.path_s == pytest.approx(cp.s)
    assert out.desired_point == pytest.approx([cp.x, cp.y])
    assert out.path_error == pytest.approx(math.hypot(cp.x - 0.2, cp.y - 0.15))
    px, py = chain.poi_of(0.2, 0.15, PSI, cfg.params.geometry)
    want = [avoidance.potential(px, py, o, cfg.params.potential) for o in OBSTACLES]
    assert out.U == pytest.approx(want, rel=1e-12)
    assert len(set(out.U.tolist())) == 2 and min(out.U) > 0.0
    # Obstacles are not avoided forward.
    assert out.avoidance_weight == 0.0
    assert out.avoidance_active is False and out.gain_adjust_active is False
    assert forward.step(st, ControllerMemory(), config(())).U.shape == (0,)


def test_the_memory_carries_this_periods_references_and_no_avoidance_side():
    cfg = config()
    out = forward.step(marv_state(), ControllerMemory(side=1, dominant=0), cfg)
    mem = out.memory
    assert mem.path_s == out.path_s
    assert mem.kin_ref == pytest.approx(tuple(out.tractor_kinematic_ref))
    assert mem.w_last_ref == pytest.approx(out.trailer_ref[1])
    assert type(mem.w_last_ref) is float
    assert len(mem.uav_ref) == 4 and all(type(v) is float for v in mem.uav_ref)
    assert (mem.side, mem.dominant, mem.started) == (0, -1, True)
    # The next period differentiates the UAV's reference against this one.
    again = forward.step(marv_state(), mem, cfg)
    assert again.memory.uav_ref == pytest.approx(mem.uav_ref)


def uav_at_formation(cfg, st):
    """The state with the UAV placed at its desired shape about the axle."""
    q_d = forward.step(st, ControllerMemory(), cfg).q_desired
    m = st.marv
    q = np.array([m.x0, m.y0, 0.0, *q_d[3:]])
    pos = formation.inverse_transform(q)[3:]
    return marv_state(uav=pos, yaw=float(m.psi[0]))


def test_the_uav_follows_the_axle_and_yaws_with_the_tractor():
    cfg = config()
    st = uav_at_formation(cfg, marv_state())
    out = forward.step(st, ControllerMemory(), cfg)
    assert out.q_tilde[3:] == pytest.approx(np.zeros(3), abs=1e-12)
    assert out.q[:2] == pytest.approx([0.2, 0.15])  # the formation point: the axle
    u0 = out.tractor_kinematic_ref[0]
    # with the shape held on a line, the UAV moves as the axle is commanded to
    assert out.uav_velocity_ref[:2] == pytest.approx(
        [u0 * math.cos(PSI[0]), u0 * math.sin(PSI[0])], abs=1e-12)
    # its yaw rate: the tractor's measured rate, with no yaw error
    assert out.uav_velocity_ref[3] == pytest.approx(PSI_RATE[0], abs=1e-12)
    turned = dataclasses.replace(st, uav=dataclasses.replace(st.uav, yaw=PSI[0] - 0.1))
    out = forward.step(turned, ControllerMemory(), cfg)
    assert out.uav_velocity_ref[3] == pytest.approx(
        PSI_RATE[0] + cfg.params.uav.yaw_gain * 0.1, abs=1e-12)


def look_ahead_velocity(out, psi0, d):
    u0, w0 = out.tractor_kinematic_ref
    return u0 * np.array([math.cos(psi0), math.sin(psi0)]) + \
        d * w0 * np.array([-math.sin(psi0), math.cos(psi0)])


def test_the_look_ahead_point_moves_at_most_the_speed_cap():
    cfg = config()
    d = cfg.params.forward.lookahead
    cap = cfg.params.avoidance.max_speed_ratio * SPEED
    far = forward.step(marv_state(y0=3.0), ControllerMemory(), cfg)  # 3 m off the line
    assert np.linalg.norm(look_ahead_velocity(far, PSI[0], d)) == pytest.approx(cap, rel=1e-9)
    # close to the path the reference is below the cap and is P_d's velocity plus k (P_d - P)
    on = marv_state(x0=0.0, y0=0.0, psi=(0.0, 0.0, 0.0))
    near = forward.step(on, ControllerMemory(), cfg)
    assert look_ahead_velocity(near, 0.0, d) == pytest.approx([SPEED, 0.0], abs=1e-12)


def test_a_path_and_a_speed_passed_in_replace_the_configured_ones():
    cfg = config()
    bent = paths.CirclePath(0.0, 2.0, 2.0)
    st = marv_state()
    passed = forward.step(st, ControllerMemory(), cfg, path=bent, speed=0.2)
    own = ControllerConfig(dataclasses.replace(cfg.params, path_speed=0.2), bent, OBSTACLES)
    want = forward.step(st, ControllerMemory(), own)
    assert passed.path_s == pytest.approx(want.path_s)
    assert passed.tractor_kinematic_ref == pytest.approx(want.tractor_kinematic_ref)
    assert passed.commands.uav == pytest.approx(want.commands.uav)
    plain = forward.step(st, ControllerMemory(), cfg)
    assert not np.allclose(plain.tractor_kinematic_ref, passed.tractor_kinematic_ref)
    assert forward.step(st, ControllerMemory(), cfg, speed=0.2).tractor_kinematic_ref != \
        pytest.approx(plain.tractor_kinematic_ref)


def test_the_hitch_jacobian_takes_integer_hitch_angles_as_angles():
    # [0, 0] is the straight chain: its poles are -u / L_i, whatever the list's type
    geom = config().params.geometry
    want = forward.hitch_jacobian(0.15, 0.0, np.zeros(2), geom)
    assert forward.hitch_jacobian(0.15, 0.0, [0, 0], geom) == pytest.approx(want, rel=1e-9)
    assert np.abs(want).max() > 0.1


def test_the_uav_holds_its_shape_above_the_ground_under_the_axle():
    """The formation's z_f is the ground under the tractor's axle (z0, not the PoI's):
    raising that ground and the UAV by the same height leaves the shape error and the
    UAV's reference as on the flat floor."""
    cfg = config()
    flat = uav_at_formation(cfg, marv_state())
    lift = 0.375
    raised = dataclasses.replace(
        flat, marv=dataclasses.replace(flat.marv, z0=lift, poi_z=0.9),
        uav=dataclasses.replace(flat.uav, pos=flat.uav.pos + [0.0, 0.0, lift]))
    a = forward.step(flat, ControllerMemory(), cfg)
    b = forward.step(raised, ControllerMemory(), cfg)
    assert b.q[2] == lift and b.q_desired[2] == lift
    np.testing.assert_allclose(b.q_tilde, a.q_tilde, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.q[3:], a.q[3:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.uav_velocity_ref, a.uav_velocity_ref, rtol=0, atol=1e-12)
