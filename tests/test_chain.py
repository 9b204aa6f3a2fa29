"""MARV chain kinematics: eqs. (1)-(5) corrected, (17)-(19), and the ideal backend."""

import math

import numpy as np
import pytest

from marv_mujoco.backends import KinematicBackend
from marv_mujoco.controllers import chain
from marv_mujoco.controllers.params import BebopModel, MarvGeometry, PioneerModel
from marv_mujoco.controllers.state import Commands

from .conftest import drive_and_measure_slip


def geometry(n, rng):
    return MarvGeometry(tuple(rng.uniform(0.1, 0.5, n)), tuple(rng.uniform(0.2, 0.8, n)),
                        float(rng.uniform(0.05, 0.4)))


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_transmissions_are_exact_inverses(n):
    rng = np.random.default_rng(n)
    for _ in range(50):
        geom = geometry(n, rng)
        gamma = rng.uniform(-1.5, 1.5, n)
        u0, w0 = rng.uniform(-1, 1, 2)
        u, w = chain.forward_transmission(u0, w0, gamma, geom)
        ub, wb = chain.inverse_transmission(u[-1], w[-1], gamma, geom)
        np.testing.assert_allclose(ub, u, rtol=0, atol=1e-12)
        np.testing.assert_allclose(wb, w, rtol=0, atol=1e-12)


def test_printed_eq5_is_the_inverse_without_the_division():
    # Erratum 1: the printed second row is L_{i-1,0} w_{i-1}.
    geom = MarvGeometry((0.3,), (0.455,), 0.2)
    g = np.array([0.4])
    u, w = chain.inverse_transmission(-0.15, 0.2, g, geom)
    printed = math.sin(0.4) * -0.15 - 0.455 * math.cos(0.4) * 0.2
    assert w[0] == pytest.approx(printed / 0.3, abs=1e-15)


def _max_coord_deriv(state, u0, w0, geom):
    """Each axle integrated on its own: x_i' = u_i cos psi_i, y_i' = u_i sin psi_i."""
    n = geom.n_trailers
    psi = state[2 * n + 2:]
    u, w = chain.forward_transmission(u0, w0, chain.hitch_angles(psi), geom)
    return np.concatenate([u * np.cos(psi), u * np.sin(psi), w])


