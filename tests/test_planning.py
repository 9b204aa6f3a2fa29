"""The planner's model and its plans: exact kinematics, Dubins words, independently checked plans."""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import replace

import numpy as np
import pytest

from marv_mujoco.controllers import chain, footprints, maneuver
from marv_mujoco.controllers.params import MarvGeometry, Obstacle
from marv_mujoco.models import robots
from marv_mujoco.planning import (
    ChainStart,
    Goal,
    NoPlanError,
    Problem,
    check,
    collision,
    dubins,
    plan,
    propagate,
    search,
)
from marv_mujoco.planning.problem import Limits
from marv_mujoco.scenario.planner_table import PlannerSpec

DEG = math.pi / 180.0


def geometry(n: int) -> MarvGeometry:
    return MarvGeometry(hitch_offsets=(0.30, 0.28, 0.28, 0.28)[:n],
                        trailer_lengths=(0.455,) * n)


def problem(n=2, start=(3.8, 0.0, 0.0), goal=(0.0, -4.0, 90 * DEG), obstacles=(),
            bounds=(-6.0, 8.0, -7.0, 4.0), gamma=None, parked=True) -> Problem:
    return Problem(ChainStart.from_pose(start, np.zeros(n) if gamma is None else gamma),
                   Goal(*goal, parked=parked), tuple(obstacles), geometry(n),
                   chain.Hull(robots.chain_hull(n)),
                   Limits(0.15, 1.2, 0.33, 300 * DEG, 45 * DEG), bounds)


BAY = (Obstacle(-0.6, -2.0, 0.15), Obstacle(0.6, -2.0, 0.15))


def _slip(axles, psi, ds):
    """Largest sideways speed of any axle midpoint per metre of reference travel."""
    v = np.diff(axles, axis=0) / ds
    mid = 0.5 * (psi[1:] + psi[:-1])
    return float(np.abs(-np.sin(mid) * v[..., 0] + np.cos(mid) * v[..., 1]).max())


# -- the model -------------------------------------------------------------------------

@pytest.mark.parametrize("n", [1, 2, 4])
def test_inverse_heading_rates_undo_the_forward_ones(n):
    geom = geometry(n)
    links = tuple(zip(geom.hitch_offsets, geom.trailer_lengths, strict=True))
    rng = np.random.default_rng(n)
    for _ in range(20):
        psi = list(chain.headings(rng.uniform(-3, 3), rng.uniform(-1, 1, n)))
        u0, w0 = rng.uniform(-1, 1), rng.uniform(-1, 1)
        w = chain.heading_rates(u0, w0, psi, links)
        u, _w = chain.forward_transmission(u0, w0, chain.hitch_angles(np.array(psi)), geom)
        ub, wb = chain.inverse_heading_rates(u[-1], w[-1], psi, links)
        assert ub[0] == pytest.approx(u0, abs=1e-12) and wb == pytest.approx(w, abs=1e-12)
        ui, wi = chain.inverse_transmission(u[-1], w[-1], chain.hitch_angles(np.array(psi)), geom)
        assert ub == pytest.approx(ui, abs=1e-12) and wb == pytest.approx(wi, abs=1e-12)


@pytest.mark.parametrize("kappa", [-0.8, 0.0, 0.5])
def test_forward_primitive_drives_the_axle_on_its_arc_without_side_slip(kappa):
    geom = geometry(3)
    psi = chain.headings(0.3, np.array([0.2, -0.3, 0.1]))
    r = propagate.forward(np.array([1.0]), np.array([2.0]), psi[None], np.array([kappa]),
                          1.5, 0.01, geom)
    ax = r.axles[0, :, 0]
    if kappa:
        centre = np.array([1.0, 2.0]) + np.array([-math.sin(0.3), math.cos(0.3)]) / kappa
        assert np.hypot(*(ax - centre).T) == pytest.approx(abs(1 / kappa), abs=1e-12)
    else:
        assert np.abs(-math.sin(0.3) * (ax[:, 0] - 1) + math.cos(0.3) * (ax[:, 1] - 2)).max() < 1e-12
    assert r.psi[0, -1, 0] == pytest.approx(0.3 + kappa * 1.5, abs=1e-12)
    assert _slip(r.axles[0], r.psi[0], r.ds[0]) < 1e-3
    fine = propagate.forward(np.array([1.0]), np.array([2.0]), psi[None], np.array([kappa]),
                             1.5, 0.005, geom)
    assert _slip(fine.axles[0], fine.psi[0], fine.ds[0]) < 0.3 * _slip(r.axles[0], r.psi[0], r.ds[0]) \
        or _slip(r.axles[0], r.psi[0], r.ds[0]) < 1e-9  # finite differences converge: no slip
    # hitch geometry: each axle stays L_{i-1,0} + L_i behind its leader's along the two headings
    again = np.array([chain.axle_positions(*a[0], p, geom) for a, p in zip(r.axles[0], r.psi[0],
                                                                         strict=True)])
    assert np.abs(again - r.axles[0]).max() < 1e-12


