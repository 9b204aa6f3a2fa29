"""Avoidance for every element: Jacobians, the hull, the summed task and its place in the stack."""

import dataclasses
import math

import numpy as np
import pytest

from marv_mujoco.controllers import avoidance, chain, paths, stack
from marv_mujoco.controllers import chain_avoidance as ca
from marv_mujoco.controllers.params import AvoidanceDesign, ControllerParams, MarvGeometry, Obstacle
from marv_mujoco.controllers.state import MarvState, SystemState, UavState
from marv_mujoco.models import robots

P0 = ControllerParams()
ALL = dataclasses.replace(P0, avoidance=dataclasses.replace(P0.avoidance, elements="all"))
PATH = paths.CirclePath(0.0, 0.0, 2.0)


def random_chain(rng, n):
    geom = MarvGeometry(tuple(rng.uniform(0.2, 0.4, n)), tuple(rng.uniform(0.3, 0.6, n)),
                        float(rng.uniform(0.1, 0.3)))
    psi = chain.headings(rng.uniform(-3, 3), rng.uniform(-1.3, 1.3, n))
    return geom, psi, rng.normal(size=2)


def advanced(x0, y0, psi, geom, V, h):
    """The chain after time h at PoI velocity V, through eqs. (17)-(19) and (5), to first order."""
    un, wn = chain.poi_inverse_kinematics(V[0], V[1], psi[-1], geom.poi_offset)
    u, w = chain.inverse_transmission(un, wn, chain.hitch_angles(psi), geom)
    return (x0 + h * u[0] * math.cos(psi[0]), y0 + h * u[0] * math.sin(psi[0]),
            psi + h * np.asarray(w))


