"""The LQ baseline's law one piece at a time: the path-frame rates, the schedule's lookup, one period.

The rates are checked against the chain's world kinematics by central
differences on a circle, the schedule's lookup at, between and beyond its
grid, and one period of ``lq.reverse_step`` at a steady turn, where it must
command that turn and report the velocities it implies.
"""

import dataclasses
import math

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.controllers import chain, formation, lq, paths
from marv_mujoco.controllers.common import ControllerConfig, ControllerMemory
from marv_mujoco.controllers.params import AvoidanceDesign, LqDesign, MarvGeometry
from marv_mujoco.controllers.state import MarvState, SystemState, UavState
from marv_mujoco.runner import simulate

GEOM = MarvGeometry()
KMAX = chain.curvature_for_gamma_limit(AvoidanceDesign().steady_gamma_limit, GEOM)
R = 2.0 / KMAX  # 1/R is a point of the 5-curvature grid: sched.at is exact there
CIRCLE = paths.CirclePath(0.0, 0.0, R)


@pytest.fixture(scope="module")
def sched():
    return lq.schedule(GEOM, LqDesign(curvatures=5), KMAX)


def path_coordinates(x0, y0, psi, path):
    """(x of lq.rates, the closest point): e_y, e_psi, gammas of a chain about the path."""
    px, py = chain.poi_of(x0, y0, psi, GEOM)
    cp = path.closest(px, py)
    n = np.array([-math.sin(cp.phi), math.cos(cp.phi)])
    e_y = float(np.dot([px - cp.x, py - cp.y], n))
    e_psi = float(formation.wrap_angle(psi[-1] - cp.phi))
    return np.array([e_y, e_psi, *chain.hitch_angles(psi)]), cp


def moved(x0, y0, psi, u0, w0, h):
    _u, w = chain.forward_transmission(u0, w0, chain.hitch_angles(psi), GEOM)
    return (x0 + u0 * math.cos(psi[0]) * h, y0 + u0 * math.sin(psi[0]) * h,
            psi + np.array(w) * h)


@pytest.mark.parametrize("u0", [-1.0, -0.3, 0.4])
def test_the_rates_are_the_chains_motion_in_path_coordinates(u0):
    # a chain near the circle, bent, off the path and off its heading
    x0, y0 = 0.3, -2.2
    psi = np.array([-1.2, -1.45, -1.3])
    c = 0.7
    x, cp = path_coordinates(x0, y0, psi, CIRCLE)
    assert abs(x[0]) > 0.05 and abs(x[1]) > 0.05 and abs(cp.kappa - 1 / R) < 1e-12
    h = 1e-6
    ahead = path_coordinates(*moved(x0, y0, psi, u0, c * abs(u0), h), CIRCLE)[0]
    behind = path_coordinates(*moved(x0, y0, psi, u0, c * abs(u0), -h), CIRCLE)[0]
    want = (ahead - behind) / (2 * h)
    assert lq.rates(x, c, 1 / R, GEOM, u0) == pytest.approx(want, abs=1e-6)
    # and the PoI's path speed per unit tractor speed, reversing
    if u0 == -1.0:
        s = [path_coordinates(*moved(x0, y0, psi, -1.0, c, sgn * h), CIRCLE)[1].s
             for sgn in (1, -1)]
        assert lq.path_speed_per_unit(x, c, 1 / R, GEOM) == \
            pytest.approx((s[0] - s[1]) / (2 * h), abs=1e-6)