@pytest.mark.parametrize("kappa", [-0.8, 0.0, 0.6])
def test_backward_primitive_drives_the_poi_on_its_arc_and_the_chain_follows(kappa):
    geom = geometry(2)
    psi = chain.headings(0.0, np.array([0.2, -0.1]))
    poi = chain.poi_of(0.0, 0.0, psi, geom)
    r = propagate.backward(np.array([poi[0]]), np.array([poi[1]]), np.array([math.pi]),
                           psi[None], np.array([kappa]), 2.0, 0.01, geom)
    assert np.abs(r.poi[0] - r.ref[0]).max() == 0.0
    # the PoI is b behind the last axle, the axles chained by the hitches
    rebuilt = np.array(chain.poi_of(*r.axles[0, 50, 0], r.psi[0, 50], geom))
    assert np.abs(rebuilt - r.poi[0, 50]).max() < 1e-12
    slip = _slip(r.axles[0], r.psi[0], r.ds[0])
    fine = propagate.backward(np.array([poi[0]]), np.array([poi[1]]), np.array([math.pi]),
                              psi[None], np.array([kappa]), 2.0, 0.005, geom)
    assert slip < 1e-3 and _slip(fine.axles[0], fine.psi[0], fine.ds[0]) < 0.3 * slip
    # the PoI's velocity is its path's tangent: (cos theta, sin theta) per metre
    v = np.diff(r.poi[0], axis=0) / r.ds[0]
    mid = 0.5 * (r.theta[0, 1:] + r.theta[0, :-1])
    assert np.abs(v - np.stack([np.cos(mid), np.sin(mid)], -1)).max() < 1e-4
    # the tractor's logged (u0, w0) are its axle's speed and yaw rate per metre
    d0 = np.hypot(*np.diff(r.axles[0, :, 0], axis=0).T) / r.ds[0]
    assert d0 == pytest.approx(np.abs(0.5 * (r.u0[0, 1:] + r.u0[0, :-1])), abs=1e-3)
    assert (r.u0[0] < 0).all()


def test_backing_straight_straightens_every_hitch():
    geom = geometry(3)
    psi = chain.headings(0.0, np.full(3, 30 * DEG))
    poi = chain.poi_of(0.0, 0.0, psi, geom)
    r = propagate.backward(np.array([poi[0]]), np.array([poi[1]]), np.array([psi[-1] + math.pi]),
                           psi[None], np.array([0.0]), 6.0, 0.02, geom)
    gam = np.abs(chain.hitch_angles_batch(r.psi[0])).max(axis=1)
    assert gam[-1] < 1e-3 * DEG and gam[-1] < gam[100] < gam[0] + 20 * DEG


# -- Dubins ------------------------------------------------------------------------------

def test_dubins_paths_land_on_the_goal_and_are_no_shorter_than_the_line():
    rng = np.random.default_rng(3)
    for _ in range(300):
        a = (*rng.uniform(-5, 5, 2), rng.uniform(-4, 4))
        b = (*rng.uniform(-5, 5, 2), rng.uniform(-4, 4))
        found = dubins.paths(a, b, 1.2)
        assert found, (a, b)
        length, pieces = found[0]
        end = dubins.drive(a, pieces)
        assert math.dist(end[:2], b[:2]) < 1e-6
        assert abs(math.remainder(end[2] - b[2], 2 * math.pi)) < 1e-6
        assert length >= math.dist(a[:2], b[:2]) - 1e-9
        assert all(abs(k) <= 1 / 1.2 + 1e-12 for k, _s in pieces)
        assert [f[0] for f in found] == sorted(f[0] for f in found)


