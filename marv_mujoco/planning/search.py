"""Hybrid A* over the whole chain, with Dubins shots to the goal.

A node is the chain (tractor axle, every heading) plus the driven point's
travel heading and the direction it arrived in. From each node five arcs of
one length (curvatures -k..k) are rolled out forward and five backward
(``propagate``); each that keeps the clearance and the limits (``collision``)
becomes a child, unless a cheaper node already holds its cell: the PoI's
position cell, the last trailer's heading and the chain's total bend. Nodes
are expanded cheapest first by cost so far plus the grid distance of the PoI
to the goal (``heuristic``). From promising nodes a Dubins path of the driven
point to the goal, ending on a straight of ``settle_length`` (where the
hitches straighten), is rolled out and checked; the first that arrives
within the tolerances ends the search. The result is rolled out again at
2 cm and checked independently (``check``) before it is returned.

Ties are broken by insertion order: the same problem gives the same plan,
bit for bit, whatever the seed (the search draws nothing at random).
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, replace

import numpy as np

from marv_mujoco import goal_element
from marv_mujoco.controllers import chain

from . import check, dubins, propagate
from .collision import World, feasible, gaps
from .heuristic import grid_distance
from .problem import ChainStart, NoPlanError, Plan, Problem

SEARCH_STEP = 0.1  # m of reference travel between the search's samples
FINAL_STEP = 0.02  # m, the plan's samples
POSITION_TOLERANCE = 0.03  # m, how close the planned goal element (PoI or tractor) ends
HEADING_TOLERANCE = 0.03  # rad
TURNS = (-1.0, -0.5, 0.0, 0.5, 1.0)  # primitive curvatures, as fractions of the sharpest
NO_TRAILER_CURVATURE = 2.0  # 1/m, the sharpest turn planned for a tractor alone
SHOT_EVERY = 8  # expansions between Dubins shots from nodes that are not the best yet
SHOT_STEP = 0.1  # m, the shots' first, coarse rollout (the plan is rolled out again at 2 cm)
EXPAND_BATCH = 8  # nodes expanded together, cheapest first (one batched rollout)
SHOT_RADIUS = 3.0  # m beyond the settling straight within which every node shoots
SHOT_CELL = 0.5  # m, near the goal a node shoots if no node of its cell has
# How much worse than the start the relieved first moves may be: m of gap (more than half a
# search step between samples), rad of hitch angle.
RELIEF_SLACK = (0.08, 1.0 * math.pi / 180.0)
SHOTS = 3  # Dubins candidates tried per shot, shortest first


@dataclass
class _Node:
    x0: float
    y0: float
    psi: np.ndarray
    theta: float  # the driven point's travel heading (backward: the PoI's)
    direction: int  # +1 / -1: how it was reached; 0 at the start
    g: float
    parent: int
    move: tuple  # (direction, curvature, length) from the parent
    breach: bool = False  # its chain breaks the clearance or the hitch limit (a replan's start)
    cell: tuple = ()  # its search cell: set once, when pushed
    h: float = math.nan  # its distance to go, m: set once, when it first comes up (``pop``)
    poi: tuple = ()  # its PoI, m, world: set once, when first asked (``_Search.poi``)

    @property
    def reverse_heading(self) -> float:
        """Rad, the PoI's travel heading backward: kept on a backward leg, else straight back."""
        return self.theta if self.direction < 0 else float(self.psi[-1]) + math.pi


def sharpest_curvature(problem: Problem, spec) -> float:
    """1/m: the sharpest primitive's curvature (``spec.turn_fraction`` of the steady limit)."""
    if problem.geometry.n_trailers == 0:
        return NO_TRAILER_CURVATURE
    return spec.turn_fraction * chain.curvature_for_gamma_limit(problem.limits.gamma,
                                                                problem.geometry)