def test_the_schedule_lookup_is_exact_on_the_grid_linear_between_and_clamped_beyond(sched):
    g = sched.kappa
    fields = (sched.x_eq, sched.c_eq, sched.K, sched.speed_ratio)
    for i, k in enumerate(g):
        got = sched.at(float(k))
        for value, table in zip(got, fields, strict=True):
            assert value == pytest.approx(table[i], rel=1e-12, abs=1e-15)
    for i in range(len(g) - 1):
        for f in (0.25, 0.5):
            got = sched.at(float(g[i] + f * (g[i + 1] - g[i])))
            for value, table in zip(got, fields, strict=True):
                assert value == pytest.approx(table[i] + f * (table[i + 1] - table[i]),
                                              rel=1e-9, abs=1e-12)
    for beyond, end in ((g[-1] + 1.0, -1), (g[0] - 1.0, 0)):
        got = sched.at(float(beyond))
        for value, table in zip(got, fields, strict=True):
            assert value == pytest.approx(table[end], rel=1e-12)
    x_eq, c_eq, K, ratio = sched.at(0.1)
    assert type(c_eq) is float and type(ratio) is float and K.shape == (GEOM.n_trailers + 2,)


def steady_state(kappa, sched, yaw_offset=0.0):
    """The chain at the steady reversing turn of the CCW circle of curvature kappa, PoI on it."""
    x_eq, _c, _K, _r = sched.at(kappa)
    phi = math.pi / 2  # the closest point at (R, 0), travelling +y
    psi_n = phi + x_eq[1]
    gam = x_eq[2:]
    psi = np.array([psi_n + gam[1] + gam[0], psi_n + gam[1], psi_n])
    px, py = R, 0.0
    ox, oy = chain.poi_of(0.0, 0.0, psi, GEOM)
    m = MarvState(px - ox, py - oy, psi, 0.0, 0.0, np.array([0.01, 0.02, 0.03]))
    q_yaw = psi_n + yaw_offset
    return SystemState(1.0, m, UavState(np.array([px, py, 1.0]), np.zeros(3), q_yaw, 0.0))


def test_one_period_at_the_steady_turn_commands_that_turn_and_reports_its_velocities(sched):
    sc = scn.parse({"run": {"backend": "kinematic", "name": "lq"},
                    "control": {"path_speed": -0.2}, "controller": {"kind": "lq"},
                    "path": {"kind": "circle", "radius": R}}, "test")
    cfg = ControllerConfig(sc.controller, CIRCLE, ())
    kappa = 1 / R
    st = steady_state(kappa, sched)
    out = lq.reverse_step(st, ControllerMemory(), cfg, sched)
    x_eq, c_eq, _K, ratio = sched.at(kappa)
    assert out.path_error == pytest.approx(0.0, abs=1e-9)
    u0, w0 = out.tractor_kinematic_ref
    assert u0 == pytest.approx(-0.2 * ratio, rel=1e-12)
    assert w0 == pytest.approx(c_eq * 0.2 * ratio, rel=1e-6)
    # the PoI then moves along the path at |V_e|, backwards (CCW is +s; reversing: -s)
    assert np.linalg.norm(out.poi_velocity_ref) == pytest.approx(0.2, rel=1e-6)
    assert out.poi_velocity_ref == pytest.approx([0.0, -0.2], abs=1e-6)
    h = 1e-6
    fwd = moved(st.marv.x0, st.marv.y0, st.marv.psi, u0, w0, h)
    bwd = moved(st.marv.x0, st.marv.y0, st.marv.psi, u0, w0, -h)
    poi_v = (np.array(chain.poi_of(*fwd, GEOM)) - np.array(chain.poi_of(*bwd, GEOM))) / (2 * h)
    assert out.poi_velocity_ref == pytest.approx(poi_v, abs=1e-7)
    ax = (chain.axle_positions(*fwd, GEOM)[-1] - chain.axle_positions(*bwd, GEOM)[-1]) / (2 * h)
    heading = np.array([math.cos(st.marv.psi[-1]), math.sin(st.marv.psi[-1])])
    w_last = (fwd[2][-1] - bwd[2][-1]) / (2 * h)
    assert out.trailer_ref == pytest.approx([ax @ heading, w_last], abs=1e-7)
    # the UAV's yaw follows the last trailer's, at its measured rate
    assert out.uav_velocity_ref[3] == pytest.approx(0.03, abs=1e-12)
    turned = steady_state(kappa, sched, yaw_offset=-0.1)
    out2 = lq.reverse_step(turned, ControllerMemory(), cfg, sched)
    assert out2.uav_velocity_ref[3] == pytest.approx(0.03 + sc.controller.uav.yaw_gain * 0.1)
    mem = out.memory
    assert mem.path_s == out.path_s and mem.kin_ref == pytest.approx((u0, w0))
    assert mem.w_last_ref == pytest.approx(out.trailer_ref[1])
    assert (mem.side, mem.dominant, mem.started) == (0, -1, True)
    # a path and a speed passed in replace the configured ones
    other = lq.reverse_step(st, ControllerMemory(), cfg, sched, paths.CirclePath(0, 0, 3.0),
                            -0.1)
    assert other.tractor_kinematic_ref[0] == pytest.approx(-0.1 * sched.at(1 / 3.0)[3])
    assert other.path_error == pytest.approx(3.0 - R, abs=1e-9)


