"""Property-based tests of the controller stack (hypothesis).

For random finite states inside the vehicles' envelope -- hitch angles within
+-90 deg, Pioneer and Bebop speeds within their ranges, positions within a few
metres, 1..5 trailers of positive lengths -- every output of ``step`` and of
its sub-laws is finite, each saturation holds with its exact bound, and the
forward/inverse transforms round-trip.

Examples are derandomized (fixed, no example database), so a CI run is
reproducible; each property runs a few seconds at most.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from marv_mujoco.controllers import (
    ControllerConfig,
    ControllerMemory,
    ControllerParams,
    MarvState,
    Obstacle,
    SystemState,
    UavState,
    chain,
    formation,
    gain_adjust,
    step,
)
from marv_mujoco.controllers import avoidance as av
from marv_mujoco.controllers.params import (
    Ablation,
    AvoidanceDesign,
    GainAdjustment,
    MarvGeometry,
    PotentialParams,
)
from marv_mujoco.controllers.paths import CirclePath, LinePath, desired_velocity
from marv_mujoco.models import robots

PROPERTY = settings(max_examples=200, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])

# The envelope. Pioneer 3-DX: 1.2 m/s, 300 deg/s; Bebop 2: a few m/s in formation.
U_MAX, W_MAX = 1.2, math.radians(300.0)
UAV_V_MAX, RATE_MAX = 5.0, 3.0
HITCH_MAX = math.pi / 2
REL = 1e-12  # floating-point slack on an exact bound, relative


def reals(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def vec(n, lo, hi):
    return st.lists(reals(lo, hi), min_size=n, max_size=n).map(np.array)


@st.composite
def geometries(draw, n=None):
    n = draw(st.integers(1, 5)) if n is None else n
    lengths = st.lists(reals(0.05, 1.0), min_size=n, max_size=n).map(tuple)
    return MarvGeometry(draw(lengths), draw(lengths), draw(reals(0.05, 0.5)))


@st.composite
def states(draw, n):
    """A measured state with n trailers, hitch angles within +-90 deg."""
    psi0 = draw(reals(-math.pi, math.pi))
    gamma = draw(vec(n, -HITCH_MAX, HITCH_MAX))
    psi = np.concatenate([[psi0], psi0 - np.cumsum(gamma)])
    marv = MarvState(draw(reals(-4, 4)), draw(reals(-4, 4)), psi, draw(reals(-U_MAX, U_MAX)),
                     draw(reals(-W_MAX, W_MAX)), draw(vec(n + 1, -RATE_MAX, RATE_MAX)))
    uav = UavState(np.array([draw(reals(-5, 5)), draw(reals(-5, 5)), draw(reals(0.0, 4.0))]),
                   draw(vec(3, -UAV_V_MAX, UAV_V_MAX)), draw(reals(-math.pi, math.pi)),
                   draw(reals(-RATE_MAX, RATE_MAX)))
    return SystemState(draw(reals(0, 200)), marv, uav)


@st.composite
def memories(draw, n_obstacles):
    """Any memory a previous step could have left (or the initial one)."""
    if not draw(st.booleans()):
        return ControllerMemory()
    return ControllerMemory(
        draw(st.none() | reals(-20, 20)), (draw(reals(-U_MAX, U_MAX)), draw(reals(-W_MAX, W_MAX))),
        draw(reals(-W_MAX, W_MAX)), tuple(draw(vec(4, -UAV_V_MAX, UAV_V_MAX)).tolist()),
        draw(st.sampled_from((-1, 0, 1))), draw(st.integers(-1, max(n_obstacles - 1, -1))), True)


@st.composite
def setups(draw):
    """(state, memory, cfg) for a random chain, path, obstacles and ablation."""
    geom = draw(geometries())
    speed = draw(reals(0.05, 0.5)) * draw(st.sampled_from((-1.0, 1.0)))
    elements = draw(st.sampled_from(("poi", "all")))
    params = ControllerParams(path_speed=speed, geometry=geom, ablation=Ablation(
        draw(st.booleans()), draw(st.booleans()), draw(st.booleans())),
        avoidance=AvoidanceDesign(elements=elements))
    path = draw(st.sampled_from((CirclePath(0.0, 0.0, 2.0), CirclePath(1.0, -1.0, 0.7),
                                 LinePath(0.0, 0.5, 0.3))))
    state = draw(states(geom.n_trailers))
    # Obstacles anywhere, or within 0.7 m of the PoI, so that avoidance acts often.
    axles = chain.axle_positions(state.marv.x0, state.marv.y0, state.marv.psi, geom)
    poi = chain.poi_position(*axles[-1], state.marv.psi[-1], geom.poi_offset)
    obstacles = []
    for _ in range(draw(st.integers(0, 3))):
        near = draw(st.booleans())
        cx, cy = poi if near else (0.0, 0.0)
        span = 0.7 if near else 4.0
        obstacles.append(Obstacle(cx + draw(reals(-span, span)), cy + draw(reals(-span, span)),
                                  0.15))
    cfg = ControllerConfig(params, path, tuple(obstacles), robots.chain_hull(geom.n_trailers))
    return state, draw(memories(len(obstacles))), cfg


def approx(v):
    return pytest.approx(v, rel=1e-9, abs=1e-12)


def all_finite(*values):
    return all(np.all(np.isfinite(np.asarray(v, float))) for v in values)


# --- the whole step ------------------------------------------------------------------

@PROPERTY
@given(setups())
@pytest.mark.slow
def test_step_outputs_are_finite_and_every_saturation_holds(setup):
    state, memory, cfg = setup
    P = cfg.params
    out = step(state, memory, cfg)
    m = out.memory
    event(f"avoidance active: {out.avoidance_active}")
    event(f"gain adjustment active: {out.gain_adjust_active}")
    assert all_finite(out.commands.tractor, out.commands.uav, out.q, out.q_desired, out.q_tilde,
                      out.desired_point, out.path_s, out.path_error, out.U, out.avoidance_weight,
                      out.gains, out.poi_velocity_ref, out.trailer_ref,
                      out.tractor_kinematic_ref, out.uav_velocity_ref,
                      m.path_s, m.kin_ref, m.w_last_ref, m.uav_ref)
    # Angle errors wrapped, avoidance weight and potentials in their ranges.
    assert np.all(np.abs(out.q_tilde[4:]) <= math.pi)
    assert 0.0 <= out.avoidance_weight <= 1.0
    assert out.avoidance_active == (out.avoidance_weight > 0.0)
    # The chain task acts only with elements = "all" (and avoidance on), sigma_c in [0, 1].
    event(f"chain task active: {out.chain_weight > 0.0}")
    assert 0.0 <= out.chain_weight <= 1.0
    if P.avoidance.elements == "poi" or not P.ablation.avoidance:
        assert out.chain_weight == 0.0
    assert np.all((out.U >= 0.0) & (out.U <= 1.0))
    # Eqs. (31)-(33) only ever divide the nominal gains by 1 + lambda |w| >= 1.
    nominal = np.array([*P.formation.K1f[:3], P.pioneer_gains.ku, P.pioneer_gains.kw])
    assert np.all((out.gains > 0.0) & (out.gains <= nominal))
    if not out.gain_adjust_active:
        np.testing.assert_array_equal(out.gains, nominal)
    # Soft limit of the last trailer's yaw rate: |w_N| < kappa_max max(|u_N|, |V_e|).
    u_n, w_n = out.trailer_ref
    assert abs(w_n) <= cfg.curvature_limit * max(abs(u_n), abs(P.path_speed)) * (1 + REL)
    # Without avoidance the PoI reference is the capped formation law: |V| <= ratio |V_e|.
    if not (P.ablation.avoidance and cfg.obstacles):
        cap = P.avoidance.max_speed_ratio * abs(P.path_speed)
        assert math.hypot(*out.poi_velocity_ref) <= cap * (1 + REL)
    # The tractor reference is eq. (5) inverted from the trailer's: forward gives it back.
    gamma = chain.hitch_angles(state.marv.psi)
    u, w = chain.forward_transmission(*out.tractor_kinematic_ref, gamma, P.geometry)
    scale = 1.0 + np.max(np.abs(out.trailer_ref))
    np.testing.assert_allclose([u[-1], w[-1]], out.trailer_ref, rtol=0, atol=1e-9 * scale)
    if not P.ablation.dynamic_compensation:
        np.testing.assert_array_equal(out.commands.tractor, out.tractor_kinematic_ref)
    # UAV shape terms, rows 4-6 of eq. (13): the columns of J^-1 are orthogonal
    # (e_rho, rho cos(beta) e_alpha, rho e_beta), and each rate is K_1f tanh(.)
    # (plus kappa V_e for alpha), so their sum has this exact bound.
    K1f = np.asarray(P.formation.K1f)
    rho, beta = out.q[3], out.q[5]
    kappa = cfg.path.at(out.path_s).kappa
    shape = out.uav_velocity_ref[:3] - np.array([*out.poi_velocity_ref, 0.0])
    bound = math.sqrt(K1f[3] ** 2 + (rho * math.cos(beta) * (abs(kappa * P.path_speed) + K1f[4]))
                      ** 2 + (rho * K1f[5]) ** 2)
    assert np.linalg.norm(shape) <= bound * (1 + REL) + 1e-12
    # Yaw towards the last trailer: the wrapped error times the gain, on the measured rate.
    err = math.remainder(float(state.marv.psi[-1]) - float(state.uav.yaw), 2 * math.pi)
    assert out.uav_velocity_ref[3] == pytest.approx(
        state.marv.psi_rate[-1] + P.uav.yaw_gain * err, rel=1e-12, abs=1e-12)


# --- sub-laws ------------------------------------------------------------------------

@PROPERTY
@given(vec(6, -1e6, 1e6), vec(6, -2, 2), vec(6, 0.01, 5), vec(6, 0.01, 5))
def test_formation_law_saturates_at_exactly_K1f(q_tilde, qd_dot, K1f, K2f):
    """Eq. (9): |q_ref_dot - q_d_dot| <= K_1f elementwise, with the sign of q~."""
    out = formation.formation_law(q_tilde, qd_dot, K1f, K2f)
    assert all_finite(out)
    feedback = out - qd_dot
    assert np.all(np.abs(feedback) <= K1f * (1 + REL))
    assert np.all(np.sign(feedback) * np.sign(q_tilde) >= 0)


@PROPERTY
@given(reals(-1e3, 1e3), reals(1e-3, 10), reals(-10, 10))
def test_gain_adjustment_never_raises_a_gain(w_last, lam, w0):
    p = GainAdjustment(lambda_K1f=lam, lambda_ku=lam, lambda_kw=lam)
    g = gain_adjust.adjust_gains(np.array([1.0, 2.0, 3.0]), 4.0, 5.0, w_last, w0, True, p)
    assert np.all(g.K1f_position <= [1.0, 2.0, 3.0]) and g.ku <= 4.0 and g.kw <= 5.0
    np.testing.assert_allclose(g.K1f_position * (1 + lam * abs(w_last)), [1.0, 2.0, 3.0],
                               rtol=1e-12)
    assert gain_adjust.adjust_gains(np.ones(3), 4.0, 5.0, w_last, w0, False, p).ku == 4.0


@PROPERTY
@given(reals(-4, 4), reals(-4, 4), vec(2, -1, 1), st.integers(1, 3), reals(0.0, 1.0),
       st.sampled_from((2, 4)), st.sampled_from((-1, 0, 1)))
def test_avoidance_is_finite_weight_bounded_and_exact_inside_the_level_set(
        x, y, v_sec, n_obs, spread, n, side):
    """Eq. (25): where sigma = 1 the primary task J V = K_obs (U_d - U) holds exactly."""
    p, d = PotentialParams(n=n), AvoidanceDesign()
    obstacles = tuple(Obstacle(x + spread * math.cos(k), y + 0.4 * spread * math.sin(k), 0.15)
                      for k in range(n_obs))
    r = av.nsb_avoid(x + 0.05, y - 0.03, v_sec, obstacles, p, d, 0.15, side, 0)
    assert all_finite(r.velocity, r.U, r.weight)
    assert 0.0 <= r.weight <= 1.0 and r.side in (-1, 0, 1)
    assert 0 <= r.dominant < n_obs
    event(f"sigma = 1: {r.weight == 1.0}")
    if r.weight == 1.0:
        o = obstacles[r.dominant]
        J = av.potential_jacobian(x + 0.05, y - 0.03, o, p)
        u = av.potential(x + 0.05, y - 0.03, o, p)
        if J @ J > 1e-6:
            assert float(J @ r.velocity) == approx(p.K_obs * min(p.U_d - u, 0.0))


@PROPERTY
@given(reals(-20, 0), reals(-20, 0), st.sampled_from((2, 4, 6)))
def test_activation_weight_is_monotone_from_0_to_1(log_u1, log_u2, n):
    """sigma(U) in [0, 1], 0 below U_d / onset_ratio, 1 from U_d up, non-decreasing."""
    p, d = PotentialParams(n=n), AvoidanceDesign()
    lo, hi = sorted((math.exp(log_u1), math.exp(log_u2)))
    s_lo, s_hi = av.activation_weight(lo, p, d), av.activation_weight(hi, p, d)
    assert 0.0 <= s_lo <= s_hi <= 1.0
    if hi <= p.U_d / d.onset_ratio:
        assert s_hi == 0.0
    if lo >= p.U_d:
        assert s_lo == 1.0


# --- round trips ---------------------------------------------------------------------

@PROPERTY
@given(geometries(), st.data())
def test_eq5_forward_and_inverse_transmission_round_trip(geom, data):
    n = geom.n_trailers
    gamma = data.draw(vec(n, -HITCH_MAX, HITCH_MAX))
    u0, w0 = data.draw(reals(-U_MAX, U_MAX)), data.draw(reals(-W_MAX, W_MAX))
    u, w = chain.forward_transmission(u0, w0, gamma, geom)
    assert all_finite(u, w)
    ub, wb = chain.inverse_transmission(u[-1], w[-1], gamma, geom)
    # Each step divides by a length >= 0.05 m: allow for that amplification.
    tol = 1e-12 * (1 + np.max(np.abs(np.concatenate([u, w])))) * 20.0 ** n
    np.testing.assert_allclose(ub, u, rtol=0, atol=tol)
    np.testing.assert_allclose(wb, w, rtol=0, atol=tol)
    # And the other way round: from the last trailer to the tractor and back.
    un, wn = data.draw(reals(-U_MAX, U_MAX)), data.draw(reals(-W_MAX, W_MAX))
    ui, wi = chain.inverse_transmission(un, wn, gamma, geom)
    uf, wf = chain.forward_transmission(ui[0], wi[0], gamma, geom)
    tol = 1e-12 * (1 + np.max(np.abs(np.concatenate([ui, wi])))) * 20.0 ** n
    np.testing.assert_allclose([uf[-1], wf[-1]], [un, wn], rtol=0, atol=tol)


@PROPERTY
@given(vec(2, -2, 2), reals(-math.pi, math.pi), reals(0.05, 0.5))
def test_poi_inverse_kinematics_round_trip(v, psi_n, b):
    """Eqs. (17)-(19) against their forward map: exact, the matrix has det -b."""
    u_n, w_n = chain.poi_inverse_kinematics(v[0], v[1], psi_n, b)
    # d/dt of eq. (1): the point b behind an axle moving at u_n and turning at w_n.
    c, s = math.cos(psi_n), math.sin(psi_n)
    forward = (u_n * c + b * w_n * s, u_n * s - b * w_n * c)
    np.testing.assert_allclose(forward, v, rtol=0, atol=1e-12)


@PROPERTY
@given(vec(3, -5, 5), vec(3, -5, 5))
def test_formation_forward_then_inverse_transform_is_identity(poi, uav):
    x = np.concatenate([poi, uav])
    q = formation.forward_transform(x)
    assert all_finite(q) and q[3] >= 0.0
    assert -math.pi <= q[4] <= math.pi and -math.pi / 2 <= q[5] <= math.pi / 2
    np.testing.assert_allclose(formation.inverse_transform(q), x, rtol=0, atol=1e-12 * 20)


@PROPERTY
@given(vec(3, -5, 5), reals(0.05, 5), reals(-math.pi * (1 - 1e-9), math.pi),
       reals(-85 * math.pi / 180, 85 * math.pi / 180))
def test_formation_inverse_then_forward_transform_is_identity(poi, rho, alpha, beta):
    """Away from beta = +-90 deg, where alpha is undefined (the scenario forbids |beta| >= 85)."""
    q = np.array([*poi, rho, alpha, beta])
    back = formation.forward_transform(formation.inverse_transform(q))
    np.testing.assert_allclose(back[:4], q[:4], rtol=0, atol=1e-12 * 20)
    np.testing.assert_allclose(formation.wrap_angle(back[4:] - q[4:]), 0.0, rtol=0,
                               atol=1e-12 * 20 / rho / math.cos(beta))


@PROPERTY
@given(vec(4, -UAV_V_MAX, UAV_V_MAX), reals(-10, 10))
def test_uav_body_world_rotation_round_trip(v, yaw):
    """Eq. (8)'s F and F^-1: inverses, and norm-preserving in the plane."""
    body = formation.world_to_body_yaw(v, yaw)
    np.testing.assert_allclose(formation.body_to_world_yaw(body, yaw), v, rtol=0, atol=1e-12)
    assert math.hypot(*body[:2]) == approx(math.hypot(*v[:2]))


@PROPERTY
@given(st.sampled_from((CirclePath(0.0, 0.0, 2.0), LinePath(1.0, -2.0, 2.0))),
       reals(-30, 30), reals(-3, 3))
def test_path_desired_velocity_has_speed_V_e(path, s, speed):
    """Eq. (10): V = V_e (cos phi, sin phi), so |V| = |V_e| everywhere on the path."""
    vx, vy = desired_velocity(path.at(s), speed)
    assert math.hypot(vx, vy) == approx(abs(speed))
