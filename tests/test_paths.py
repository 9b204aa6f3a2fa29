"""Paths, eq. (10): closest point, tangent and desired velocity on a grid of cases."""

import math

import numpy as np
import pytest

from marv_mujoco.controllers import paths

PATHS = {
    "circle": paths.CirclePath(0.5, -0.2, 2.0),
    "line": paths.LinePath(1.0, 2.0, 0.6),
    "figure-eight": paths.figure_eight_path(0.0, 0.0, 3.0),
    "polyline": paths.polyline_path([(0, 0), (3, 0), (3, 2), (-1, 3)]),
    "closed-polyline": paths.polyline_path([(0, 0), (3, 0), (3, 2)], closed=True),
}


def dense_points(path):
    s = np.linspace(0, path.length, 8001) if math.isfinite(path.length) else np.linspace(-20, 20, 8001)
    return np.array([(p.x, p.y) for p in (path.at(v) for v in s)])


@pytest.mark.parametrize("name", PATHS)
def test_closest_point_is_closest(name):
    path = PATHS[name]
    pts = dense_points(path)
    for x in np.linspace(-3, 3, 5):
        for y in np.linspace(-2, 3, 5):
            cp = path.closest(x, y)
            d = math.hypot(cp.x - x, cp.y - y)
            assert d <= float(np.min(np.hypot(pts[:, 0] - x, pts[:, 1] - y))) + 1e-9


@pytest.mark.parametrize("name", PATHS)
def test_tangent_is_the_unit_derivative(name):
    path = PATHS[name]
    L = path.length if math.isfinite(path.length) else 10.0
    for s in np.linspace(0.05, L - 0.05, 23):
        p, h = path.at(s), 1e-4
        a, b = path.at(s - h), path.at(s + h)
        if name.endswith("polyline") and (a.phi != b.phi):
            continue  # at a corner
        t = np.array([b.x - a.x, b.y - a.y]) / (2 * h)
        assert np.linalg.norm(t) == pytest.approx(1.0, abs=1e-3)
        assert t == pytest.approx([math.cos(p.phi), math.sin(p.phi)], abs=2e-3)


@pytest.mark.parametrize("speed", [-0.15, 0.15, -0.3])
@pytest.mark.parametrize("name", PATHS)
def test_desired_velocity_has_speed_and_direction(name, speed):
    p = PATHS[name].at(1.0)
    v = np.array(paths.desired_velocity(p, speed))
    assert np.linalg.norm(v) == pytest.approx(abs(speed))
    assert np.sign(v @ [math.cos(p.phi), math.sin(p.phi)]) == np.sign(speed)


def test_circle_curvature_and_figure_eight_crossing():
    c = PATHS["circle"]
    assert c.at(1.0).kappa == pytest.approx(0.5)
    f = PATHS["figure-eight"]
    # Just past the crossing, a hint keeps the closest point on the same branch.
    s0 = 0.02
    p = f.at(s0)
    cp = f.closest(p.x, p.y, hint=s0)
    assert cp.s == pytest.approx(s0, abs=0.01)
    s_half = f.length / 2 + 0.02
    q = f.at(s_half)
    assert f.closest(q.x, q.y, hint=s_half).s == pytest.approx(s_half, abs=0.01)


def test_polyline_needs_two_waypoints():
    with pytest.raises(ValueError, match="at least 2"):
        paths.polyline_path([(0, 0)])


@pytest.mark.parametrize("name", PATHS)
def test_polyline_for_drawing_lies_on_the_path(name):
    path = PATHS[name]
    pts = paths.path_polyline(path, samples=301)
    assert pts.shape == (301, 2)
    for x, y in pts[::10]:
        cp = path.closest(x, y)
        assert math.hypot(cp.x - x, cp.y - y) < 1e-9
    if path.closed:  # a closed path is drawn once round, back to its start
        np.testing.assert_allclose(pts[0], pts[-1], atol=1e-9)
    else:
        start = path.at(0.0 if math.isfinite(path.length) else -10.0)
        np.testing.assert_allclose(pts[0], (start.x, start.y), atol=1e-12)