def test_dubins_between_aligned_poses_is_the_line_and_a_u_turn_is_two_half_circles():
    (length, pieces), *_ = dubins.paths((0, 0, 0.3), (3 * math.cos(0.3), 3 * math.sin(0.3), 0.3), 1)
    assert length == pytest.approx(3.0) and pieces == [(0.0, pytest.approx(3.0))]
    length, _p = dubins.paths((0, 0, 0), (0, 4, math.pi), 2.0)[0]
    assert length == pytest.approx(2 * math.pi)


# -- plans -------------------------------------------------------------------------------

def independent_check(p: Plan_t, prob: Problem, clearance: float):
    """Recompute the plan's swept hull with chain.py and footprints, at every sample."""
    hull = prob.hull
    moved = np.hypot(*np.diff(p.axles, axis=0).T).max()
    assert moved <= 0.02 + 1e-9
    for o in prob.obstacles:
        if o.is_box:
            gap = footprints.hull_box_gaps(hull, p.axles, p.psi, o).min()
        else:
            gap = (hull.distances(p.axles, p.psi, (o.x, o.y)) - o.radius).min()
        assert gap >= clearance - 1e-9
    if prob.geometry.n_trailers:
        assert np.abs(chain.hitch_angles_batch(p.psi)).max() <= prob.limits.gamma + 1e-9
    poi = np.array([chain.poi_of(*a[0], s, prob.geometry) for a, s in zip(p.axles, p.psi,
                                                                        strict=True)])
    assert np.abs(poi - p.poi).max() < 1e-9
    g = prob.goal
    end, heading, at = p.poi[-1], p.psi[-1, -1], (g.x, g.y)
    if g.element == "tractor":  # the tractor where its straight chain puts it
        at, _psi = chain.place_by_poi(at, g.heading, np.zeros(prob.geometry.n_trailers),
                                      prob.geometry)
        end, heading = p.axles[-1, 0], p.psi[-1, 0]
    assert math.dist(end, at) <= 0.05
    assert abs(math.remainder(heading - g.heading, 2 * math.pi)) <= 0.05
    if g.parked and prob.geometry.n_trailers:
        assert np.abs(chain.hitch_angles_batch(p.psi[-1:])).max() <= 3 * DEG + 1e-9


Plan_t = object


@pytest.mark.parametrize("n", [0, 1, 2, 3, 4])
def test_every_chain_length_plans_into_the_bay_and_the_plan_checks_out(n):
    prob = problem(n, obstacles=BAY)
    p = plan(prob, PlannerSpec())
    independent_check(p, prob, PlannerSpec().clearance)
    man = p.maneuver
    assert man.length == pytest.approx(p.length) and p.cusps == len(man.legs) - 1
    # each leg starts where its reference point is: the axle forward, the PoI backward
    for seg, prev in zip(p.segments[1:], p.segments[:-1], strict=True):
        if seg.direction != prev.direction:
            k = int(np.argmin(np.hypot(*(p.poi - seg.points[0]).T)))
            ref = p.poi[k] if seg.direction == maneuver.BACKWARD else p.axles[k, 0]
            assert np.hypot(*(ref - seg.points[0])) < 1e-9 or seg.direction == maneuver.FORWARD


@pytest.mark.parametrize("n, parked", [(1, True), (2, True), (1, False)])
def test_a_tractor_goal_plan_ends_with_the_tractor_there_and_a_poi_goal_plan_does_not(n, parked):
    prob = problem(n, obstacles=BAY, parked=parked)
    tractor = Goal.of_element("tractor", 0.0, -4.0, 90 * DEG, parked, prob.geometry)
    span = sum(prob.geometry.hitch_offsets) + sum(prob.geometry.trailer_lengths) + \
        prob.geometry.poi_offset
    assert (tractor.x, tractor.y, tractor.heading) == pytest.approx((0.0, -4.0 - span, 90 * DEG))
    p = plan(replace(prob, goal=tractor), PlannerSpec())
    independent_check(p, replace(prob, goal=tractor), PlannerSpec().clearance)
    # The search's own tolerances, on the tractor (its 10 cm rollout, against the plan's 2 cm):
    # unparked, the PoI on its target with a bent hitch would leave the tractor turned by it.
    assert math.dist(p.axles[-1, 0], (0.0, -4.0)) <= search.POSITION_TOLERANCE + 0.005
    assert abs(math.remainder(p.psi[-1, 0] - 90 * DEG, 2 * math.pi)) <= \
        search.HEADING_TOLERANCE + 0.005
    if parked:  # the PoI goal at the same pose parks the tractor `span` m short of it
        q = plan(prob, PlannerSpec())
        assert q.axles[-1, 0] == pytest.approx((0.0, -4.0 + span), abs=0.1)