def test_off_the_path_the_law_steers_back_through_its_gain(sched):
    sc = scn.parse({"run": {"backend": "kinematic", "name": "lq"},
                    "control": {"path_speed": -0.2}, "controller": {"kind": "lq"},
                    "path": {"kind": "circle", "radius": R}}, "test")
    cfg = ControllerConfig(sc.controller, CIRCLE, ())
    st = steady_state(1 / R, sched)
    moved_out = SystemState(st.t, MarvState(st.marv.x0 + 0.1, st.marv.y0, st.marv.psi, 0.0, 0.0,
                                            st.marv.psi_rate), st.uav)
    out = lq.reverse_step(moved_out, ControllerMemory(), cfg, sched)
    x, cp = path_coordinates(moved_out.marv.x0, moved_out.marv.y0, moved_out.marv.psi, CIRCLE)
    x_eq, c_eq, K, ratio = sched.at(cp.kappa)
    assert x[0] == pytest.approx(-0.1, abs=2e-3)  # outward is -n on a CCW circle
    c = c_eq - float(K @ (x - x_eq))
    assert out.tractor_kinematic_ref == pytest.approx([-0.2 * ratio, c * 0.2 * ratio],
                                                      rel=1e-9)
    assert out.path_error == pytest.approx(abs(x[0]), rel=1e-9)


def test_a_short_lq_run_brings_the_poi_onto_the_circle():
    sc = scn.parse({"run": {"backend": "kinematic", "name": "lq", "duration": 30.0},
                    "control": {"path_speed": -0.15}, "controller": {"kind": "lq"},
                    "path": {"kind": "circle", "radius": 2.0},
                    "initial": {"lateral_offset": 0.2}}, "test")
    res = simulate(sc)
    assert res.status.value == "completed", res.reason
    e = res.log.arrays()["path_error"]
    assert e[0] == pytest.approx(0.2, abs=1e-6)
    assert e[-50:].max() < 0.03


def test_each_scheduled_turn_is_an_equilibrium_with_the_speed_ratio_of_its_path_speed():
    sched = lq.schedule(GEOM, LqDesign(curvatures=5), KMAX)  # built here: this test covers it
    for k, x_eq, c_eq, ratio in zip(sched.kappa, sched.x_eq, sched.c_eq, sched.speed_ratio,
                                    strict=True):
        assert lq.rates(x_eq, c_eq, float(k), GEOM) == pytest.approx(np.zeros(4), abs=1e-10)
        # |u_0| = ratio |V_e| moves the PoI along the path at |V_e|
        assert ratio * abs(lq.path_speed_per_unit(x_eq, c_eq, float(k), GEOM)) == \
            pytest.approx(1.0, rel=1e-12)
    assert sched.kappa[2] == 0.0 and sched.x_eq[2] == pytest.approx(np.zeros(4), abs=1e-12)
    assert sched.c_eq[1] == pytest.approx(-sched.c_eq[3], rel=1e-9)  # mirror turns


def config_lq(speed=-0.2, **run):
    sc = scn.parse({"run": {"backend": "kinematic", "name": "lq", **run},
                    "control": {"path_speed": speed}, "controller": {"kind": "lq"},
                    "path": {"kind": "circle", "radius": R}}, "test")
    return sc.controller, ControllerConfig(sc.controller, CIRCLE, (), start_s=1.3)


