"""Box obstacles: footprint geometry, the potential's gradient, contacts and parsing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from marv_mujoco.controllers import avoidance, footprints
from marv_mujoco.controllers.params import Obstacle, PotentialParams

BOX = Obstacle(1.0, -0.5, shape="box", size=(2.0, 0.6), yaw=0.4, height=0.5)


def _local(o, x, y):
    c, s = math.cos(o.yaw), math.sin(o.yaw)
    return c * (x - o.x) + s * (y - o.y), -s * (x - o.x) + c * (y - o.y)


@pytest.mark.parametrize("u, v, want", [(1.5, 0.0, 0.5), (0.0, 0.7, 0.4), (1.3, 0.7, 0.5),
                                        (0.0, 0.0, -0.3), (0.9, 0.1, -0.1)])
def test_point_gap_is_the_analytic_distance(u, v, want):
    """Face, corner, centre and inside points, in the box's own frame."""
    c, s = math.cos(BOX.yaw), math.sin(BOX.yaw)
    x, y = BOX.x + c * u - s * v, BOX.y + s * u + c * v
    assert float(footprints.point_gap(BOX, x, y)) == pytest.approx(want, abs=1e-12)
    dx, dy = footprints.box_offset(BOX, x, y)
    assert math.hypot(dx, dy) == pytest.approx(max(want, 0.0), abs=1e-12)


def test_corners_lie_on_the_box():
    for cx, cy in footprints.box_corners(BOX):
        u, v = _local(BOX, cx, cy)
        assert (abs(u), abs(v)) == pytest.approx((1.0, 0.3))


@pytest.mark.parametrize("n, a, b", [(2, 0.3, 0.3), (4, 0.3, 0.5), (2, 0.5, 0.25)])
def test_box_potential_gradient_matches_finite_differences(n, a, b):
    p = PotentialParams(n=n, a_obs=a, b_obs=b)
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(200):
        x, y = BOX.x + rng.uniform(-2, 2), BOX.y + rng.uniform(-2, 2)
        if float(footprints.point_gap(BOX, x, y)) <= 1e-3:
            continue
        J = avoidance.potential_jacobian(x, y, BOX, p)
        fd = [(avoidance.potential(x + h, y, BOX, p) - avoidance.potential(x - h, y, BOX, p))
              / (2 * h),
              (avoidance.potential(x, y + h, BOX, p) - avoidance.potential(x, y - h, BOX, p))
              / (2 * h)]
        assert J == pytest.approx(fd, rel=1e-5, abs=1e-9)


def test_box_potential_is_one_inside_and_follows_the_sides():
    p = PotentialParams()
    assert avoidance.potential(BOX.x, BOX.y, BOX, p) == 1.0
    assert list(avoidance.potential_jacobian(BOX.x, BOX.y, BOX, p)) == [0.0, 0.0]
    # Two points 0.2 m off a long side, at the middle and near the end: same U (n = 2).
    c, s = math.cos(BOX.yaw), math.sin(BOX.yaw)
    u = [avoidance.potential(BOX.x + c * t - s * 0.5, BOX.y + s * t + c * 0.5, BOX, p)
         for t in (0.0, 0.9)]
    assert u[0] == pytest.approx(u[1], rel=1e-12)
    assert u[0] == pytest.approx(math.exp(-(0.2 / 0.3) ** 2), rel=1e-12)


def test_cylinder_potential_is_eq_20_bit_for_bit():
    p = PotentialParams(n=4, a_obs=0.35, b_obs=0.25)
    o = Obstacle(0.3, -1.2, radius=0.2)
    for x, y in ((0.1, -1.0), (0.9, 0.4), (-0.3, -1.5)):
        want = math.exp(-((x - o.x) / p.a_obs) ** p.n - ((y - o.y) / p.b_obs) ** p.n)
        assert avoidance.potential(x, y, o, p) == want
        u = want
        J = [-u * p.n * (x - o.x) ** (p.n - 1) / p.a_obs ** p.n,
             -u * p.n * (y - o.y) ** (p.n - 1) / p.b_obs ** p.n]
        assert list(avoidance.potential_jacobian(x, y, o, p)) == J


def _square(x, y, h, yaw=0.0):
    return footprints.box_corners(Obstacle(x, y, shape="box", size=(2 * h, 2 * h), yaw=yaw))


@pytest.mark.parametrize("other, want", [((3.0, 0.0, 1.0), 1.0), ((1.5, 0.0, 1.0), -0.5),
                                         ((3.0, 3.0, 1.0), math.sqrt(2.0)),
                                         ((0.0, 0.0, 0.2), -1.2)])
def test_polygon_gap_separated_and_overlapping(other, want):
    assert float(footprints.polygon_gap(_square(0, 0, 1), _square(*other))) == \
        pytest.approx(want, abs=1e-12)


def test_polygon_gap_rotated_corner_to_face():
    # A square turned 45 deg, its corner 0.1 m from the other's face.
    d = 1.0 + math.sqrt(2.0) + 0.1
    assert float(footprints.polygon_gap(_square(0, 0, 1), _square(d, 0, 1, math.pi / 4))) == \
        pytest.approx(0.1, abs=1e-12)