def random_map(seed: int, n: int):
    rng = np.random.default_rng(seed)
    while True:
        obs = []
        for _ in range(8):
            c = rng.uniform(-5, 5, 2)
            if rng.random() < 0.6:
                obs.append(Obstacle(*c, rng.uniform(0.15, 0.35)))
            else:
                obs.append(Obstacle(*c, shape="box", size=(rng.uniform(0.5, 2.0), 0.2),
                                    yaw=rng.uniform(0, math.pi)))
        start = (*rng.uniform(-4, 4, 2), rng.uniform(-math.pi, math.pi))
        goal = (*rng.uniform(-4, 4, 2), rng.uniform(-math.pi, math.pi))
        prob = problem(n, start=start, goal=goal, obstacles=obs, bounds=(-7, 7, -7, 7))
        try:
            return prob, plan(prob, PlannerSpec(budget=1.0))
        except NoPlanError:
            continue


@pytest.mark.parametrize("seed", range(6))
def test_plans_on_random_maps_are_clear_within_the_limits_and_reach_the_goal(seed):
    prob, p = random_map(seed, 1 + seed % 3)
    independent_check(p, prob, PlannerSpec().clearance)


def test_the_same_problem_gives_the_same_plan_bit_for_bit():
    prob, p = random_map(11, 2)
    q = plan(prob, PlannerSpec(budget=1.0))
    assert np.array_equal(p.axles, q.axles) and np.array_equal(p.psi, q.psi)
    assert [s.direction for s in p.segments] == [s.direction for s in q.segments]


def test_an_enclosed_goal_ends_without_a_plan_within_the_budget():
    walls = [Obstacle(0.0, -4.0 + dy, shape="box", size=(6.2, 0.2)) for dy in (-1.5, 1.5)]
    walls += [Obstacle(dx, -4.0, shape="box", size=(0.2, 3.2)) for dx in (-3.0, 3.0)]
    t = time.perf_counter()
    with pytest.raises(NoPlanError, match="enclosed"):
        plan(problem(2, goal=(0.0, -4.0, 0.0), obstacles=walls), PlannerSpec(budget=4.0))
    assert time.perf_counter() - t < 4.0
    # a 0.5 m gap that the PoI's cells pass and the chain (0.4 m wide, 0.1 m clearance
    # each side) does not: the search runs until the budget ends it
    walls[0] = Obstacle(-0.3, -5.5, shape="box", size=(5.6, 0.2))
    t = time.perf_counter()
    with pytest.raises(NoPlanError, match="budget of 1 s"):
        plan(problem(2, goal=(0.0, -4.0, 0.0), obstacles=walls), PlannerSpec(budget=1.0))
    assert time.perf_counter() - t < 1.0 + 0.5


def test_the_budget_bounds_the_search():
    with pytest.raises(NoPlanError, match="budget of 0.001 s"):
        plan(problem(2, obstacles=BAY, goal=(0.0, -4.0, -90 * DEG)), PlannerSpec(budget=1e-3))


def test_an_expansion_cap_ends_the_search_the_same_way_on_any_machine():
    walls = [Obstacle(0.0, -4.0 + 1.5, shape="box", size=(6.2, 0.2)),
             Obstacle(-0.3, -5.5, shape="box", size=(5.6, 0.2))]  # the 0.5 m gap of above
    walls += [Obstacle(dx, -4.0, shape="box", size=(0.2, 3.2)) for dx in (-3.0, 3.0)]
    prob = problem(2, goal=(0.0, -4.0, 0.0), obstacles=walls)
    for _ in range(2):
        with pytest.raises(NoPlanError, match=r"max_expansions = 40 nodes expanded"):
            plan(prob, PlannerSpec(max_expansions=40, budget=60.0))
    assert plan(problem(2, obstacles=BAY), PlannerSpec(max_expansions=2000)).expansions <= 2000 + 8


def test_a_start_in_collision_has_no_plan():
    with pytest.raises(NoPlanError, match="start overlaps"):
        plan(problem(2, obstacles=(Obstacle(3.5, 0.0, 0.2),)), PlannerSpec())