def body_point(x0, y0, psi, geom, i, along, across):
    """World position of the point (along, across) of element i."""
    ax = chain.axle_positions(x0, y0, psi, geom)[i]
    c, s = math.cos(psi[i]), math.sin(psi[i])
    return ax + along * np.array([c, s]) + across * np.array([-s, c])


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_velocity_maps_are_the_inverse_transmission(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        geom, psi, _ = random_chain(rng, n)
        V = rng.normal(scale=0.2, size=2)
        un, wn = chain.poi_inverse_kinematics(V[0], V[1], psi[-1], geom.poi_offset)
        u, w = chain.inverse_transmission(un, wn, chain.hitch_angles(psi), geom)
        np.testing.assert_allclose(chain.element_velocity_maps(psi, geom) @ V,
                                   np.array([u, w]).T, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_body_point_jacobians_match_finite_differences_of_the_chain(n):
    """Any point fixed on any element: J V equals the central difference of its position."""
    rng = np.random.default_rng(10 + n)
    h = 1e-6
    for _ in range(20):
        geom, psi, (x0, y0) = random_chain(rng, n)
        V = rng.normal(scale=0.2, size=2)
        maps = chain.element_velocity_maps(psi, geom)
        for i in range(n + 1):
            along, across = rng.uniform(-0.3, 0.3), rng.uniform(-0.25, 0.25)

            moved = [advanced(x0, y0, psi, geom, V, dt) for dt in (h, -h)]
            fd = (body_point(*moved[0], geom, i, along, across)
                  - body_point(*moved[1], geom, i, along, across)) / (2 * h)
            J = chain.body_point_jacobian(psi[i], along, across, maps[i])
            np.testing.assert_allclose(J @ V, fd, atol=1e-6)
            # The axle midpoint cannot slip sideways: its Jacobian has rank 1.
            J0 = chain.body_point_jacobian(psi[i], 0.0, 0.0, maps[i])
            assert abs(np.linalg.det(J0)) < 1e-12


def test_the_closest_footprint_point_is_on_the_rectangle_and_nearest():
    rng = np.random.default_rng(3)
    fp = (-0.27, 0.18, 0.13)
    u, v = np.meshgrid(np.linspace(fp[0], fp[1], 181), np.linspace(-fp[2], fp[2], 105))
    for _ in range(50):
        axle, psi = rng.normal(size=2), rng.uniform(-3, 3)
        centre = axle + rng.uniform(-0.8, 0.8, 2)
        along, across, pt, d = ca.closest_footprint_point(axle, psi, fp, centre)
        assert fp[0] <= along <= fp[1] and abs(across) <= fp[2]
        assert d == pytest.approx(chain.footprint_distances([axle], [psi], [fp], centre)[0],
                                  abs=1e-12)
        c, s = math.cos(psi), math.sin(psi)
        dense = np.hypot(axle[0] + c * u - s * v - centre[0], axle[1] + s * u + c * v - centre[1])
        assert d <= dense.min() + 1e-12 and d >= dense.min() - 3e-3


def test_the_hull_is_the_collision_geoms_seen_from_above():
    """Box geoms give their rectangles, tyre spheres their bounding squares, from the MJCF."""
    assert robots.pioneer().hull == (robots.Footprint(-0.2725, 0.1825, 0.13),
                                     robots.Footprint(-0.0975, 0.0975, 0.165 + 0.0975))
    assert robots.trailer().hull == (robots.Footprint(-0.2075, 0.2075, 0.1425),
                                     robots.Footprint(-0.05, 0.05, 0.225))
    hull = robots.chain_hull(3)
    assert [e for e, *_ in hull] == [0, 0, 1, 1, 2, 2, 3, 3]


def chain_state(x0, y0, psi, v=-0.15):
    marv = MarvState(x0, y0, np.asarray(psi, float), v, 0.0, np.zeros(len(psi)))
    uav = UavState(np.array([x0, y0, 1.3]), np.zeros(3), float(psi[-1]), 0.0)
    return SystemState(0.0, marv, uav)


def gradient_checks(rng, geom, p, draws, radius):
    """Central differences of U_c along the chain's own motion against J_c V, at random
    states with one obstacle near a random element; returns how many had terms in range."""
    n = geom.n_trailers
    hull = chain.Hull(robots.chain_hull(n))
    d = dataclasses.replace(ALL.avoidance, hitch_hold=math.radians(40.0))
    checked = 0
    for _ in range(draws):
        psi = chain.headings(rng.uniform(-3, 3), rng.uniform(-0.8, 0.8, n))
        axles = chain.axle_positions(0.0, 0.0, psi, geom)
        o = Obstacle(*(axles[rng.integers(n + 1)] + rng.uniform(-0.45, 0.45, 2)), radius(rng))
        task = ca.chain_task(0.0, 0.0, psi, geom, hull, (o,), p, d)
        if task.terms == 0 or task.clearance <= 0.0:
            continue
        V, h = rng.normal(scale=0.2, size=2), 1e-6
        u_c = [ca.chain_task(*advanced(0.0, 0.0, psi, geom, V, dt), geom, hull, (o,), p, d).U
               for dt in (h, -h)]
        assert task.J @ V == pytest.approx((u_c[0] - u_c[1]) / (2 * h), rel=1e-5, abs=1e-9)
        checked += 1
    return checked


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_the_chain_task_gradient_matches_finite_differences(n):
    """dU_c/dt along the chain's own motion at PoI velocity V equals J_c V (hull, hitch terms)."""
    geom = MarvGeometry((0.30,) + (0.28,) * (n - 1), (0.455,) * n, 0.2)
    assert gradient_checks(np.random.default_rng(20 + n), geom, P0.potential, 200,
                           lambda rng: rng.uniform(0.05, 0.3)) >= 40


def test_terms_out_of_range_are_pruned_exactly():
    """The summed task equals a sum over every pair, unpruned (faded terms are exactly 0)."""
    rng = np.random.default_rng(7)
    geom = MarvGeometry()
    hull = chain.Hull(robots.chain_hull(2))
    d = AvoidanceDesign()
    for _ in range(40):
        psi = chain.headings(rng.uniform(-3, 3), rng.uniform(-0.6, 0.6, 2))
        obs = tuple(Obstacle(*rng.uniform(-2.5, 1.0, 2), rng.uniform(0.1, 0.4)) for _ in range(3))
        task = ca.chain_task(0.0, 0.0, psi, geom, hull, obs, P0.potential, d)
        axles = chain.axle_positions(0.0, 0.0, psi, geom)
        total = 0.0
        for o in obs:
            a = ca.element_scale(o.radius, d.element_clearance, P0.potential)
            for e, *fp in hull.parts:
                dist = ca.closest_footprint_point(axles[e], psi[e], fp, (o.x, o.y))[3]
                total += ca.faded(math.exp(-(dist / a) ** P0.potential.n), P0.potential, d)[0]
        assert task.U == pytest.approx(total, rel=1e-12, abs=1e-300)


def test_the_element_level_set_is_at_the_clearance():
    p = P0.potential
    for r, c in ((0.15, 0.15), (0.5, 0.1), (0.05, 0.3)):
        a = ca.element_scale(r, c, p)
        assert math.exp(-((r + c) / a) ** p.n) == pytest.approx(p.U_d, rel=1e-12)


def placed(poi, psi_n, gamma=(0.0, 0.0)):
    x0, psi = chain.place_by_poi(poi, psi_n, gamma, P0.geometry)
    return chain_state(x0[0], x0[1], psi)


def grid_poi_only():
    """The avoidance tests' grid of PoI positions round an obstacle, the chain pointing away."""
    obs = Obstacle(0.5, -0.3, 0.15)
    r_d = avoidance.influence_radius(P0.potential)
    for r in np.linspace(0.25, r_d * 0.999, 6):
        for th in np.linspace(0, 2 * math.pi, 13)[:-1]:
            poi = (obs.x + r * math.cos(th), obs.y + r * math.sin(th))
            yield obs, placed(poi, th)


def test_with_only_the_pois_task_active_the_output_is_the_papers_exactly():
    cfg_poi = stack.ControllerConfig(P0, PATH, (), robots.chain_hull(2))
    compared = 0
    for obs, st in grid_poi_only():
        cfg_p = dataclasses.replace(cfg_poi, obstacles=(obs,))
        cfg_a = stack.ControllerConfig(ALL, PATH, (obs,), robots.chain_hull(2))
        m = st.marv
        task = ca.chain_task(m.x0, m.y0, m.psi, P0.geometry, cfg_a.hull_arrays, (obs,),
                             P0.potential, ALL.avoidance)
        a = stack.step(st, stack.ControllerMemory(), cfg_a)
        b = stack.step(st, stack.ControllerMemory(), cfg_p)
        if task.terms:
            continue
        compared += 1
        assert a.avoidance_weight > 0.0 and a.chain_weight == 0.0
        for f in dataclasses.fields(b):
            if f.name in ("memory", "chain_weight", "chain_clearance"):
                continue
            x, y = getattr(a, f.name), getattr(b, f.name)
            if f.name == "commands":
                np.testing.assert_array_equal(x.tractor, y.tractor)
                np.testing.assert_array_equal(x.uav, y.uav)
            else:
                np.testing.assert_array_equal(x, y)
    assert compared >= 4 * 12


def test_the_chain_task_never_approaches_where_it_holds():
    """At sigma = 1, J_c V is the damped task rate r |J|^2 / (|J|^2 + lambda^2) <= 0, with
    r = K_obs (U_d - U_c), lambda = |r| / (2 cap); below, never worse than V_in's."""
    rng = np.random.default_rng(11)
    p, d = P0.potential, ALL.avoidance
    hull = chain.Hull(robots.chain_hull(2))
    held = 0
    for _ in range(400):
        psi = chain.headings(rng.uniform(-3, 3), rng.uniform(-0.8, 0.8, 2))
        axles = chain.axle_positions(0.0, 0.0, psi, P0.geometry)
        o = Obstacle(*(axles[rng.integers(3)] + rng.uniform(-0.5, 0.5, 2)), 0.15)
        task = ca.chain_task(0.0, 0.0, psi, P0.geometry, hull, (o,), p, d)
        if not task.terms or task.clearance <= 0.0:
            continue
        v_in = rng.normal(scale=0.2, size=2)
        ahead = rng.normal(size=2)
        out, sigma, _ = ca.chain_avoid(v_in, task, ahead / np.linalg.norm(ahead), p, d,
                                       0.15, 0.225)
        if task.U >= p.U_d:
            held += 1
            r = p.K_obs * (p.U_d - task.U)
            jj, lam = task.J @ task.J, abs(r) / (2 * 0.225)
            assert task.J @ out == pytest.approx(r * jj / (jj + lam * lam), rel=1e-9, abs=1e-15)
            assert task.J @ out <= 0.0
        else:
            assert task.J @ out <= max(task.J @ v_in, 0.0) + 1e-12
    assert held >= 20


def test_w0_is_lipschitz_as_each_element_meets_an_obstacle():
    """An obstacle slid towards each element's side, through the activation band and past
    U = U_d: the commanded w_0 has no jump (the PoI law's test, element by element).

    A jump would show as a difference quotient that grows as the step shrinks; a
    Lipschitz w_0 gives the same largest quotient at both resolutions.
    """
    hull = robots.chain_hull(2)
    x0, psi = chain.place_by_poi((2.0, 0.0), math.pi / 2, (0.0, 0.0), P0.geometry)
    st = chain_state(x0[0], x0[1], psi)
    axles = chain.axle_positions(x0[0], x0[1], psi, P0.geometry)
    for i in range(3):
        largest = []
        for points in (401, 1601):
            gaps = np.linspace(0.30, 0.10, points)  # m, obstacle surface to the element's side
            w0, weights = [], []
            for g in gaps:
                # Beside element i, 0.1 m ahead of its axle, outside (+x) the chain.
                centre = axles[i] + (0.2625 + g + 0.15, 0.1)
                cfg = stack.ControllerConfig(ALL, PATH, (Obstacle(*centre, 0.15),), hull)
                out = stack.step(st, stack.ControllerMemory(), cfg)
                w0.append(out.tractor_kinematic_ref[1])
                weights.append(out.chain_weight)
            assert weights[0] == 0.0 and weights[-1] == 1.0
            largest.append(np.abs(np.diff(w0)).max() / abs(gaps[1] - gaps[0]))
        assert largest[1] == pytest.approx(largest[0], rel=0.05), (i, largest)
        assert largest[1] < 150.0  # rad/s per m (measured 16, 38 and 102)


def test_elements_all_needs_the_hull():
    with pytest.raises(ValueError, match="hull for each of the 3 elements"):
        stack.ControllerConfig(ALL, PATH, ())
    with pytest.raises(ValueError, match="hull for each"):
        stack.ControllerConfig(ALL, PATH, (), robots.chain_hull(1))


def test_the_floor_keeps_its_direction_when_the_gradient_changes_sign():
    """Where the level set runs across the path, the floor keeps its previous direction,
    whichever sign J has (J flips as an obstacle passes beside an axle); where it runs
    along the path, the floor advances along it."""
    p, d = P0.potential, ALL.avoidance
    progress = np.array([1.0, 0.0])
    v_in = np.array([0.0, 0.02])  # nearly straight into the task: the floor must act
    for J, prev in ((np.array([0.0, 3.0]), (0.0, 0.0)), (np.array([0.0, -3.0]), (1.0, 0.0))):
        task = ca.ChainTask(2 * p.U_d, J, 1, 0, 0.1)
        out, sigma, f = ca.chain_avoid(v_in, task, progress, p, d, 0.15, 0.225, prev, 0)
        assert sigma == 1.0 and f == (1.0, 0.0)  # along the path, either sign of J
        assert out[0] == pytest.approx(0.15)
    for J in (np.array([3.0, 0.0]), np.array([-3.0, 0.0])):
        task = ca.ChainTask(2 * p.U_d, J, 1, 0, 0.1)
        out, _, f = ca.chain_avoid(v_in, task, progress, p, d, 0.15, 0.225, (0.0, -1.0), 0)
        assert f == (0.0, -1.0) and out[1] == pytest.approx(-0.15)  # kept, not flipped
    # No floor while a hitch term leads (dominant < 0).
    task = ca.ChainTask(2 * p.U_d, np.array([3.0, 0.0]), 1, -2, math.inf)
    out, _, f = ca.chain_avoid(np.array([0.02, 0.0]), task, progress, p, d, 0.15, 0.225)
    assert f == (0.0, 0.0) and out[1] == pytest.approx(0.0, abs=1e-12)


def hitch_task(gamma, p=P0.potential, obstacles=()):
    psi = chain.headings(0.3, np.radians(gamma))
    return ca.chain_task(0.0, 0.0, psi, P0.geometry, chain.Hull(robots.chain_hull(2)), obstacles,
                         p, ALL.avoidance)


def test_hitch_terms_sit_on_their_level_sets():
    """U = U_d at |gamma_i| = hitch_hold, U_d / onset_ratio at hold - band, and in between
    (-ln U)^(1/n) runs linearly in |gamma|; each hitch counts once, by its own index."""
    d, p = ALL.avoidance, P0.potential
    hold, band = math.degrees(d.hitch_hold), math.degrees(d.hitch_band)
    none = hitch_task((0.0, 0.0))
    assert none.terms == 0 and none.U == 0.0 and none.dominant == -1
    # Headings a whole turn apart: the hitch angle is the wrapped difference.
    psi = chain.headings(0.3, np.radians((0.0, 0.0)))
    psi[0] += 2 * math.pi + d.hitch_hold
    wrapped = ca.chain_task(0.0, 0.0, psi, P0.geometry, chain.Hull(robots.chain_hull(2)), (),
                            p, d)
    assert wrapped.U == pytest.approx(p.U_d, rel=1e-9) and wrapped.dominant == -2
    for gamma, dominant in (((hold, 0.0), -2), ((0.0, hold), -3), ((-hold, 0.0), -2),
                            ((0.0, -hold), -3)):
        t = hitch_task(gamma)
        assert t.U == pytest.approx(p.U_d, rel=1e-12) and t.terms == 1, gamma
        assert t.dominant == dominant and t.clearance == math.inf
    both = hitch_task((hold, hold - band / 2))
    assert both.terms == 2 and both.dominant == -2  # hitch 1's term is the larger
    s_d = (-math.log(p.U_d)) ** (1 / p.n)
    s_on = (-math.log(p.U_d / d.onset_ratio)) ** (1 / p.n)
    mid = math.exp(-((s_d + s_on) / 2) ** p.n)
    assert hitch_task((0.0, hold - band / 2)).U == pytest.approx(ca.faded(mid, p, d)[0],
                                                                   rel=1e-9)
    assert both.U == pytest.approx(p.U_d + ca.faded(mid, p, d)[0], rel=1e-9)
    assert hitch_task((hold - band - 1e-6, 0.0)).terms == 0
    # Past the hold the line goes on, s = s_d - (s_on - s_d) (|gamma| - hold) / band, down
    # to the potential's centre (s = 0), beyond which the term stays at U = 1.
    s = s_d - (s_on - s_d) * (115.0 - hold) / band
    assert hitch_task((115.0, 0.0)).U == pytest.approx(math.exp(-s ** p.n), rel=1e-9)
    assert hitch_task((170.0, 0.0)).U == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("n", [2, 4])
def test_hitch_and_element_gradients_hold_for_other_exponents(n):
    """The gradient of U_c against central differences, for eq. (20)'s n = 2 and n = 4."""
    p = dataclasses.replace(P0.potential, n=n)
    assert gradient_checks(np.random.default_rng(40 + n), P0.geometry, p, 300,
                           lambda rng: 0.15) >= 60


def beside(gap, side=1.0, radius=0.15):
    """An obstacle beside the tractor's tyres (chain straight along +x, tractor at 0)."""
    return Obstacle(0.0, side * (robots.pioneer().hull[1].half_width + gap + radius), radius)


def test_terms_count_pairs_in_range_and_the_largest_names_its_obstacle():
    psi = np.zeros(3)
    hull = chain.Hull(robots.chain_hull(2))
    far = Obstacle(10.0, 10.0, 0.15)
    t = ca.chain_task(0.0, 0.0, psi, P0.geometry, hull, (far, beside(0.16)), P0.potential,
                      ALL.avoidance)
    # The tyres' rectangle only: the chassis is 0.1325 m farther, out of range.
    assert t.terms == 1 and t.dominant == 1
    assert t.clearance == pytest.approx(0.16, abs=1e-12)
    a = ca.element_scale(0.15, ALL.avoidance.element_clearance, P0.potential)
    want = ca.faded(math.exp(-((0.16 + 0.15) / a) ** 2), P0.potential, ALL.avoidance)[0]
    assert t.U == pytest.approx(want, rel=1e-12)
    two = ca.chain_task(0.0, 0.0, psi, P0.geometry, hull, (beside(0.15), far, beside(0.2, -1)),
                        P0.potential, ALL.avoidance)
    assert two.terms == 2 and two.dominant == 0  # the nearer one, though listed first
    assert two.clearance == pytest.approx(0.15, abs=1e-12)


def test_hull_arrays_are_its_rectangles_bounding_circles_and_read_only():
    hull = chain.Hull(robots.chain_hull(2))
    for (e, rear, front, hw), el, reach in zip(hull.parts, hull.element, hull.reach, strict=True):
        corners = [math.hypot(x, y) for x in (rear, front) for y in (-hw, hw)]
        assert el == e and reach == pytest.approx(max(corners), rel=1e-15)
    for a in (hull.element, hull.rect, hull.reach):
        with pytest.raises(ValueError):
            a[0] = 0


def test_faded_is_zero_below_the_band_and_the_potential_above():
    p, d = P0.potential, ALL.avoidance
    assert ca.faded(p.U_d / d.onset_ratio * 0.5, p, d) == (0.0, 0.0)
    assert ca.faded(p.U_d, p, d) == (p.U_d, 1.0)
    assert ca.faded(0.5, p, d) == (0.5, 1.0)
    u, h = p.U_d / 3, 1e-9
    slope = (ca.faded(u + h, p, d)[0] - ca.faded(u - h, p, d)[0]) / (2 * h)
    assert ca.faded(u, p, d)[1] == pytest.approx(slope, rel=1e-6)


def test_the_floors_memory_follows_its_obstacle_and_its_release():
    p, d = P0.potential, ALL.avoidance
    progress = np.array([1.0, 0.0])  # tau = (0, +-1) runs across the path
    J = np.array([3.0, 0.0])
    task = ca.ChainTask(2 * p.U_d, J, 1, 0, 0.1)
    # Another obstacle's direction is not kept: compose takes the PoI law's side.
    _, _, f = ca.chain_avoid(np.array([0.0, 0.02]), task, progress, p, d, 0.15, 0.225,
                             (0.0, -1.0), 5)
    assert f == (0.0, 1.0)
    _, _, f = ca.chain_avoid(np.array([0.0, -0.02]), task, progress, p, d, 0.15, 0.225)
    assert f == (0.0, -1.0)
    # A kept direction partly along tau keeps its side.
    _, _, f = ca.chain_avoid(np.array([0.0, -0.02]), task, progress, p, d, 0.15, 0.225,
                             (0.6, 0.8), 0)
    assert f == (0.0, 1.0)
    # A small |J| still gives the floor its direction.
    small = ca.ChainTask(2 * p.U_d, np.array([0.5, 0.0]), 1, 0, 0.1)
    assert ca.chain_avoid(np.array([0.0, 0.02]), small, progress, p, d, 0.15, 0.225)[2] \
        == (0.0, 1.0)
    # Inactive (sigma = 0): v_in itself; the direction is kept above the release level
    # and dropped below it.
    v = np.array([0.01, 0.02])
    between = ca.ChainTask(p.U_d / 15, J, 1, 0, 0.3)  # U_d / release < U < U_d / onset
    out, sigma, f = ca.chain_avoid(v, between, progress, p, d, 0.15, 0.225, (0.6, 0.8), 0)
    assert out is v and sigma == 0.0 and f == (0.6, 0.8)
    below = ca.ChainTask(p.U_d / 30, J, 1, 0, 0.3)
    assert ca.chain_avoid(v, below, progress, p, d, 0.15, 0.225, (0.6, 0.8), 0)[2] == (0.0, 0.0)


def test_the_stack_feeds_the_chain_task_the_paper_laws_velocity_and_its_memory():
    """Step 5b, recomputed: chain_avoid on the PoI law's V with the memory's floor and
    obstacle, and the memory of the next step holds what it returned."""
    obs = Obstacle(*(chain.axle_positions(0.0, 0.0, np.zeros(3), P0.geometry)[1]
                     + (0.0, 0.2625 + 0.14 + 0.15)), 0.15)  # beside trailer 1, in range
    st = chain_state(0.0, 0.0, np.zeros(3))
    cfg = stack.ControllerConfig(ALL, PATH, (obs,), robots.chain_hull(2))
    for memory in (stack.ControllerMemory(),
                   stack.ControllerMemory(chain_floor=(0.6, -0.8), chain_dominant=0)):
        out = stack.step(st, memory, cfg)
        base = stack.step(st, memory, dataclasses.replace(cfg, params=P0))  # the paper's law
        m = st.marv
        task = ca.chain_task(m.x0, m.y0, m.psi, P0.geometry, cfg.hull_arrays, (obs,),
                             P0.potential, ALL.avoidance)
        cp = PATH.closest(*chain.poi_of(m.x0, m.y0, m.psi, P0.geometry), memory.path_s)
        v_cap = ALL.avoidance.max_speed_ratio * abs(ALL.path_speed)
        V, sigma, floor = ca.chain_avoid(base.poi_velocity_ref, task,
                                         np.array(paths.desired_velocity(cp, -1.0)),
                                         P0.potential, ALL.avoidance, abs(ALL.path_speed),
                                         v_cap, memory.chain_floor, memory.chain_dominant)
        assert sigma > 0.0 and out.chain_weight == sigma
        np.testing.assert_array_equal(out.poi_velocity_ref, V)
        assert out.memory.chain_floor == floor and out.memory.chain_dominant == 0
        assert out.chain_clearance == task.clearance


def test_with_the_papers_law_the_memory_carries_no_chain_state():
    obs = Obstacle(0.5, 0.5, 0.15)
    for params in (P0, ALL):
        cfg = stack.ControllerConfig(params, PATH, (obs,) if params is P0 else (),
                                     robots.chain_hull(2))
        out = stack.step(chain_state(0.0, 0.0, np.zeros(3)), stack.ControllerMemory(), cfg)
        assert out.memory.chain_floor == (0.0, 0.0) and out.memory.chain_dominant == -1
        assert out.chain_weight == 0.0 and out.chain_clearance == math.inf


def test_compose_with_a_finite_cap_and_a_zero_gradient_stays_finite():
    """Below U_d the primary rate is 0; with J = 0 too, the damped pseudo-inverse must not
    divide 0 by 0."""
    out, _ = avoidance.compose(np.zeros(2), 0.5 * P0.potential.U_d, np.array([0.1, 0.0]), 0.5,
                               1, P0.potential, 0.15, 0.225)
    np.testing.assert_array_equal(out, [0.1, 0.0])


def test_the_path_direction_counts_by_its_direction_only():
    """chain_avoid normalises `progress`: 0.1x, 1x or 10x it, and the 12 deg band edge
    (sin 11.4 deg = 0.198 < 0.2 < tan 11.4 deg), give one answer."""
    p, d = P0.potential, ALL.avoidance
    task = ca.ChainTask(2 * p.U_d, np.array([3.0, 0.0]), 1, 0, 0.1)  # tau = (0, 1)
    v_in = np.array([0.02, 0.0])
    for deg, want in ((17.5, (0.0, 1.0)), (11.4, (0.0, -1.0))):
        th = math.radians(deg)
        for scale in (0.1, 1.0, 10.0):
            progress = scale * np.array([math.cos(th), math.sin(th)])
            f = ca.chain_avoid(v_in, task, progress, p, d, 0.15, 0.225, (0.0, -1.0), 0)[2]
            assert f == want, (deg, scale)


def test_the_stack_hands_the_chain_task_its_memory_where_the_level_set_crosses_the_path():
    """Where the level set runs across the path, the floor's direction comes from the
    memory: the stack must pass the memory's floor and obstacle to chain_avoid. (A state
    found by a random search: trailer 1 against an obstacle, its level set nearly across
    the path.)"""
    psi = np.array([0.3157, -0.2352, -0.0785])
    st = chain_state(0.0, 0.0, psi)
    obs = Obstacle(-0.6149, 0.4309, 0.15)
    task = ca.chain_task(0.0, 0.0, psi, P0.geometry, chain.Hull(robots.chain_hull(2)), (obs,),
                         P0.potential, ALL.avoidance)
    poi = chain.poi_of(0.0, 0.0, psi, P0.geometry)
    ahead = np.array(paths.desired_velocity(PATH.closest(*poi, None), -1.0))
    jn = math.hypot(*task.J)
    tau = np.array([-task.J[1], task.J[0]]) / jn
    assert task.U > P0.potential.U_d and task.dominant == 0 and abs(tau @ ahead) < 0.1
    cfg = stack.ControllerConfig(ALL, PATH, (obs,), robots.chain_hull(2))
    outs = [stack.step(st, stack.ControllerMemory(chain_floor=tuple(s * tau), chain_dominant=0),
                       cfg) for s in (1.0, -1.0)]
    assert outs[0].memory.chain_floor == pytest.approx(tuple(tau))
    assert outs[1].memory.chain_floor == pytest.approx(tuple(-tau))
    assert not np.allclose(outs[0].poi_velocity_ref, outs[1].poi_velocity_ref)
    # Another obstacle's memory is not this one's: the PoI law's side is taken instead.
    other = stack.step(st, stack.ControllerMemory(chain_floor=tuple(-tau), chain_dominant=3),
                       cfg)
    fresh = stack.step(st, stack.ControllerMemory(), cfg)
    np.testing.assert_array_equal(other.poi_velocity_ref, fresh.poi_velocity_ref)


def test_hull_distances_are_each_rectangles_on_its_elements_pose():
    """Hull.distances places each rectangle on its own element's axle and heading, with
    leading batch dimensions, as footprint_distances does one rectangle at a time."""
    hull = chain.Hull(robots.chain_hull(2))
    rng = np.random.default_rng(9)
    axles, psi = rng.normal(size=(4, 3, 2)), rng.uniform(-3, 3, (4, 3))
    point = (0.3, -0.2)
    d = hull.distances(axles, psi, point)
    assert d.shape == (4, len(hull.parts))
    for t in range(4):
        for j, (e, *rect) in enumerate(hull.parts):
            want = chain.footprint_distances([axles[t, e]], [psi[t, e]], [rect], point)[0]
            assert d[t, j] == want


@pytest.mark.parametrize("shape", ["cylinder", "box"])
def test_a_pair_is_in_range_just_inside_the_onset_radius_of_its_bounding_circles(shape):
    """One rectangle about the tractor's axle (bounding radius hypot(0.3, 0.25)), an obstacle
    on its +x axis: 1 mm nearer than where the rectangle's and the obstacle's bounding circles
    meet the onset radius (U = U_d / onset_ratio), the pair is in range and its clearance is
    the surface gap; 1 mm farther, none is (clearance inf)."""
    p, d = P0.potential, P0.avoidance
    hull = chain.Hull(((0, -0.2, 0.3, 0.25),))
    reach = math.hypot(0.3, 0.25)
    if shape == "box":
        size = (0.4, 0.2)
        extra, half, radius = math.hypot(0.2, 0.1), 0.2, 0.0
    else:
        extra, half, radius = 0.0, 0.15, 0.15
    onset = ca.element_scale(radius, d.element_clearance, p) * (
        -math.log(p.U_d / d.onset_ratio)) ** (1.0 / p.n)
    psi = np.zeros(3)
    for step, in_range in ((-1e-3, True), (1e-3, False)):
        x = reach + extra + onset + step
        o = (Obstacle(x, 0.0, shape="box", size=size) if shape == "box"
             else Obstacle(x, 0.0, radius=radius))
        task = ca.chain_task(0.0, 0.0, psi, MarvGeometry(), hull, (o,), p, d)
        assert task.clearance == (pytest.approx(x - half - 0.3, abs=1e-12) if in_range
                                  else math.inf)
