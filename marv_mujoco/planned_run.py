"""A planned path in the loop: the first plan, when to replan, and every plan made.

The runner (``runner.simulate``) plans once before the first control period
and asks :meth:`Replanner.why` every period whether the plan still holds. It
replans from the measured state when (``[planner] replan`` on):

* a newly confirmed perceived obstacle comes within ``planner.clearance`` of
  the swept hull of what is left of the plan;
* the measured reference point (the PoI where the plan reverses, the
  tractor's axle where it drives forward) lies farther than
  ``replan_path_error`` from the plan's samples of it, or a hitch angle
  differs from the planned one at the current progress by more than
  ``replan_gamma_error``;
* the reference element advanced less than ``run.stall_fraction`` of
  ``|V_e|`` over half of ``run.stall_time`` (so before the judge's own stall),
  farther than ``planner.resolution`` from the plan's end.

A planner that finds no plan (``planning.NoPlanError``), or that takes longer
than ``planner.budget``, and a run past ``planner.max_replans``, end the run
``no_plan`` (``status``) with the reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marv_mujoco.controllers import chain, footprints
from marv_mujoco.models import robots
from marv_mujoco.planning.from_scenario import chain_start, problem_from_scenario
from marv_mujoco.planning.problem import ChainStart, NoPlanError, Plan

# m: a confirmed obstacle this close to one the plan was made around is that one.
SAME_OBSTACLE = 0.25


@dataclass(frozen=True)
class PlanRecord:
    """One plan a run made.

    Attributes:
        version: 0 for the first plan, then one more per replan (``plan_version``).
        t: s, the instant it was made for.
        row: the first log row that follows it.
        plan: the plan.
        why: what made it ("start", or the replan's trigger).
    """

    version: int
    t: float
    row: int
    plan: Plan
    why: str


def default_planner(problem, spec) -> Plan:
    """``planning.plan``, looked up at each call (a test may monkeypatch it)."""
    from marv_mujoco import planning

    return planning.plan(problem, spec)


def _gap(o, hull: chain.Hull, axles: np.ndarray, psi: np.ndarray) -> float:
    """m, the least signed distance of the swept hull to an obstacle's footprint."""
    if not len(axles):
        return math.inf
    return float(footprints.hull_gaps(hull, axles, psi, o).min())


class Replanner:
    """The plans of one planned run.

    Args:
        sc: a scenario with ``[path] kind = "planned"``.
        planner: ``(problem, spec) -> Plan`` raising ``NoPlanError``; by default
            ``planning.plan``.

    Attributes:
        records: every plan made, in order (``PlanRecord``).
    """

    def __init__(self, sc, planner=None):
        self.sc, self.spec = sc, sc.planner
        self.planner = default_planner if planner is None else planner
        self.records: list[PlanRecord] = []
        self.obstacles: tuple = ()  # what the current plan was made around
        self.gamma = np.zeros((0, 0))  # the current plan's hitch angles, rad
        self.hull = chain.Hull(robots.chain_hull(sc.controller.geometry.n_trailers))
        self.geometry = sc.controller.geometry
        steps = sc.run.stall_time / sc.controller.sample_time
        self.stall_rows = max(1, round(0.5 * steps))
        self.stall_need = sc.run.stall_fraction * abs(sc.controller.path_speed) \
            * 0.5 * sc.run.stall_time

    @property
    def plan(self) -> Plan:
        """The plan in force."""
        return self.records[-1].plan

    @property
    def version(self) -> int:
        """The plan in force's version."""
        return self.records[-1].version

    def first(self, start: ChainStart, obstacles) -> Plan:
        """The plan at the start of the run (before its first period).

        Raises:
            NoPlanError: no plan within the budget; the message is the reason.
        """
        return self._make(start, obstacles, 0.0, 0, "start")

    def replan(self, marv, obstacles, t: float, row: int, why: str) -> Plan:
        """A new plan from the measured chain `marv` (a ``state.MarvState``).

        Raises:
            NoPlanError: no plan within the budget, or past ``planner.max_replans``.
        """
        done = len(self.records) - 1
        if done >= self.spec.max_replans:
            raise NoPlanError(f"{why} at t = {t:.1f} s, and the run has made its "
                              f"planner.max_replans = {self.spec.max_replans} replans")
        try:
            return self._make(chain_start(marv), obstacles, t, row, why)
        except NoPlanError as exc:
            raise NoPlanError(f"replanning ({why}) at t = {t:.1f} s: {exc}") from None

    def _make(self, start: ChainStart, obstacles, t: float, row: int, why: str) -> Plan:
        obstacles = tuple(obstacles)
        plan = self.planner(problem_from_scenario(self.sc, obstacles, start), self.spec)
        if plan.planning_time > self.spec.budget:
            raise NoPlanError(f"the planner took {plan.planning_time:.2f} s, over "
                              f"planner.budget = {self.spec.budget:g} s")
        self.obstacles = obstacles
        self.gamma = plan.gamma  # (K, N), read every period
        self.records.append(PlanRecord(len(self.records), t, row, plan, why))
        return plan

    def why(self, row: int, marv, progress: float, confirmed, recent: float) -> str | None:
        """Why the plan no longer holds at this instant, or None (also with replan off).

        Args:
            row: the instant's log row.
            marv: the measured chain (``state.MarvState``).
            progress: m, the reference element's progress along the plan (nan: unknown).
            confirmed: the perceived map's confirmed obstacles (empty otherwise).
            recent: m, the progress over the last ``stall_rows`` instants judged.
        """
        if not self.spec.replan or not math.isfinite(progress):
            return None
        plan, spec = self.plan, self.spec
        k = min(int(np.searchsorted(plan.s, progress)), len(plan.s) - 1)
        for o in confirmed:
            if any(math.hypot(o.x - p.x, o.y - p.y) < SAME_OBSTACLE for p in self.obstacles):
                continue
            gap = _gap(o, self.hull, plan.axles[k:], plan.psi[k:])
            if gap < spec.clearance:
                return (f"a newly confirmed obstacle at ({o.x:.2f}, {o.y:.2f}) m is {gap:.3f} m "
                        f"from the plan's swept hull (planner.clearance {spec.clearance:g} m)")
        psi = np.asarray(marv.psi, float)
        poi = chain.poi_of(marv.x0, marv.y0, psi, self.geometry)
        off = deviation(plan, [poi], [(marv.x0, marv.y0)], [progress])[0]
        if off > spec.replan_path_error:
            what = "tractor's axle" if plan.direction[k] > 0 else "PoI"
            return (f"the {what} is {off:.3f} m from the plan (planner.replan_path_error "
                    f"{spec.replan_path_error:g} m)")
        dg = np.abs(np.remainder(chain.hitch_angles(psi) - self.gamma[k] + math.pi,
                                 2 * math.pi) - math.pi)
        if dg.size and float(dg.max()) > spec.replan_gamma_error:
            i = int(np.argmax(dg))
            return (f"gamma_{i + 1} is {math.degrees(dg[i]):.1f} deg from the plan's "
                    f"(planner.replan_gamma_error {math.degrees(spec.replan_gamma_error):g} "
                    "deg)")
        # The controllers slow onto a plan's end: a slow last primitive is no stall.
        if row - self.records[-1].row >= self.stall_rows and recent < self.stall_need \
                and plan.length - progress > spec.resolution:
            return (f"the chain advanced {recent:.3f} m along the plan in "
                    f"{0.5 * self.sc.run.stall_time:g} s (a stall)")
        return None


def _nearest(points: np.ndarray, samples: np.ndarray, chunk: int = 256) -> np.ndarray:
    """(R,) m, each point's distance to the nearest sample (blocks bound the memory)."""
    out = np.empty(len(points))
    for a in range(0, len(points), chunk):
        d = points[a:a + chunk, None, :] - samples[None, :, :]
        out[a:a + chunk] = np.sqrt(np.min(np.einsum("rkc,rkc->rk", d, d), axis=1))
    return out


def deviation(plan: Plan, poi, axle, s) -> np.ndarray:
    """(R,) m, the executed reference point's distance to the plan's samples of it.

    The reference point is the one each leg is followed by: the PoI where the
    plan reverses at the row's progress, the tractor's axle where it drives
    forward (an unknown progress, nan, takes the PoI).

    Args:
        plan: the plan (its samples lie 2 cm apart or closer).
        poi: (R, 2) executed PoI positions, m, world.
        axle: (R, 2) executed tractor axle midpoints, m, world.
        s: (R,) m, each row's progress along the plan.
    """
    poi = np.asarray(poi, float).reshape(-1, 2)
    axle = np.asarray(axle, float).reshape(-1, 2)
    s = np.asarray(s, float).reshape(-1)
    k = np.minimum(np.searchsorted(plan.s, np.nan_to_num(s, nan=0.0)), len(plan.s) - 1)
    forward = (plan.direction[k] > 0) & np.isfinite(s)
    out = _nearest(poi, np.asarray(plan.poi, float)[:, :2])
    if forward.any():
        out[forward] = _nearest(axle[forward], np.asarray(plan.axles, float)[:, 0, :2])
    return out