def test_a_start_past_the_hitch_limit_or_near_an_obstacle_is_left_no_worse():
    # a replan starts where the chain is: bent past the planned limit, near a pillar
    spec = PlannerSpec()
    prob = problem(2, gamma=np.array([52 * DEG, 0.0]), obstacles=BAY + (Obstacle(3.8, -0.45, 0.1),))
    p = plan(prob, spec)
    gap0, _g = check.margins(check.rollout_plan(prob, [], 0.02), prob)
    assert 0.0 < gap0[0] < spec.clearance
    gap, gam = check.margins(check.rollout_plan(prob, [], 0.02), prob)
    assert gam[0] > prob.limits.gamma
    # the plan's own samples: no worse than the start until both limits first hold, then held
    gaps, gams = [], []
    for a, s in zip(p.axles, p.psi, strict=True):
        one = check.Rolled(np.zeros(1), np.ones(1), a[None], s[None], np.zeros((1, 2)), ())
        g, h = check.margins(one, prob)
        gaps.append(g[0])
        gams.append(h[0])
    gaps, gams = np.array(gaps), np.array(gams)
    met = np.nonzero((gaps >= spec.clearance) & (gams <= prob.limits.gamma))[0][0]
    assert (gaps[:met] >= gap[0] - 0.08 - 1e-9).all() and (gams[:met] <= gam[0] + DEG).all()
    assert (gaps[met:] >= spec.clearance - 1e-9).all()
    assert (gams[met:] <= prob.limits.gamma + 1e-9).all()
    assert p.s[met] < 2.0


def test_a_node_gets_its_dubins_distance_only_when_it_comes_up_and_the_plan_is_the_same(
        monkeypatch):
    """Queued at the grid distance (a lower bound) and given the Dubins term on the way
    out, the nodes come up in the order of keys computed at every push: the same plan,
    bit for bit, for fewer distances to go."""
    calls = []
    cost_to_go = search._Search.cost_to_go

    def counted(self, n):
        calls.append(1)
        return cost_to_go(self, n)

    def eager_push(self, n):  # the key computed at every push, as before
        n.cell = self.key(n)
        if self.best.get(n.cell, math.inf) <= n.g:
            return
        self.best[n.cell] = n.g
        n.h = self.cost_to_go(n)
        self.nodes.append(n)
        heapq.heappush(self.heap, (n.g + 2.0 * n.h, len(self.nodes) - 1))

    monkeypatch.setattr(search._Search, "cost_to_go", counted)
    prob = problem(1, obstacles=BAY, goal=(0.0, -4.0, -90 * DEG))  # some 300 nodes expanded
    lazy = plan(prob, PlannerSpec())
    lazy_calls = len(calls)
    monkeypatch.setattr(search._Search, "push", eager_push)
    calls.clear()
    eager = plan(prob, PlannerSpec())
    assert lazy.expansions == eager.expansions > 2 * search.EXPAND_BATCH
    for a in ("s", "direction", "axles", "psi", "poi"):
        assert np.array_equal(getattr(lazy, a), getattr(eager, a))
    assert lazy_calls < 0.8 * len(calls)


def test_the_search_box_gap_is_exact_wherever_it_can_decide_and_a_lower_bound_elsewhere():
    boxes = (Obstacle(1.0, 0.3, shape="box", size=(2.0, 0.2), yaw=0.4),
             Obstacle(-0.5, -0.8, shape="box", size=(0.6, 0.6), yaw=1.1))
    prob = problem(2, obstacles=boxes)
    world = collision.World.of(prob, 0.1)
    rng = np.random.default_rng(3)
    b = 60
    r = propagate.forward(rng.uniform(-2, 3, b), rng.uniform(-2, 2, b),
                     rng.uniform(-math.pi, math.pi, (b, 3)), rng.uniform(-1, 1, b), 0.5, 0.1,
                     prob.geometry)
    corners = collision.hull_corners(r.axles, r.psi, prob.hull)
    got = collision._box_gaps(corners, world)
    exact = np.min([footprints.polygon_gap(corners, footprints.box_corners(o)).min(axis=-1)
                    for o in boxes], axis=0)
    decides = exact < world.clearance + collision.NEAR
    assert 0 < decides.sum() < decides.size
    assert np.array_equal(got[decides], exact[decides])
    assert (got <= exact + 1e-12).all()
    assert (got[~decides] >= world.clearance + collision.NEAR).all()