@pytest.mark.parametrize("n", [1, 2, 3])
def test_integrated_chain_keeps_hitch_geometry_and_no_side_slip(n):
    rng = np.random.default_rng(10 + n)
    geom = geometry(n, rng)
    psi = np.cumsum(np.concatenate([[0.3], -rng.uniform(-0.3, 0.3, n)]))
    axles = chain.axle_positions(0.0, 0.0, psi, geom)
    s = np.concatenate([axles[:, 0], axles[:, 1], psi])
    dt = 0.002
    worst = 0.0
    for k in range(20000):  # 40 s of reversing with a varying turn
        t = k * dt
        u0, w0 = -0.15, 0.25 * math.sin(0.3 * t)
        def f(z, u0=u0, w0=w0):
            return _max_coord_deriv(z, u0, w0, geom)
        k1 = f(s)
        k2 = f(s + dt / 2 * k1)
        k3 = f(s + dt / 2 * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if k % 100 == 0:
            x, y, ps = s[: n + 1], s[n + 1: 2 * n + 2], s[2 * n + 2:]
            ref = chain.axle_positions(x[0], y[0], ps, geom)
            worst = max(worst, float(np.max(np.hypot(ref[:, 0] - x, ref[:, 1] - y))))
    assert worst < 1e-6, f"hitch geometry drifted by {worst:.2e} m"
    assert np.max(np.abs(chain.hitch_angles(s[2 * n + 2:]))) > 0.1  # it really turned


def test_backend_axles_never_slip_sideways():
    geom = MarvGeometry()
    be = KinematicBackend(geom, PioneerModel(), BebopModel(), (0, 0, 0), (0.2, -0.1),
                          (0, 0, 1), 0.0, dt=0.001)
    forward, lateral = drive_and_measure_slip(be, geom)
    assert forward > 0.05
    assert lateral < 1e-4, lateral


def test_poi_inverse_kinematics_moves_the_poi_at_the_asked_velocity():
    """Eqs. (17)-(19) against a finite difference of eq. (1) along the resulting motion."""
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(200):
        vx, vy, psi, b = *rng.uniform(-1, 1, 2), rng.uniform(-4, 4), rng.uniform(0.05, 1)
        u, w = chain.poi_inverse_kinematics(vx, vy, psi, b)
        def p(t, u=u, w=w, psi=psi, b=b):  # the last axle moves along psi at u, turning at w
            return np.array(chain.poi_position(u * t * math.cos(psi), u * t * math.sin(psi),
                                               psi + w * t, b))
        np.testing.assert_allclose((p(h) - p(-h)) / (2 * h), (vx, vy), rtol=0, atol=1e-7)


def test_poi_velocity_is_the_exact_inverse_and_matches_a_finite_difference():
    rng = np.random.default_rng(4)
    h = 1e-6
    for _ in range(200):
        u, w, psi, b = *rng.uniform(-1, 1, 2), rng.uniform(-4, 4), rng.uniform(0.05, 1)
        v = chain.poi_velocity(u, w, psi, b)
        np.testing.assert_allclose(chain.poi_inverse_kinematics(*v, psi, b), (u, w),
                                   rtol=0, atol=1e-12)
        def p(t, u=u, w=w, psi=psi, b=b):
            return np.array(chain.poi_position(u * t * math.cos(psi), u * t * math.sin(psi),
                                               psi + w * t, b))
        np.testing.assert_allclose((p(h) - p(-h)) / (2 * h), v, rtol=0, atol=1e-7)


def test_steady_turn_matches_simulated_chain():
    """The analytic steady-state hitch angles equal those of a long simulated turn."""
    geom = MarvGeometry()
    kappa = 0.5
    be = KinematicBackend(geom, PioneerModel(), BebopModel(), (0, 0, 0), (0, 0), (0, 0, 1), 0.0)
    for _ in range(600):
        st = be.observe()
        g = chain.hitch_angles(st.marv.psi)
        u, w = chain.inverse_transmission(-0.15, -0.15 * kappa, g, geom)
        # Drive the tractor with the exact inverse of eq. (6) at steady state.
        t1, t2, t3, t4, t5, t6 = PioneerModel().theta
        cmd = (t4 * u[0] - t3 * w[0] ** 2, t5 * u[0] * w[0] + t6 * w[0])
        be.advance(Commands(np.array(cmd), np.zeros(4)), 0.1)
    g = np.abs(chain.hitch_angles(be.observe().marv.psi))
    np.testing.assert_allclose(g, chain.steady_state_gammas(kappa, geom), atol=2e-3)


def test_curvature_limit_inverts_steady_state():
    geom = MarvGeometry()
    for lim in np.radians([10, 35, 60, 80]):
        k = chain.curvature_for_gamma_limit(lim, geom)
        assert np.max(chain.steady_state_gammas(k, geom)) == pytest.approx(lim, abs=1e-6)


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_headings_invert_hitch_angles(n):
    rng = np.random.default_rng(20 + n)
    for _ in range(50):
        psi = rng.uniform(-3, 3, n + 1)
        gamma = chain.hitch_angles(psi)
        back = chain.headings(psi[0], gamma)
        # Equal up to whole turns of each heading, which hitch_angles wraps away.
        np.testing.assert_allclose(chain.hitch_angles(back), gamma, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.cos(back - psi), 1.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 4])
def test_place_by_poi_inverts_axles_and_poi(n):
    rng = np.random.default_rng(30 + n)
    for _ in range(50):
        geom = geometry(n, rng)
        poi, psi_n, gamma = rng.uniform(-5, 5, 2), rng.uniform(-3, 3), rng.uniform(-1.4, 1.4, n)
        tractor, psi = chain.place_by_poi(poi, psi_n, gamma, geom)
        assert psi[-1] == psi_n
        np.testing.assert_allclose(chain.hitch_angles(psi), gamma, rtol=0, atol=1e-12)
        np.testing.assert_allclose(chain.poi_of(*tractor, psi, geom), poi, rtol=0, atol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_centre_line_segments_have_the_chain_lengths(n):
    rng = np.random.default_rng(40 + n)
    geom = geometry(n, rng)
    psi = rng.uniform(-3, 3, (7, n + 1))  # a batch of 7 poses
    axles = np.stack([chain.axle_positions(*rng.uniform(-2, 2, 2), p, geom) for p in psi])
    line = chain.centre_line(axles, psi, geom)
    assert line.shape == (7, 2 * n + 2, 2)
    seg = np.linalg.norm(np.diff(line, axis=1), axis=2)
    want = [v for lp, li in zip(geom.hitch_offsets, geom.trailer_lengths, strict=True)
            for v in (lp, li)] + [geom.poi_offset]
    np.testing.assert_allclose(seg, np.tile(want, (7, 1)), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(line[:, 0::2][:, :n + 1], axles)
    for k in range(7):  # one pose at a time gives the same, bit for bit
        np.testing.assert_array_equal(chain.centre_line(axles[k], psi[k], geom), line[k])
        np.testing.assert_allclose(line[k, -1], chain.poi_of(*axles[k, 0], psi[k], geom),
                                   rtol=0, atol=1e-12)


def test_polyline_distance_is_the_distance_to_the_nearest_segment():
    line = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]])
    cases = {(1.0, 0.5): 0.5, (-3.0, 4.0): 5.0, (3.0, 0.5): 1.0, (2.5, 2.0): math.hypot(0.5, 1),
             (1.0, 0.0): 0.0, (1.9, 0.6): 0.1}
    for p, d in cases.items():
        assert chain.polyline_distance(line, p) == pytest.approx(d, abs=1e-12)
    batch = np.stack([line, line + [0.0, 1.0]])
    np.testing.assert_allclose(chain.polyline_distance(batch, (1.0, 0.2)), [0.2, 0.8])


