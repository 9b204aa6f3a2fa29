"""Potential, Jacobian and NSB law, eqs. (20)-(25), and the designed repair."""

import math

import numpy as np
import pytest

from marv_mujoco.controllers import avoidance as av
from marv_mujoco.controllers.params import AvoidanceDesign, Obstacle, PotentialParams

P = PotentialParams()
D = AvoidanceDesign()
OBS = Obstacle(0.5, -0.3, 0.15)
R_D = P.a_obs * math.sqrt(-math.log(P.U_d))  # radius of U = U_d for n = 2


def test_potential_is_the_corrected_eq20():
    assert av.potential(OBS.x, OBS.y, OBS, P) == 1.0
    x, y = OBS.x + 0.2, OBS.y - 0.1
    assert av.potential(x, y, OBS, P) == pytest.approx(math.exp(-(0.2 / 0.3) ** 2 - (0.1 / 0.3) ** 2))
    assert av.potential(OBS.x + R_D, OBS.y, OBS, P) == pytest.approx(P.U_d)


@pytest.mark.parametrize("n", [2, 4, 6])
def test_jacobian_matches_finite_differences(n):
    p = PotentialParams(n=n, a_obs=0.3, b_obs=0.45)
    rng = np.random.default_rng(n)
    h = 1e-7
    for _ in range(100):
        x, y = OBS.x + rng.uniform(-0.8, 0.8), OBS.y + rng.uniform(-0.8, 0.8)
        fd = [(av.potential(x + h, y, OBS, p) - av.potential(x - h, y, OBS, p)) / (2 * h),
              (av.potential(x, y + h, OBS, p) - av.potential(x, y - h, OBS, p)) / (2 * h)]
        np.testing.assert_allclose(av.potential_jacobian(x, y, OBS, p), fd, atol=1e-7)


def grid_inside():
    for r in np.linspace(0.25, R_D * 0.999, 6):
        for th in np.linspace(0, 2 * math.pi, 13)[:-1]:
            for vth in np.linspace(0, 2 * math.pi, 9)[:-1]:
                yield (OBS.x + r * math.cos(th), OBS.y + r * math.sin(th),
                       0.2 * np.array([math.cos(vth), math.sin(vth)]))


def test_primary_task_holds_where_active():
    """J V = K_obs U~ wherever U >= U_d, for every secondary velocity."""
    for x, y, v in grid_inside():
        res = av.nsb_avoid(x, y, v, (OBS,), P, D, v_min=0.15)
        J = av.potential_jacobian(x, y, OBS, P)
        U = av.potential(x, y, OBS, P)
        assert res.weight == 1.0
        assert J @ res.velocity == pytest.approx(P.K_obs * (P.U_d - U), rel=1e-9, abs=1e-12)


def test_secondary_is_projected_on_the_null_space():
    rng = np.random.default_rng(4)
    for x, y, _v in grid_inside():
        J = av.potential_jacobian(x, y, OBS, P)
        N = av.null_space_projector(J)
        v = rng.normal(size=2)
        assert J @ (N @ v) == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(N @ N, N, atol=1e-12)  # a projector


def test_law_matches_eq23_with_zero_secondary():
    x, y = OBS.x + 0.3, OBS.y + 0.1
    J = av.potential_jacobian(x, y, OBS, P)
    U = av.potential(x, y, OBS, P)
    np.testing.assert_allclose(av.avoidance_law(J, U, P), J / (J @ J) * P.K_obs * (P.U_d - U))


def test_local_minimum_is_escaped():
    """Path velocity straight at the obstacle: the printed law gives V = 0 on U = U_d."""
    x, y = OBS.x - R_D, OBS.y
    v = np.array([0.15, 0.0])  # collinear with grad U
    J = av.potential_jacobian(x, y, OBS, P)
    printed = av.null_space_projector(J) @ v  # + J^+ K (U_d - U) = 0 on the level set
    assert np.linalg.norm(printed) < 1e-12
    res = av.nsb_avoid(x, y, v, (OBS,), P, D, v_min=0.15)
    assert np.linalg.norm(res.velocity) == pytest.approx(0.15, rel=1e-6)
    assert abs(J @ res.velocity) < 1e-9  # slides along the level set