def test_line_is_straight_and_drawn_over_its_span_centred_on_s0():
    line = paths.LinePath(1.0, -2.0, 0.5)
    assert line.at(3.0).kappa == 0.0
    xy = paths.path_polyline(line)
    assert xy.shape == (600, 2)
    s = (xy - [1.0, -2.0]) @ [math.cos(0.5), math.sin(0.5)]
    np.testing.assert_allclose([s[0], s[-1]], [-10.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(paths.path_polyline(line, 5, span=4.0)[:, 0],
                               1.0 + math.cos(0.5) * np.linspace(-2.0, 2.0, 5), atol=1e-12)


def test_figure_eight_defaults_and_its_analytic_curvature():
    """x = A sin t, y = A sin t cos t: kappa = (x'y'' - y'x'') / (x'^2 + y'^2)^1.5."""
    fig = paths.figure_eight_path()
    assert fig.closed and len(fig.xy) == 4001  # closed: the first sample repeated at the end
    np.testing.assert_allclose(fig.xy[0], [0.0, 0.0], atol=1e-15)
    assert fig.xy[:, 0].max() == pytest.approx(3.0, abs=1e-5)
    assert fig.xy[:, 1].max() == pytest.approx(1.5, abs=1e-5)
    shifted = paths.figure_eight_path(1.0, -2.0, 2.0, samples=800)
    np.testing.assert_allclose(shifted.xy[200], [1.0 + 2.0, -2.0], atol=1e-12)  # t = pi/2
    np.testing.assert_allclose(shifted.xy[100], [1.0 + 2.0 * math.sin(math.pi / 4),
                                                 -2.0 + 1.0], atol=1e-12)  # t = pi/4: y = A/2
    A = 3.0
    for t in (0.3, 1.0, 2.0, 4.0, 5.5):
        x1, y1 = A * math.cos(t), A * math.cos(2 * t)
        x2, y2 = -A * math.sin(t), -2 * A * math.sin(2 * t)
        kappa = (x1 * y2 - y1 * x2) / (x1 * x1 + y1 * y1) ** 1.5
        pt = fig.closest(A * math.sin(t), A * math.sin(t) * math.cos(t))
        assert pt.kappa == pytest.approx(kappa, rel=1e-2, abs=1e-3)
        assert pt.phi % (2 * math.pi) == pytest.approx(math.atan2(y1, x1) % (2 * math.pi),
                                                       abs=2e-3)


def test_closed_polyline_joins_back_and_turns_at_its_corners():
    sq = paths.polyline_path([(0, 0), (2, 0), (2, 2), (0, 2)], closed=True)
    assert sq.closed and sq.length == pytest.approx(8.0)
    assert sq.at(7.0).x == pytest.approx(0.0) and sq.at(7.0).y == pytest.approx(1.0)
    assert sq.at(9.0).x == pytest.approx(1.0) and sq.at(9.0).y == pytest.approx(0.0)  # wraps
    # Each side's curvature is its corner's turn (pi/2) over the mean of the two sides.
    for s in (1.0, 3.0, 5.0, 7.0):
        assert sq.at(s).kappa == pytest.approx((math.pi / 2) / 2.0)
    open_ = paths.polyline_path([(0, 0), (2, 0), (2, 2)])
    assert not open_.closed and open_.length == pytest.approx(4.0)
    assert open_.at(1.0).kappa == pytest.approx((math.pi / 2) / 2.0)
    assert open_.at(3.0).kappa == 0.0  # the last segment turns into nothing
    right = paths.polyline_path([(0, 0), (2, 0), (2, -2)])
    assert right.at(1.0).kappa == pytest.approx(-(math.pi / 2) / 2.0)  # clockwise: negative


def test_polyline_curvature_uses_the_two_sides_of_its_corner():
    """Unequal sides: segment k's curvature is its turn into k + 1 over mean(ds_k, ds_k+1)."""
    zig = paths.polyline_path([(0, 0), (1, 0), (1, 2), (5, 2)])  # sides 1, 2, 4
    assert zig.at(0.5).kappa == pytest.approx((math.pi / 2) / 1.5)
    assert zig.at(2.0).kappa == pytest.approx(-(math.pi / 2) / 3.0)
    assert zig.at(5.0).kappa == 0.0


def test_a_point_on_a_corner_belongs_to_the_segment_that_leaves_it():
    ell = paths.polyline_path([(0, 0), (1, 0), (1, 1)])
    corner = ell.at(1.0)
    assert (corner.x, corner.y, corner.phi) == (1.0, 0.0, pytest.approx(math.pi / 2))
    assert corner.kappa == 0.0  # the last segment's, not the turn's


def test_an_open_polyline_may_end_where_it_starts():
    loop = paths.polyline_path([(0, 0), (2, 0), (2, 2), (0, 0)])
    assert not loop.closed and loop.length == pytest.approx(4.0 + 2.0 * math.sqrt(2.0))
    assert (loop.at(100.0).x, loop.at(100.0).y) == (0.0, 0.0)  # clamped at its end


def test_a_polyline_of_two_points_and_the_ends_of_an_open_one():
    seg = paths.polyline_path([(0.0, 0.0), (2.0, 0.0)])
    assert seg.length == 2.0
    assert (seg.at(-1.0).x, seg.at(5.0).x) == (0.0, 2.0)  # clamped
    beyond = seg.closest(3.0, 0.5)
    assert (beyond.s, beyond.x, beyond.y) == (2.0, 2.0, 0.0)
    before = seg.closest(-1.0, 0.5)
    assert (before.s, before.x) == (0.0, 0.0)


def test_polyline_rejects_repeated_waypoints_and_bad_shapes():
    with pytest.raises(ValueError, match="consecutive polyline waypoints must differ"):
        paths.polyline_path([(0, 0), (1, 0), (1, 0)])
    with pytest.raises(ValueError, match="consecutive polyline waypoints must differ"):
        paths.polyline_path([(0, 0), (1, 0), (0, 0)], closed=True)  # last back onto first
    paths.polyline_path([(0, 0), (1, 0), (1e-6, 0)], closed=True)  # a micrometre is enough
    with pytest.raises(ValueError, match="at least 2"):
        paths.polyline_path([(0, 0, 0), (1, 0, 0)])


def test_closest_on_a_closed_path_searches_across_the_seam():
    """The hint near s = L must find points just past s = 0, and vice versa."""
    c = paths.polyline_path([(0, 0), (4, 0), (4, 4), (0, 4)], closed=True)
    pt = c.closest(0.5, -0.1, hint=c.length - 0.3)
    assert pt.s == pytest.approx(0.5) and pt.y == 0.0
    back = c.closest(-0.1, 0.5, hint=0.2)
    assert back.s == pytest.approx(c.length - 0.5)


T = np.linspace(0, 2 * np.pi, 800, endpoint=False)
U = np.linspace(-1, 1, 400, endpoint=False)
# Built inside the test (so that a change to a path's construction is seen by
# the tests that use it), with a long open polyline whose search window holds
# only part of it.
BATCH_PATHS = {
    "circle": lambda: paths.CirclePath(0.5, -0.2, 2.0),
    "line": lambda: paths.LinePath(1.0, 2.0, 0.6),
    "figure-eight": lambda: paths.figure_eight_path(0.0, 0.0, 3.0),
    "polyline": lambda: paths.polyline_path([(0, 0), (3, 0), (3, 2), (-1, 3)]),
    "closed-polyline": lambda: paths.polyline_path([(0, 0), (3, 0), (3, 2)], closed=True),
    "open-wave": lambda: paths.polyline_path(
        np.column_stack([np.linspace(-4, 4, 300), 1.5 * np.sin(np.linspace(0, 12, 300))])),
    # Shorter than its window, with its ends close: every segment is searched.
    "short-u": lambda: paths.polyline_path([(0, 0), (0.5, 0), (0.5, 0.5), (0, 0.5)]),
    # A window of 2 m, and a closed path whose densest samples straddle its seam.
    "wide-window": lambda: paths._SampledPath(
        np.column_stack([3 * np.sin(T), 3 * np.sin(T) * np.cos(T)]), True, search_window=2.0),
    "dense-seam": lambda: paths.polyline_path(np.roll(
        3 * np.column_stack([np.cos(np.pi * U ** 3), np.sin(np.pi * U ** 3)]), -200, axis=0),
        closed=True),
}


@pytest.mark.parametrize("name", list(BATCH_PATHS))
def test_batch_path_queries_equal_the_single_ones(name):
    path = BATCH_PATHS[name]()
    rng = np.random.default_rng(1)
    n = 600
    x, y = rng.uniform(-4, 4, n), rng.uniform(-3, 3, n)
    length = path.length if math.isfinite(path.length) else 20.0
    # Hints near the true closest point, as a tracked PoI gives, and anywhere.
    near = np.array([path.closest(a, b, None).s for a, b in zip(x, y, strict=True)])
    hint = np.where(np.arange(n) % 2 == 0, near + rng.normal(0, 0.3, n),
                    rng.uniform(0, length, n))
    got = path.closest_batch(x, y, hint)
    s = rng.uniform(-2 * length, 2 * length, n)
    if hasattr(path, "_s"):  # exactly on the samples too, where a segment begins
        s[:50] = path._s[rng.integers(0, len(path._s), 50)]
    at = path.at_batch(s)
    for i in range(n):
        want, want_at = path.closest(x[i], y[i], hint[i]), path.at(s[i])
        for f in ("s", "x", "y", "phi", "kappa"):
            assert getattr(got, f)[i] == pytest.approx(getattr(want, f), abs=1e-12), (i, f)
            assert getattr(at, f)[i] == pytest.approx(getattr(want_at, f), abs=1e-12), (i, f)