def test_backend_state_that_overflows_raises_diverged():
    """Commands no actuator can take (the runner's channel clamps them) overflow the RK4 state."""
    from marv_mujoco.backends import BackendDivergedError
    be = KinematicBackend(MarvGeometry(), PioneerModel(), BebopModel(), (0, 0, 0), (0.1, 0.0),
                          (0, 0, 1), 0.0)
    with pytest.raises(BackendDivergedError, match="overflow|non-finite"):
        for _ in range(50):
            be.advance(Commands(np.array([1e300, 1e300]), np.full(4, 1e300)), 0.1)


def test_footprint_distance_is_the_distance_to_each_rotated_rectangle():
    """Rectangles from `rear` to `front` along the heading, +-half_width across it."""
    axles = [(1.0, 2.0), (-1.0, 0.5)]
    psi = [math.pi / 2, math.pi]  # the first faces +y, the second -x
    fps = [(-0.2, 0.4, 0.1), (-0.3, 0.1, 0.25)]
    cases = {
        (1.0, 2.1): [0.0, None],  # inside the first
        (1.0, 2.7): [0.3, None],  # 0.3 beyond its front
        (1.0, 1.6): [0.2, None],  # 0.2 behind its rear
        (1.35, 2.0): [0.25, None],  # beside it
        (1.3, 2.8): [math.hypot(0.2, 0.4), None],  # off a corner
        (-1.05, 0.5): [None, 0.0],  # inside the second (0.05 ahead of its axle, along -x)
        (-1.2, 0.5): [None, 0.1],  # 0.1 beyond its front, which is at x = -1.1
        (-0.5, 0.5): [None, 0.2],  # 0.2 behind its rear, which is at x = -0.7
        (-1.0, 1.0): [None, 0.25],  # beside it
    }
    for point, want in cases.items():
        got = chain.footprint_distances(axles, psi, fps, point)
        assert got.shape == (2,)
        for g, w in zip(got, want, strict=True):
            if w is not None:
                assert g == pytest.approx(w, abs=1e-12), (point, got)


def test_transmission_needs_one_hitch_angle_per_trailer():
    geom = MarvGeometry()
    with pytest.raises(ValueError):
        chain.forward_transmission(0.1, 0.0, [0.0], geom)
    with pytest.raises(ValueError):
        chain.forward_transmission(0.1, 0.0, [0.0, 0.0, 0.0], geom)


@pytest.mark.parametrize("kappa", [0.3, 1.2, 2.5])
def test_steady_state_gammas_turn_every_element_at_one_rate(kappa):
    """Unequal lengths, tight turns: with those hitch angles every heading rate is equal,
    and the last axle runs on the asked curvature."""
    geom = MarvGeometry((0.3, 0.15, 0.4), (0.5, 0.25, 0.35), 0.2)
    g = chain.steady_state_gammas(kappa, geom)
    # Reversing with w_N / u_N = kappa: the chain folds the same way at every hitch.
    u, w = chain.inverse_transmission(-0.2, -0.2 * kappa, g, geom)
    np.testing.assert_allclose(w, w[-1], rtol=1e-12, atol=0)
    assert abs(w[-1] / u[-1]) == pytest.approx(kappa, rel=1e-12)


def test_batch_hitch_angles_wrap_as_the_single_ones():
    rng = np.random.default_rng(2)
    psi = rng.uniform(-12, 12, (500, 3))
    np.testing.assert_array_equal(chain.hitch_angles_batch(psi.copy()),
                                  [chain.hitch_angles(p) for p in psi])
