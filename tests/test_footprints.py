"""Footprint geometry: the box offset's Jacobian on the box's boundary, and the nearest
pair of two convex polygons (closest_points) checked against dense boundary sampling,
at no gap, on ties and for a one-vertex polygon (a point). No MuJoCo."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from marv_mujoco.controllers import footprints
from marv_mujoco.controllers.params import Obstacle

# yaw 0 and binary fractions: a point on a face is on it exactly (no rounding in u, v).
FLAT = Obstacle(2.0, -1.0, shape="box", size=(2.0, 1.0), yaw=0.0)  # hx = 1, hy = 0.5


def _offset(o, p):
    return np.array([float(v) for v in footprints.box_offset(o, p[0], p[1])])


@pytest.mark.parametrize("point, inward", [
    ((3.0, -0.8), [(-1.0, 0.0), (-1.0, 1.0)]),   # on the +u face
    ((1.0, -1.2), [(1.0, 0.0), (1.0, -1.0)]),    # on the -u face
    ((1.7, -0.5), [(0.0, -1.0), (1.0, -1.0)]),   # on the +v face
    ((2.4, -1.5), [(0.0, 1.0), (-1.0, 1.0)]),    # on the -v face
    ((3.0, -0.5), [(-1.0, 0.0), (0.0, -1.0), (-1.0, -1.0)]),  # a corner
], ids=["+u", "-u", "+v", "-v", "corner"])
def test_on_the_box_boundary_the_offset_jacobian_is_the_inside_one(point, inward):
    """A point on a face is in the (closed) box: d = 0 there and stays 0 for every step
    into the box, so d's one-sided derivative along such a step, and the Jacobian, is 0
    ("m = 1 where the coordinate lies beyond its half side")."""
    p = np.array(point)
    assert list(_offset(FLAT, p)) == [0.0, 0.0]
    J = footprints.box_offset_jacobian(FLAT, *point)
    h = 1e-3
    for s in np.array(inward, float):
        fd = (_offset(FLAT, p + h * s) - _offset(FLAT, p)) / h
        assert list(fd) == [0.0, 0.0]
        assert J @ s == pytest.approx(fd, abs=1e-15)
    assert J.tolist() == [[0.0, 0.0], [0.0, 0.0]]


@pytest.mark.parametrize("point, want", [((3.25, -0.8), [[1, 0], [0, 0]]),
                                         ((1.7, -0.25), [[0, 0], [0, 1]]),
                                         ((3.25, -0.25), [[1, 0], [0, 1]])],
                         ids=["beyond-u", "beyond-v", "beyond-corner"])
def test_beyond_a_face_the_offset_jacobian_is_its_central_difference(point, want):
    J = footprints.box_offset_jacobian(FLAT, *point)
    assert J.tolist() == want
    p, h = np.array(point), 1e-4
    fd = np.stack([(_offset(FLAT, p + h * e) - _offset(FLAT, p - h * e)) / (2 * h)
                   for e in np.eye(2)], -1)
    np.testing.assert_allclose(J, fd, rtol=0, atol=1e-9)


def _boundary(P, per_edge=200):
    """Dense samples of the closed polygon P's boundary, (V * per_edge, 2)."""
    t = np.linspace(0.0, 1.0, per_edge, endpoint=False)[:, None, None]
    return (P + t * (np.roll(P, -1, axis=0) - P)).reshape(-1, 2)


def _on_boundary(P, x):
    """The distance from x to the closed polygon P's boundary, m."""
    e = np.roll(P, -1, axis=0) - P
    t = np.clip(np.sum((x - P) * e, -1) / np.sum(e * e, -1), 0.0, 1.0)
    return float(np.hypot(*(P + t[:, None] * e - x).T).min())