def test_off_the_path_elsewhere_on_the_circle_the_reports_are_the_commands_motion(sched):
    _p, cfg = config_lq()
    theta = 0.7  # a closest point whose normal has both components
    psi = np.array([theta + 1.2, theta + 1.5, theta + 1.7])
    ox, oy = chain.poi_of(0.0, 0.0, psi, GEOM)
    px, py = (R + 0.12) * math.cos(theta), (R + 0.12) * math.sin(theta)
    m = MarvState(px - ox, py - oy, psi, 0.0, 0.0, np.array([0.01, 0.02, 0.03]))
    st = SystemState(1.0, m, UavState(np.array([px, py, 1.0]), np.zeros(3), psi[-1], 0.0))
    out = lq.reverse_step(st, ControllerMemory(), cfg, sched)
    x, cp = path_coordinates(m.x0, m.y0, psi, CIRCLE)
    assert x[0] == pytest.approx(-0.12, abs=1e-9)
    assert out.path_error == pytest.approx(0.12, abs=1e-9)
    x_eq, c_eq, K, ratio = sched.at(cp.kappa)
    c = c_eq - float(K @ (x - x_eq))
    u0, w0 = out.tractor_kinematic_ref
    assert (u0, w0) == pytest.approx((-0.2 * ratio, c * 0.2 * ratio), rel=1e-9)
    h = 1e-6
    fwd, bwd = moved(m.x0, m.y0, psi, u0, w0, h), moved(m.x0, m.y0, psi, u0, w0, -h)
    poi_v = (np.array(chain.poi_of(*fwd, GEOM)) - np.array(chain.poi_of(*bwd, GEOM))) / (2 * h)
    assert out.poi_velocity_ref == pytest.approx(poi_v, abs=1e-7)
    ax = (chain.axle_positions(*fwd, GEOM)[-1] - chain.axle_positions(*bwd, GEOM)[-1]) / (2 * h)
    w_last = (fwd[2][-1] - bwd[2][-1]) / (2 * h)
    heading = np.array([math.cos(psi[-1]), math.sin(psi[-1])])
    assert out.trailer_ref == pytest.approx([ax @ heading, w_last], abs=1e-7)
    assert out.memory.w_last_ref == pytest.approx(w_last, abs=1e-7)
    rates = [(fwd[2][i] - bwd[2][i]) / (2 * h) for i in range(3)]
    assert max(rates) - min(rates) > 0.01  # the elements turn at different rates here


def test_the_controller_computes_its_schedule_once_and_starts_at_the_runs_start(sched):
    _p, cfg = config_lq()
    ctl = lq.LqController()
    first = ctl.reset(cfg)
    assert first.path_s == 1.3 and first.started is False
    assert ctl.schedule_for(cfg) is ctl.schedule_for(cfg)
    st = steady_state(1 / R, sched)
    got = ctl.step(st, first, cfg)
    want = lq.reverse_step(st, first, cfg, ctl.schedule_for(cfg))
    assert got.tractor_kinematic_ref == pytest.approx(want.tractor_kinematic_ref)


def test_the_controller_drives_a_forward_path_with_the_forward_law():
    from marv_mujoco.controllers import forward

    _p, cfg = config_lq(speed=0.2)
    ctl = lq.LqController()
    first = ctl.reset(cfg)
    st = SystemState(1.0, MarvState(R, -0.1, np.array([1.6, 1.5, 1.45]), 0.0, 0.0, np.zeros(3)),
                     UavState(np.array([R, 0.0, 1.0]), np.zeros(3), 1.6, 0.0))
    got = ctl.step(st, first, cfg)
    want = forward.step(st, first, cfg)
    assert got.tractor_kinematic_ref == pytest.approx(want.tractor_kinematic_ref)
    assert got.path_error == pytest.approx(want.path_error)