class _Search:
    def __init__(self, problem: Problem, spec):
        self.p, self.spec = problem, spec
        self.geom = problem.geometry
        self.kmax = sharpest_curvature(problem, spec)
        self.length = 2.0 * spec.resolution
        self.world = World.of(problem, spec.clearance)
        self.h = grid_distance(problem, spec.clearance, spec.resolution)
        hull_reach = float(np.max(problem.hull.reach))
        self.reach = sum(problem.geometry.hitch_offsets) + sum(problem.geometry.trailer_lengths) \
            + problem.geometry.poi_offset + 2 * hull_reach + spec.clearance
        self.nodes: list[_Node] = []
        self.best: dict[tuple, float] = {}
        self.heap: list = []
        g = problem.goal
        self.goal_axle, _ = chain.place_by_poi((g.x, g.y), g.heading,
                                               np.zeros(self.geom.n_trailers), self.geom)
        self.expansions = 0
        self.shot_cells: set[tuple] = set()
        self.relieved: World | None = None  # the start's relief, for the first moves
        self.settle = max(1, self.geom.n_trailers) * spec.settle_length

    # -- state helpers --------------------------------------------------------------
    def poi(self, n: _Node) -> tuple[float, float]:
        if not n.poi:  # the key, the distance to go, the shots and a backward rollout ask
            n.poi = chain.poi_of(n.x0, n.y0, n.psi, self.geom)
        return n.poi

    def key(self, n: _Node) -> tuple:
        px, py = self.poi(n)
        c, bins = self.spec.resolution, self.spec.heading_bins
        return (math.floor(px / c), math.floor(py / c),
                math.floor((n.psi[-1] % (2 * math.pi)) / (2 * math.pi) * bins),
                math.floor((n.psi[0] - n.psi[-1]) / (4 * 2 * math.pi) * bins), n.direction)

    def cost_to_go(self, n: _Node) -> float:
        """The grid distance of the PoI, or the shorter Dubins path into the goal if longer.

        The Dubins term (the PoI backward into the settling straight, or
        forward) sees the heading the chain must arrive with, which the grid
        distance does not: without it the search fills the goal's
        neighbourhood with nodes facing the wrong way.
        """
        px, py = self.poi(n)
        g = self.p.goal
        r, settle = 1.0 / self.kmax, self.settle
        back = g.heading + math.pi
        nh = math.inf
        for th, gh in ((float(n.psi[-1]) + math.pi, back), (float(n.psi[-1]), g.heading)):
            pre = (g.x - settle * math.cos(gh), g.y - settle * math.sin(gh), gh)
            nh = min(nh, dubins.shortest((px, py, th), pre, r) + settle)
        return max(self.h.at(px, py), nh if math.isfinite(nh) else 0.0)

    def push(self, n: _Node) -> None:
        """Queue n unless a node as cheap holds its cell, at the grid distance's bound.

        The distance to go is at least the grid distance, and most nodes pushed
        never come up: ``pop`` adds the Dubins term only to those that do.
        """
        n.cell = self.key(n)
        if self.best.get(n.cell, math.inf) <= n.g:
            return
        self.best[n.cell] = n.g
        self.nodes.append(n)
        heapq.heappush(self.heap, (n.g + 2.0 * self.h.at(*self.poi(n)), len(self.nodes) - 1))

    def pop(self) -> int | None:
        """The index of the cheapest node to expand next (None: the heap is empty).

        Its key is g + 2 h (ties: the older node first). A node queued at its
        lower bound gets its distance to go when it first comes up, and goes
        back unless its key stays the least: so nodes come up in the order of
        their keys, exactly as if every key had been computed at the push.
        """
        while self.heap:
            f, idx = heapq.heappop(self.heap)
            n = self.nodes[idx]
            if self.best.get(n.cell, math.inf) < n.g:
                continue
            if math.isnan(n.h):
                n.h = self.cost_to_go(n)
                key = n.g + 2.0 * n.h
                if key > f:
                    heapq.heappush(self.heap, (key, idx))
                    continue
            return idx
        return None

    # -- rollouts -------------------------------------------------------------------
    def rollout(self, n: _Node, direction: int, kappa, length: float, ds: float):
        return self.rollout_many([n] * len(kappa), direction, kappa, length, ds)

    def rollout_many(self, nodes, direction: int, kappa, length: float, ds: float):
        """One rollout per (node, curvature) pair, nodes[i] with kappa[i]."""
        psi = np.array([n.psi for n in nodes])
        if direction > 0:
            return propagate.forward(np.array([n.x0 for n in nodes]),
                                     np.array([n.y0 for n in nodes]), psi, kappa, length, ds,
                                     self.geom)
        poi = np.array([self.poi(n) for n in nodes])
        theta = np.array([n.reverse_heading for n in nodes])
        return propagate.backward(poi[:, 0], poi[:, 1], theta, psi, kappa, length, ds, self.geom)

    def child(self, n: _Node, idx: int, r, k: int, direction: int, kappa: float,
              length: float, breach: bool = False) -> _Node:
        g = n.g + length * (1.0 if direction > 0 else self.spec.reverse_cost)
        if n.direction and n.direction != direction:
            g += self.spec.cusp_cost
        return _Node(float(r.axles[k, -1, 0, 0]), float(r.axles[k, -1, 0, 1]), r.psi[k, -1].copy(),
                     float(r.theta[k, -1]), direction, g, idx, (direction, kappa, length),
                     breach)

    def expand(self, idxs: list[int]) -> None:
        """Expand several nodes at once: one batched rollout per direction."""
        relieved = [i for i in idxs if self.nodes[i].breach]
        if relieved:
            self._expand(relieved, self.relieved)
        idxs = [i for i in idxs if not self.nodes[i].breach]
        if idxs:
            self._expand(idxs, self.world)

    def _expand(self, idxs: list[int], base: World) -> None:
        nodes = [self.nodes[i] for i in idxs]
        centres = np.array([(n.x0, n.y0) for n in nodes])
        mid = centres.mean(axis=0)
        spread = float(np.hypot(*(centres - mid).T).max())
        world = base.near(mid, self.reach + self.length + spread)
        turns = self.kmax * np.array(TURNS)
        kappa = np.tile(turns, len(nodes))
        owners = np.repeat(np.arange(len(nodes)), len(turns))
        for direction in (1, -1):
            r = self.rollout_many([nodes[o] for o in owners], direction, kappa, self.length,
                                  SEARCH_STEP)
            ok = feasible(r, world)
            if base is self.relieved:
                end = gaps(r, world)[:, -1]
                gam = np.abs(r.psi[:, -1, :-1] - r.psi[:, -1, 1:])
                breach = (end < self.spec.clearance) | (gam.max(axis=1, initial=0.0)
                                                        > self.p.limits.gamma)
            else:
                breach = np.zeros(len(ok), bool)
            for k in np.nonzero(ok)[0]:
                o = int(owners[k])
                self.push(self.child(nodes[o], idxs[o], r, int(k), direction, float(kappa[k]),
                                     self.length, bool(breach[k])))

    # -- the goal -------------------------------------------------------------------
    def arrived(self, n: _Node) -> bool:
        """Whether n is at the goal: its element's pose within the tolerances, parked if asked.

        A tractor goal's target is the PoI of its straight chain (``Goal.of_element``):
        the tractor must still be at its own goal, ``goal_axle``, facing the heading.
        """
        g, psi = self.p.goal, n.psi
        (x, y), heading = goal_element.element_pose(g.element, (n.x0, n.y0), psi, self.poi(n))
        gx, gy = self.goal_axle if g.element == goal_element.TRACTOR else (g.x, g.y)
        if math.hypot(x - gx, y - gy) > POSITION_TOLERANCE:
            return False
        if abs(math.remainder(heading - g.heading, 2 * math.pi)) > HEADING_TOLERANCE:
            return False
        gam = np.abs(psi[:-1] - psi[1:])
        return not (g.parked and gam.size and gam.max() > self.spec.goal_gamma)

    def shots(self, n: _Node):
        """Candidate move lists from n to the goal, shortest first (at most two per direction)."""
        g, r = self.p.goal, 1.0 / self.kmax
        settle = self.settle
        out = []
        px, py = self.poi(n)
        theta = n.reverse_heading
        back = g.heading + math.pi
        pre = (g.x - settle * math.cos(back), g.y - settle * math.sin(back), back)
        for length, pieces in dubins.paths((px, py, theta), pre, r)[:2]:
            out.append((length, [(-1, k, s) for k, s in pieces] + [(-1, 0.0, settle)]))
        ax, ay = self.goal_axle
        fs = 2.0 * settle
        pre = (ax - fs * math.cos(g.heading), ay - fs * math.sin(g.heading), g.heading)
        for length, pieces in dubins.paths((n.x0, n.y0, float(n.psi[0])), pre, r)[:2]:
            out.append((length, [(1, k, s) for k, s in pieces] + [(1, 0.0, fs)]))
        return [m for m in sorted(out, key=lambda e: e[0]) if self.open_path(n, m[1])][:SHOTS]

    def open_path(self, n: _Node, moves) -> bool:
        """Whether the driven point's path stays in the heuristic's open cells."""
        if moves[0][0] > 0:
            pose = (n.x0, n.y0, float(n.psi[0]))
        else:
            px, py = self.poi(n)
            pose = (px, py, n.reverse_heading)
        for _d, k, length in moves:
            for s in np.arange(SHOT_STEP, length + 1e-9, SHOT_STEP):
                x, y, _th = dubins.drive(pose, [(k, s)])
                if not math.isfinite(self.h.at(x, y)):
                    return False
            pose = dubins.drive(pose, [(k, length)])
        return True

    def try_shots(self, idxs: list[int]):
        """The first of the shots from these nodes that arrives, as (node, moves), or None.

        Every candidate of one direction is rolled out in one batch, piece by
        piece (each row its own curvature and length, the shorter rows padded
        with pieces of zero length).
        """
        idxs = [i for i in idxs if not self.nodes[i].breach]
        cands = [(i, moves) for i in idxs for _l, moves in self.shots(self.nodes[i])]
        ok = np.zeros(len(cands), bool)
        for direction in (1, -1):
            rows = [k for k, (_i, m) in enumerate(cands) if m[0][0] == direction]
            if not rows:
                continue
            nodes = [self.nodes[cands[k][0]] for k in rows]
            pieces = max(len(cands[k][1]) for k in rows)
            good = np.ones(len(rows), bool)
            for j in range(pieces):
                kappa = np.array([cands[k][1][j][1] if j < len(cands[k][1]) else 0.0
                                  for k in rows])
                length = np.array([cands[k][1][j][2] if j < len(cands[k][1]) else 0.0
                                   for k in rows])
                r = self.rollout_many(nodes, direction, kappa, length, SHOT_STEP)
                good &= feasible(r, self.world)
                if not good.any():
                    break
                nodes = [self.child(n, -1, r, b, direction, float(kappa[b]), 0.0)
                         for b, n in enumerate(nodes)]
            for b, k in enumerate(rows):
                ok[k] = good[b] and self.arrived(nodes[b])
        for k in np.nonzero(ok)[0]:
            return cands[k]
        return None

    def new_shot_cell(self, n: _Node, h: float) -> bool:
        """Whether n is near the goal, in a coarse cell (SHOT_CELL, 12 headings) not shot from."""
        if h >= self.settle + SHOT_RADIUS:
            return False
        px, py = self.poi(n)
        cell = (math.floor(px / SHOT_CELL), math.floor(py / SHOT_CELL),
                math.floor((n.psi[-1] % (2 * math.pi)) / (math.pi / 6)), n.direction)
        if cell in self.shot_cells:
            return False
        self.shot_cells.add(cell)
        return True

    def moves_to(self, idx: int) -> list:
        out = []
        while idx > 0:
            out.append(self.nodes[idx].move)
            idx = self.nodes[idx].parent
        return out[::-1]