def test_closest_points_are_the_nearest_pair_of_the_sampled_boundaries():
    """On both boundaries, as far apart as the gap, no farther than any sampled pair,
    and the same distance and pair (swapped) with P and Q swapped."""
    rng = np.random.default_rng(11)
    checked = 0
    while checked < 40:
        a, b = (Obstacle(*rng.uniform(-1.5, 1.5, 2), shape="box",
                         size=tuple(rng.uniform(0.2, 1.2, 2)), yaw=rng.uniform(-3, 3))
                for _ in range(2))
        P, Q = footprints.box_corners(a), footprints.box_corners(b)
        gap = float(footprints.polygon_gap(P, Q))
        if gap <= 0.01:
            continue
        p, q, dist = footprints.closest_points(P, Q)
        assert dist == pytest.approx(gap, abs=1e-12)
        assert math.hypot(*(p - q)) == pytest.approx(dist, abs=1e-12)
        assert _on_boundary(P, p) < 1e-12 and _on_boundary(Q, q) < 1e-12
        sp, sq = _boundary(P), _boundary(Q)
        sampled = np.hypot(*(sp[:, None, :] - sq[None, :, :]).transpose(2, 0, 1)).min()
        assert dist <= sampled + 1e-12
        assert sampled - dist < 0.05  # the samples are 1/200 of an edge apart
        q2, p2, dist2 = footprints.closest_points(Q, P)
        assert dist2 == pytest.approx(dist, abs=1e-12)
        assert math.hypot(*(p2 - q2)) == pytest.approx(dist, abs=1e-12)
        checked += 1


def _square(x, y, h):
    return footprints.box_corners(Obstacle(x, y, shape="box", size=(2 * h, 2 * h)))


@pytest.mark.parametrize("other", [(2.0, 0.0, 1.0), (2.0, 2.0, 1.0), (1.5, 0.5, 1.0),
                                   (0.2, -0.1, 0.3)],
                         ids=["edge-touching", "corner-touching", "overlapping", "inside"])
def test_at_no_gap_the_distance_is_0_and_the_points_are_the_first_vertices(other):
    """The docstring's rule: touching or overlapping polygons have no nearest pair to
    give; the distance is 0 and the points are P's and Q's first vertices."""
    P, Q = _square(0.0, 0.0, 1.0), _square(*other)
    assert float(footprints.polygon_gap(P, Q)) <= 0.0
    p, q, dist = footprints.closest_points(P, Q)
    assert dist == 0.0
    assert p.tolist() == P[0].tolist() and q.tolist() == Q[0].tolist()


def test_of_equally_near_pairs_the_first_found_is_kept():
    """Parallel faces have a segment of nearest pairs. closest_points keeps the first it
    finds, P's vertices in order before Q's: the pair, and so the element's point that
    chain_avoidance pushes at, does not hang on which tie comes last."""
    P = footprints.box_corners(Obstacle(0.5, 0.5, shape="box", size=(1.0, 1.0)))  # [0,1]^2
    Q = footprints.box_corners(Obstacle(2.5, 1.0, shape="box", size=(1.0, 1.0)))
    # Both P's corner (1, 1) and Q's corner (2, 0.5) are 1 m from the other square.
    p, q, dist = footprints.closest_points(P, Q)
    assert dist == 1.0
    assert (p.tolist(), q.tolist()) == ([1.0, 1.0], [2.0, 1.0])
    q, p, dist = footprints.closest_points(Q, P)
    assert dist == 1.0
    assert (p.tolist(), q.tolist()) == ([1.0, 0.5], [2.0, 0.5])


@pytest.mark.parametrize("pt, want", [((3.5, -0.8), (3.0, -0.8)), ((4.0, 1.0), (3.0, -0.5)),
                                      ((2.25, -2.0), (2.25, -1.5))],
                         ids=["off-a-face", "off-a-corner", "below"])
def test_a_one_vertex_polygon_is_a_point_and_its_nearest_point_on_the_box(pt, want):
    point, box = np.array([pt]), footprints.box_corners(FLAT)
    gap = float(footprints.point_gap(FLAT, *pt))
    p, q, dist = footprints.closest_points(point, box)
    assert (p.tolist(), q.tolist()) == (list(pt), list(want))
    assert dist == pytest.approx(gap, abs=1e-12)
    q, p, dist = footprints.closest_points(box, point)
    assert (p.tolist(), q.tolist()) == (list(pt), list(want))
    assert dist == pytest.approx(gap, abs=1e-12)