def test_velocity_is_continuous_across_the_activation_band():
    """No jump in V as the PoI crosses U_on and U_d (the 'activation discontinuity')."""
    v = np.array([0.12, 0.09])
    rs = np.linspace(1.3 * R_D, 0.8 * R_D, 4001)
    V = np.array([av.nsb_avoid(OBS.x - r, OBS.y + 0.05, v, (OBS,), P, D, 0.15).velocity
                  for r in rs])
    jumps = np.linalg.norm(np.diff(V, axis=0), axis=1)
    step = abs(rs[1] - rs[0])
    assert jumps.max() < 50 * step  # Lipschitz-like bound, no O(0.1 m/s) jump
    w = [av.activation_weight(av.potential(OBS.x - r, OBS.y, OBS, P), P, D) for r in rs]
    assert w[0] == 0.0 and w[-1] == 1.0 and np.all(np.diff(w) >= 0)


def test_never_pulls_towards_the_obstacle_outside_the_region():
    rng = np.random.default_rng(5)
    for _ in range(300):
        r = rng.uniform(R_D, 1.5 * R_D)
        th = rng.uniform(0, 2 * math.pi)
        x, y = OBS.x + r * math.cos(th), OBS.y + r * math.sin(th)
        v = rng.normal(scale=0.2, size=2)
        J = av.potential_jacobian(x, y, OBS, P)
        res = av.nsb_avoid(x, y, v, (OBS,), P, D, 0.0)
        assert J @ res.velocity <= max(J @ v, 0.0) + 1e-12


def test_side_is_kept_until_released():
    x, y = OBS.x - R_D, OBS.y + 0.01
    v = np.array([0.15, 0.0])
    first = av.nsb_avoid(x, y, v, (OBS,), P, D, 0.15)
    mirrored = av.nsb_avoid(x, y - 0.02, v, (OBS,), P, D, 0.15, first.side, first.dominant)
    assert mirrored.side == first.side
    far = av.nsb_avoid(OBS.x - 2.0, OBS.y, v, (OBS,), P, D, 0.15, first.side, first.dominant)
    assert far.side == 0 and far.weight == 0.0


@pytest.mark.parametrize("n,a,b,U_d", [(2, 0.3, 0.3, 0.01), (4, 0.5, 0.5, 0.05), (2, 0.2, 0.2, 1e-4)])
def test_influence_radius_is_the_U_d_level_set(n, a, b, U_d):
    from marv_mujoco.controllers.avoidance import influence_radius, potential
    p = PotentialParams(n=n, a_obs=a, b_obs=b, U_d=U_d)
    o = Obstacle(0.4, -0.7, 0.1)
    r = influence_radius(p)
    assert potential(o.x + r, o.y, o, p) == pytest.approx(U_d, rel=1e-12)
    assert potential(o.x, o.y - r, o, p) == pytest.approx(U_d, rel=1e-12)
    assert potential(o.x + 0.99 * r, o.y, o, p) > U_d > potential(o.x + 1.01 * r, o.y, o, p)


def test_activation_weight_ends_exactly_at_the_band_edges():
    """sigma -> 1 just below U_d and -> 0 just above U_on, as a C1 smoothstep in log U."""
    u_on = P.U_d / D.onset_ratio
    for eps in (1e-3, 1e-6):
        below = av.activation_weight(P.U_d * (1 - eps), P, D)
        above = av.activation_weight(u_on * (1 + eps), P, D)
        # z = 1 - eps' near U_d, with eps' = -ln(1 - eps) / ln(onset_ratio): 1 - 3 eps'^2.
        z = -math.log(1 - eps) / math.log(D.onset_ratio)
        assert below == pytest.approx(1 - 3 * z * z + 2 * z ** 3, rel=1e-9)
        zz = math.log(1 + eps) / math.log(D.onset_ratio)
        assert above == pytest.approx(3 * zz * zz - 2 * zz ** 3, rel=1e-9)
    assert av.activation_weight(P.U_d, P, D) == 1.0
    assert av.activation_weight(u_on, P, D) == 0.0