def _merge(moves: list) -> list:
    """Consecutive moves of one direction and curvature as one."""
    out = []
    for m in moves:
        if out and out[-1][0] == m[0] and out[-1][1] == m[1]:
            out[-1] = (m[0], m[1], out[-1][2] + m[2])
        else:
            out.append(m)
    return out


def _relief(s: _Search, spec) -> check.Relief:
    """The start's tolerated breach (none if it keeps every limit), and the search's relieved world.

    Raises:
        NoPlanError: the start overlaps an obstacle or leaves the map.
    """
    gap, gam = (float(a[0]) for a in check.margins(check.rollout_plan(s.p, [], FINAL_STEP), s.p))
    if gap < 0.0:
        raise NoPlanError(f"the start overlaps an obstacle or leaves the map (gap {gap:.3f} m)")
    if gap >= spec.clearance and gam <= s.p.limits.gamma:
        return check.Relief()
    relief = check.Relief(min(spec.clearance, max(0.0, gap - RELIEF_SLACK[0])),
                          max(s.p.limits.gamma, gam + RELIEF_SLACK[1]))
    s.relieved = replace(s.world, clearance=relief.clearance, gamma=relief.gamma)
    return relief


def plan(problem: Problem, spec) -> Plan:
    """Plan the chain from the problem's start to its goal.

    Args:
        problem: start, goal, obstacles, chain and limits.
        spec: the ``scenario.planner_table.PlannerSpec``.

    Returns:
        The plan, checked at 2 cm by ``check.verify``.

    Raises:
        NoPlanError: the start overlaps an obstacle or leaves the map, the goal's
            parked chain breaks a limit, the budget ran
            out, or no plan exists at this resolution (an enclosed goal, say).
    """
    t0 = time.perf_counter()
    s = _Search(problem, spec)
    st = problem.start
    psi = np.array(st.psi, float)
    start = _Node(st.x, st.y, psi, float(psi[-1]) + math.pi, 0, 0.0, -1, ())
    relief = _relief(s, spec)
    start.breach = s.relieved is not None
    g = problem.goal
    if g.parked:
        ax, psi_g = chain.place_by_poi((g.x, g.y), g.heading, np.zeros(s.geom.n_trailers), s.geom)
        at_goal = replace(problem, start=ChainStart(float(ax[0]), float(ax[1]), tuple(psi_g)))
        problems = check.violations(check.rollout_plan(at_goal, [], FINAL_STEP), at_goal,
                                    spec.clearance)
        if problems:
            raise NoPlanError(f"the chain parked at the goal breaks the plan's limits: "
                              f"{problems[0]}")
    if not math.isfinite(s.h.at(*s.poi(start))):
        raise NoPlanError("the goal is enclosed: no path of free cells leads to it from the "
                          "start's PoI")
    start.cell, start.h = s.key(start), s.cost_to_go(start)
    s.nodes.append(start)
    s.best[start.cell] = 0.0
    s.heap.append((start.h, 0))
    best_h = math.inf
    rejected = 0
    while s.heap:
        if time.perf_counter() - t0 > spec.budget:
            raise NoPlanError(f"no plan within the budget of {spec.budget:g} s "
                              f"({s.expansions} nodes expanded)")
        if spec.max_expansions and s.expansions >= spec.max_expansions:
            raise NoPlanError(f"no plan within planner.max_expansions = {spec.max_expansions} "
                              f"nodes expanded ({time.perf_counter() - t0:.2f} s)")
        batch, shooters = [], []
        while len(batch) < EXPAND_BATCH:
            idx = s.pop()
            if idx is None:
                break
            n = s.nodes[idx]
            s.expansions += 1
            batch.append(idx)
            h = n.h
            if h < best_h or s.expansions % SHOT_EVERY == 0 or s.new_shot_cell(n, h):
                best_h = min(best_h, h)
                shooters.append(idx)
        found = s.try_shots(shooters) if shooters else None
        if found is not None:
            moves = _merge(s.moves_to(found[0]) + found[1])
            out = check.rollout_plan(problem, moves, FINAL_STEP)
            if not check.violations(out, problem, spec.clearance, relief):
                return check.to_plan(out, moves, time.perf_counter() - t0, s.expansions)
            rejected += 1
        if batch:
            s.expand(batch)
    extra = f"; {rejected} candidate(s) failed the 2 cm check" if rejected else ""
    raise NoPlanError(f"no plan reaches the goal: all {s.expansions} reachable cells searched "
                      f"(the goal may be enclosed){extra}")