# point_gap: signed distance, m (negative inside: minus the depth to the nearest side).
DISC = Obstacle(2.0, -1.0, radius=0.5)


def test_a_cylinders_point_gap_is_the_distance_to_its_centre_less_its_radius():
    """Broadcast over a (2, 3) array of points; the centre is at -radius."""
    x = np.array([[2.0, 2.5, 2.0], [5.0, 1.7, 2.0]])
    y = np.array([[-1.0, -1.0, 0.5], [3.0, -1.4, -1.25]])
    gap = footprints.point_gap(DISC, x, y)
    assert gap.shape == (2, 3)
    np.testing.assert_allclose(gap, [[-0.5, 0.0, 1.0], [4.5, 0.0, -0.25]], rtol=0, atol=1e-15)
    assert float(footprints.point_gap(DISC, 2.0, -1.0)) == -0.5


@pytest.mark.parametrize("pt, want", [
    ((2.0, -1.0), -0.5),            # the centre: the long sides are 0.5 m away
    ((2.8, -1.0), -0.2),            # inside, nearest the +u face
    ((1.3, -1.3), -0.2),            # inside, nearest the -v face
    ((3.0, -0.8), 0.0),             # on the +u face
    ((2.25, -0.5), 0.0),            # on the +v face
    ((3.0, -0.5), 0.0),             # on a corner
    ((3.5, -0.8), 0.5),             # beside the +u face
    ((2.25, -2.0), 0.5),            # below the -v face
    ((4.0, 1.0), math.hypot(1.0, 1.5)),  # beyond the (+u, +v) corner
    ((0.0, -3.0), math.hypot(1.0, 1.5)),  # beyond the (-u, -v) corner
], ids=["centre", "inside-u", "inside-v", "on-u", "on-v", "on-corner", "beside-u",
        "below-v", "beyond-corner", "beyond-far-corner"])
def test_a_boxs_point_gap_inside_on_and_beyond_its_sides(pt, want):
    assert float(footprints.point_gap(FLAT, *pt)) == pytest.approx(want, abs=1e-15)


def test_a_yawed_boxs_point_gap_turns_with_it():
    """FLAT turned a quarter: its long side lies along the world's y."""
    box = Obstacle(2.0, -1.0, shape="box", size=(2.0, 1.0), yaw=math.pi / 2)
    gap = footprints.point_gap(box, [2.0, 2.8, 2.0, 2.0], [-0.2, -1.0, 0.5, -1.0])
    np.testing.assert_allclose(gap, [-0.2, 0.3, 0.5, -0.5], rtol=0, atol=1e-12)


def _inside(P, x):
    """Whether x lies strictly inside the counter-clockwise convex polygon P."""
    e, w = np.roll(P, -1, axis=0) - P, x - P
    return bool(np.all(e[:, 0] * w[:, 1] - e[:, 1] * w[:, 0] > 0.0))


def test_a_boxs_point_gap_is_the_distance_to_its_outline_negative_inside():
    """Random yawed boxes and points, checked against the distance to the corners' outline."""
    rng = np.random.default_rng(5)
    for _ in range(30):
        o = Obstacle(*rng.uniform(-1, 1, 2), shape="box", size=tuple(rng.uniform(0.2, 2, 2)),
                     yaw=rng.uniform(-3.2, 3.2))
        P, pts = footprints.box_corners(o), rng.uniform(-2.5, 2.5, (40, 2))
        gap = footprints.point_gap(o, pts[:, 0], pts[:, 1])
        want = [(-1.0 if _inside(P, p) else 1.0) * _on_boundary(P, p) for p in pts]
        np.testing.assert_allclose(gap, want, rtol=0, atol=1e-12)


