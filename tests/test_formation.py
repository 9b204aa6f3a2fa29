"""Formation transforms, eq. (13), and the formation law, eq. (9)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from marv_mujoco.controllers import formation


def random_q(rng):
    return np.array([*rng.uniform(-5, 5, 3), rng.uniform(0.2, 3), rng.uniform(-math.pi, math.pi),
                     rng.uniform(-1.4, 1.4)])


def test_inverse_jacobian_matches_central_differences():
    rng = np.random.default_rng(0)
    h = 1e-6
    for _ in range(100):
        q = random_q(rng)
        fd = np.empty((6, 6))
        for j in range(6):
            e = np.zeros(6)
            e[j] = h
            fd[:, j] = (formation.inverse_transform(q + e) - formation.inverse_transform(q - e)) / (2 * h)
        np.testing.assert_allclose(formation.inverse_jacobian(q), fd, atol=1e-8)


def test_forward_and_inverse_transforms_round_trip():
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = random_q(rng)
        back = formation.forward_transform(formation.inverse_transform(q))
        np.testing.assert_allclose(back[:4], q[:4], atol=1e-12)
        assert formation.wrap_angle(back[4] - q[4]) == pytest.approx(0, abs=1e-12)
        assert back[5] == pytest.approx(q[5], abs=1e-12)


def test_formation_law_is_saturated_and_reduces_error():
    rng = np.random.default_rng(2)
    K1 = np.array([1, 1, 1, 2, 2, 2.0])
    K2 = np.array([1, 1, 1, 2, 2, 2.0])
    for _ in range(100):
        qt = rng.uniform(-50, 50, 6)
        qd = rng.uniform(-1, 1, 6)
        r = formation.formation_law(qt, qd, K1, K2)
        assert np.all(np.abs(r - qd) <= K1)
        assert np.all(np.sign(r - qd) == np.sign(qt))


def test_body_world_rotation_round_trip():
    v = np.array([0.3, -0.2, 0.1, 0.4])
    for yaw in np.linspace(-4, 4, 9):
        np.testing.assert_allclose(formation.body_to_world_yaw(formation.world_to_body_yaw(v, yaw), yaw), v, atol=1e-14)


def test_desired_formation_faces_the_direction_of_travel():
    """q_d of eq. (10): on the path point, azimuth along the travel (phi + pi reversing)."""
    shape = SimpleNamespace(rho=1.5, alpha_offset=0.25, beta=0.7)
    back = formation.desired_formation(1.0, -2.0, 0.5, -0.15, shape)
    assert back.tolist() == [1.0, -2.0, 0.0, 1.5, 0.5 + math.pi + 0.25, 0.7]
    assert formation.desired_formation(1.0, -2.0, 0.5, 0.15, shape)[4] == 0.75
    assert formation.desired_formation(1.0, -2.0, 0.5, 0.0, shape)[4] == 0.75  # not reversing


def test_shape_jacobian_is_the_inverse_jacobians_uav_block_and_maps_alike():
    rng = np.random.default_rng(5)
    for _ in range(500):
        q = np.array([*rng.normal(size=3), rng.uniform(0.1, 3.0),
                      *rng.uniform(-3.0, 3.0, 2)])
        rate = rng.normal(size=6)
        block = formation.shape_jacobian(q)
        full = formation.inverse_jacobian(q)
        assert block.tobytes() == np.ascontiguousarray(full[3:, 3:]).tobytes()
        assert (block @ rate[3:]).tobytes() == (full[3:, 3:] @ rate[3:]).tobytes()


def test_the_errors_rate_follows_the_path_point_and_the_default_ground_is_the_floor():
    """q_d_dot of eq. (10): (V cos phi, V sin phi, 0, 0, kappa V, 0); q~ = q_d - q wrapped."""
    shape = SimpleNamespace(rho=1.5, alpha_offset=0.25, beta=0.7)
    point = SimpleNamespace(x=1.0, y=-2.0, phi=0.5, kappa=0.5)
    V = -0.15
    q_d, qd_dot, q, q_t = formation.errors(point, V, 1.25, -2.0, (1.25, -0.5, 1.0), shape)
    np.testing.assert_array_equal(
        qd_dot, [V * math.cos(0.5), V * math.sin(0.5), 0.0, 0.0, 0.5 * V, 0.0])
    assert q_d[2] == q[2] == 0.0
    np.testing.assert_allclose(q, formation.forward_transform([1.25, -2.0, 0.0, 1.25, -0.5, 1.0]),
                               rtol=0, atol=0)
    want = q_d - q
    want[4:] = (want[4:] + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(q_t, want, rtol=0, atol=1e-15)
    raised = formation.errors(point, V, 1.25, -2.0, (1.25, -0.5, 1.3), shape, z_f=0.3)
    assert raised[0][2] == raised[2][2] == 0.3
    np.testing.assert_allclose(raised[3], q_t, rtol=0, atol=1e-12)