def test_on_a_manoeuvres_reversing_leg_the_controller_runs_reverse_step_on_that_leg():
    from marv_mujoco.controllers import forward, maneuver

    sc = scn.with_settings(scn.load("parking"), {"controller.kind": "lq",
                                                 "run.backend": "kinematic"}, "test")
    man = sc.path_geometry
    assert [leg.sign for leg in man.legs] == [1, -1]
    cfg = ControllerConfig(sc.controller, man, ())
    ctl = lq.LqController()
    s0 = man.legs[1].start + 1.0
    memory = maneuver.start_memory(man, s0, ControllerMemory())
    p = man.at(s0)
    psi = np.full(3, p.phi)
    ox, oy = chain.poi_of(0.0, 0.0, psi, GEOM)
    st = SystemState(1.0, MarvState(p.x - ox + 0.05, p.y - oy, psi, 0.0, 0.0, np.zeros(3)),
                     UavState(np.array([p.x, p.y, 1.0]), np.zeros(3), p.phi, 0.0))
    sched = ctl.schedule_for(cfg)

    def backward(state, mem, c, path=None, speed=None):
        assert path is not None and speed is not None and speed < 0  # the leg's, reversing
        return lq.reverse_step(state, mem, c, sched, path, speed)

    want = maneuver.step(st, memory, cfg, backward, forward.step)
    got = ctl.step(st, memory, cfg)
    assert got.tractor_kinematic_ref == pytest.approx(want.tractor_kinematic_ref)
    assert got.path_s == pytest.approx(want.path_s)
    assert got.tractor_kinematic_ref[0] < 0


@pytest.mark.parametrize("q", [0.0, 1e-26])  # eigenvalues 0, 0 and +-1e-13: on the axis
def test_a_hamiltonian_with_eigenvalues_on_the_imaginary_axis_is_refused(q):
    A, B, R_ = np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1))
    with pytest.raises(ValueError, match=r"^the Hamiltonian has eigenvalues on the imaginary "
                                         r"axis$"):
        lq.care(A, B, np.full((1, 1), q), R_)
    assert lq.care(A, B, np.ones((1, 1)), R_)[0, 0] == pytest.approx(1.0)  # P = sqrt(Q R)


def test_an_unreachable_unstable_mode_is_refused_by_name():
    A = np.array([[1.0, 0.0], [0.0, 2.0]])
    B = np.array([[1.0], [0.0]])
    with pytest.raises(ValueError, match=r"^\(A, B\) is not stabilisable: no stabilising "
                                         r"Riccati solution$"):
        lq.care(A, B, np.eye(2), np.eye(1))


def test_the_schedule_follows_the_unfolded_branch_out_to_tight_turns():
    # From the straight chain, Newton finds a folded chain at 3 1/m (hitches beyond 160 deg);
    # continuation from the line, curvature by curvature, keeps the chain unfolded.
    s = lq.schedule(GEOM, LqDesign(curvatures=9), 3.0)
    gam = s.x_eq[:, 2:]
    assert np.abs(gam).max() < 1.7
    assert np.abs(np.diff(gam, axis=0)).max() < 0.6  # one branch: no jump between turns
    assert gam[::-1] == pytest.approx(-gam, abs=1e-9)  # mirror turns, left and right
    assert s.x_eq[-1, 1:] == pytest.approx([0.644, 1.284, 1.6], abs=2e-3)
    folded = lq.equilibrium(3.0, GEOM)[0]
    assert np.abs(folded[2:]).max() > 2.5
    followed = lq.equilibrium(3.0, GEOM, (s.x_eq[-2], float(s.c_eq[-2])))[0]
    assert followed == pytest.approx(s.x_eq[-1], abs=1e-9)


def test_a_curvature_the_chain_cannot_hold_in_reverse_is_refused():
    with pytest.raises(ValueError, match=r"^no steady reversing turn found for curvature 10 1/m$"):
        lq.equilibrium(10.0, GEOM)