# log_tables then log_obstacles: the footprints come back (heights and `known` are not logged).
_MIXED = (Obstacle(1.0, 2.0, radius=0.3),
          Obstacle(-1.5, 0.5, shape="box", size=(1.2, 0.4), yaw=0.7),
          Obstacle(3.0, -2.0, radius=0.25),
          Obstacle(0.0, -4.0, shape="box", size=(0.5, 2.0), yaw=-2.1))


@pytest.mark.parametrize("obstacles", [
    _MIXED, _MIXED[::2], _MIXED[:1], _MIXED[1::2], (), (*_MIXED[::2], Obstacle(0.5, 0.5)),
], ids=["mixed", "cylinders", "one-cylinder", "boxes", "none", "three-cylinders"])
def test_log_tables_then_log_obstacles_gives_back_the_obstacles(obstacles):
    """Every field: shape, centre, radius, size and yaw (the log's obstacle_boxes key only
    with a box); height and known come back as their defaults."""
    raised = tuple(replace(o, height=1.25, known=True) for o in obstacles)
    arrays = footprints.log_tables(raised)
    assert ("obstacle_boxes" in arrays) == any(o.is_box for o in obstacles)
    back = footprints.log_obstacles(arrays)
    assert back == obstacles
    assert [type(v) for o in back for v in (o.x, o.y, o.radius, o.yaw, *o.size)] == \
        [float] * 6 * len(obstacles)


def test_a_bounding_radius_is_a_boxs_half_diagonal_or_a_cylinders_radius():
    assert footprints.bounding_radius(Obstacle(5.0, 5.0, shape="box", size=(0.6, 1.6))) == \
        math.hypot(0.3, 0.8)
    assert footprints.bounding_radius(Obstacle(5.0, 5.0, radius=0.3)) == 0.3


def test_box_corners_run_counter_clockwise_from_the_boxs_own_rear_right_corner():
    """Corner 0 is (-length/2, -width/2) in the box's frame, then +x, +y, -x."""
    o = Obstacle(2.0, -1.0, shape="box", size=(2.0, 1.0), yaw=math.pi / 2)
    np.testing.assert_allclose(footprints.box_corners(o),
                               [(2.5, -2.0), (2.5, 0.0), (1.5, 0.0), (1.5, -2.0)], atol=1e-15)


def test_a_hulls_gaps_to_a_box_and_to_a_cylinder_are_their_outlines_distances():
    """Two rectangles about axles (0, 0) and (-1, 0), heading +x: tractor x in [-0.2, 0.3],
    |y| <= 0.25; trailer x in [-1.5, -0.9], |y| <= 0.2."""
    from marv_mujoco.controllers import chain

    hull = chain.Hull(((0, -0.2, 0.3, 0.25), (1, -0.5, 0.1, 0.2)))
    axles, psi = np.array([(0.0, 0.0), (-1.0, 0.0)]), np.zeros(2)
    box = Obstacle(0.05, 1.0, shape="box", size=(0.4, 0.5))  # x in [-0.15, 0.25], y >= 0.75
    np.testing.assert_allclose(footprints.hull_gaps(hull, axles, psi, box),
                               [0.5, math.hypot(0.75, 0.55)], rtol=0, atol=1e-12)
    cyl = Obstacle(0.0, 1.0, radius=0.3)
    np.testing.assert_allclose(footprints.hull_gaps(hull, axles, psi, cyl),
                               [0.45, math.hypot(0.9, 0.8) - 0.3], rtol=0, atol=1e-12)


def test_the_logged_tables_are_float_even_for_whole_numbers():
    whole = (Obstacle(1, 2, radius=1), Obstacle(3, 4, shape="box", size=(2, 1), yaw=0))
    tables = footprints.log_tables(whole)
    assert tables["obstacles"].dtype == tables["obstacle_boxes"].dtype == np.float64
    assert footprints.log_tables(whole[1:])["obstacle_boxes"].dtype == np.float64
    assert footprints.obstacle_table(whole[:1]).dtype == np.float64
    np.testing.assert_array_equal(tables["obstacles"], [(1, 2, 1), (3, 4, np.nan)])
    assert footprints.obstacle_table(()).shape == (0, 3)