def test_activation_weight_is_lipschitz_in_log_u_with_the_smoothsteps_constant():
    """|d sigma / d ln U| <= 1.5 / ln(onset_ratio): the smoothstep's slope, 6 z (1 - z) <= 1.5."""
    u_on = P.U_d / D.onset_ratio
    lnu = np.linspace(math.log(u_on) - 0.5, math.log(P.U_d) + 0.5, 20001)
    s = np.array([av.activation_weight(math.exp(v), P, D) for v in lnu])
    slope = np.abs(np.diff(s)) / np.diff(lnu)
    assert slope.max() <= 1.5 / math.log(D.onset_ratio) * (1 + 1e-6)
    assert slope.max() >= 1.5 / math.log(D.onset_ratio) * 0.999  # and reaches it mid-band


@pytest.mark.parametrize("vt_sign", [1, -1])
def test_the_committed_side_is_the_sign_of_the_paths_tangential_component(vt_sign):
    """On entry the side is +1 (counter-clockwise about the obstacle) when the path velocity
    has a positive component along tau = (-dU/dy, dU/dx)/|grad U|, else -1."""
    for th in np.linspace(0, 2 * math.pi, 13)[:-1]:
        x, y = OBS.x + 0.8 * R_D * math.cos(th), OBS.y + 0.8 * R_D * math.sin(th)
        J = av.potential_jacobian(x, y, OBS, P)
        tau = np.array([-J[1], J[0]]) / np.linalg.norm(J)
        v = vt_sign * 0.1 * tau - 0.05 * J / np.linalg.norm(J)
        assert av.nsb_avoid(x, y, v, (OBS,), P, D, 0.15).side == vt_sign


def test_without_obstacles_the_path_velocity_passes_unchanged():
    res = av.nsb_avoid(0.3, 0.2, [1, -2], (), P, D, 0.15, prev_side=1, prev_dominant=0)
    assert res.velocity.dtype == np.float64 and res.velocity.tolist() == [1.0, -2.0]
    assert res.U.shape == (0,) and (res.weight, res.dominant, res.side) == (0.0, -1, 0)


def test_outside_the_band_nothing_is_committed():
    """Below U_d / onset_ratio sigma = 0: the velocity passes and no side is chosen."""
    x = OBS.x + 1.25 * R_D  # U below the onset, above the release level
    assert P.U_d / D.release_ratio < av.potential(x, OBS.y, OBS, P) < P.U_d / D.onset_ratio
    res = av.nsb_avoid(x, OBS.y, [0, 1], (OBS,), P, D, 0.15)
    assert res.velocity.dtype == np.float64 and res.velocity.tolist() == [0.0, 1.0]
    assert (res.weight, res.dominant, res.side) == (0.0, 0, 0)


def test_a_side_committed_for_another_obstacle_is_not_inherited():
    other = Obstacle(OBS.x + 3.0, OBS.y, 0.15)
    x, y = OBS.x - 0.8 * R_D, OBS.y
    J = av.potential_jacobian(x, y, OBS, P)
    tau = np.array([-J[1], J[0]]) / np.linalg.norm(J)
    v = -0.1 * tau  # the rule alone gives -1
    res = av.nsb_avoid(x, y, v, (OBS, other), P, D, 0.15, prev_side=1, prev_dominant=1)
    assert (res.dominant, res.side) == (0, -1)
    kept = av.nsb_avoid(x, y, v, (OBS, other), P, D, 0.15, prev_side=1, prev_dominant=0)
    assert kept.side == 1


def test_a_tie_in_the_tangential_component_goes_counter_clockwise():
    x, y = OBS.x - 0.8 * R_D, OBS.y
    assert av.nsb_avoid(x, y, np.zeros(2), (OBS,), P, D, 0.15).side == 1


def test_the_dominant_obstacle_is_numpys_argmax_ties_to_the_first():
    rng = np.random.default_rng(8)
    for _ in range(500):
        obs = tuple(Obstacle(float(x), float(y), 0.15) for x, y in rng.uniform(-1, 1, (3, 2)))
        if rng.random() < 0.3:  # a tie: the same obstacle twice
            obs = (obs[1], obs[0], obs[1])
        x, y = rng.uniform(-1, 1, 2).tolist()
        res = av.nsb_avoid(x, y, np.array([0.1, 0.0]), obs, P, D, 0.05)
        assert res.dominant == int(np.argmax(res.U))
    nan = av.nsb_avoid(math.nan, 0.0, np.array([0.1, 0.0]), obs, P, D, 0.05)
    assert nan.dominant == 0 and np.isnan(nan.U).all()