def test_a_turn_whose_rates_cannot_round_below_1e_13_is_accepted_below_1e_10():
    # A chain a thousandth of the size on a turn a thousand times tighter is the same
    # turn: the same angles, c* a thousand times larger. Its rates are ~1e3 1/s, so
    # rounding keeps the residual above 1e-13 for all 50 Newton steps (measured
    # 3.4e-13); the solve then accepts the result below 1e-10 instead of refusing it.
    small = MarvGeometry(tuple(1e-3 * h for h in GEOM.hitch_offsets),
                         tuple(1e-3 * t for t in GEOM.trailer_lengths), 1e-3 * GEOM.poi_offset)
    for kappa in (0.5, -0.8):
        x_eq, c_eq = lq.equilibrium(kappa, GEOM)
        x_small, c_small = lq.equilibrium(1e3 * kappa, small)
        residual = np.max(np.abs(lq.rates(x_small, c_small, 1e3 * kappa, small)))
        assert 1e-13 <= residual < 1e-10
        assert x_small == pytest.approx(x_eq, abs=1e-12)
        assert 1e-3 * c_small == pytest.approx(c_eq, abs=1e-12)


@pytest.mark.parametrize("kappa", [5.75, 6.75, 9.75, 20.0])
def test_past_the_reversing_limit_newtons_last_iterate_is_not_taken_for_a_turn(kappa):
    # Newton wanders there; after its 50 steps the residual is 0.92, 0.49, 0.64 and ~2
    # (measured): far from a steady turn, so refused whatever it is.
    with pytest.raises(ValueError, match=r"^no steady reversing turn found"):
        lq.equilibrium(kappa, GEOM)


def test_a_refused_curvature_costs_fifty_newton_steps(monkeypatch):
    calls = []
    rates = lq.rates

    def counted(*a, **k):
        calls.append(1)
        return rates(*a, **k)

    monkeypatch.setattr(lq, "rates", counted)
    with pytest.raises(ValueError):
        lq.equilibrium(10.0, GEOM)
    # Per step one residual and a central-difference Jacobian (2 x 4 unknowns), then the
    # final residual.
    assert len(calls) == 50 * (1 + 2 * 4) + 1


def test_each_scheduled_turn_is_continued_from_its_neighbour_nearer_the_line():
    # Continuation from the line: the middle turn from the straight chain, each other
    # from the turn beside it towards the line, to the bit (another start differs in
    # the last bits even where it stays on the same branch).
    for count, kmax in ((9, 3.0), (7, 2.0), (5, 2.5)):
        s = lq.schedule(GEOM, LqDesign(curvatures=count), kmax)
        grid, mid = np.linspace(-kmax, kmax, count), count // 2
        want = {mid: lq.equilibrium(float(grid[mid]), GEOM)}
        for i in (*range(mid + 1, count), *range(mid - 1, -1, -1)):
            want[i] = lq.equilibrium(float(grid[i]), GEOM, want[i - 1 if i > mid else i + 1])
        assert np.array_equal(s.x_eq, np.array([want[i][0] for i in range(count)]))
        assert np.array_equal(s.c_eq, np.array([want[i][1] for i in range(count)]))


def test_the_uav_holds_its_shape_above_the_ground_under_the_poi(sched):
    """Reversing, the formation's z_f is the ground under the PoI (poi_z, not the
    tractor's z0): raising that ground and the UAV by the same height leaves the shape
    error and the UAV's reference as on the flat floor."""
    _p, cfg = config_lq()
    flat = steady_state(1 / R, sched)
    lift = 0.375
    raised = dataclasses.replace(
        flat, marv=dataclasses.replace(flat.marv, poi_z=lift, z0=0.9),
        uav=dataclasses.replace(flat.uav, pos=flat.uav.pos + [0.0, 0.0, lift]))
    a = lq.reverse_step(flat, ControllerMemory(), cfg, sched)
    b = lq.reverse_step(raised, ControllerMemory(), cfg, sched)
    assert b.q[2] == lift and b.q_desired[2] == lift
    assert np.abs(a.q_tilde[3:]).max() > 0.1  # the UAV is off its shape: the law acts
    np.testing.assert_allclose(b.q_tilde, a.q_tilde, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.uav_velocity_ref, a.uav_velocity_ref, rtol=0, atol=1e-12)
