"""How a run ended: the checks the runner makes at every control instant.

Each instant is judged on the true plant, never on what the controller
measured. Jackknife, divergence, a non-finite command and a tipped body end a
run at once. A collision (with an obstacle, or the UAV with the ground) and a
stall fail the run too; they end it where ``run.stop_on`` names them, and
otherwise the run goes on and its status is the first of them. A PoI that
reaches the end of an open path completes the run there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marv_mujoco import goal_element, terrain
from marv_mujoco.backends.base import Contact, Pose3D
from marv_mujoco.controllers import chain, maneuver
from marv_mujoco.controllers.chain import hitch_list
from marv_mujoco.controllers.paths import END_TOLERANCE
from marv_mujoco.controllers.state import Commands, SystemState
from marv_mujoco.models import robots
from marv_mujoco.scenario import Scenario
from marv_mujoco.status import RunStatus


def goal_error(state: SystemState, geometry, run) -> tuple[float, float | None]:
    """(distance, heading error) of the goal element's pose from ``run.goal``: m, rad (wrapped).

    The element is ``run.goal_element``'s (``goal_element.element_pose``): the
    PoI and the last trailer's heading, or the tractor's axle and psi_0. The
    heading error is None where the goal has no ``goal_heading`` (only the
    position is judged then).
    """
    m = state.marv
    psi = np.asarray(m.psi, float)
    poi = chain.poi_of(m.x0, m.y0, psi, geometry)
    position, heading = goal_element.element_pose(run.goal_element, (m.x0, m.y0), psi, poi)
    return goal_offset(run, position, float(heading))


def goal_offset(run, position, heading: float) -> tuple[float, float | None]:
    """(distance, wrapped heading error) of a goal element's pose from ``run.goal``: m, rad.

    Args:
        run: the ``RunSpec`` (its goal and goal heading).
        position: (2,) the element's position, m, world.
        heading: rad, the element's heading.

    Returns:
        The distance, and the heading error wrapped to [-pi, pi] (None without
        ``run.goal_heading``).
    """
    error = None if run.goal_heading is None else \
        math.remainder(float(heading) - run.goal_heading, 2 * math.pi)
    return math.hypot(position[0] - run.goal[0], position[1] - run.goal[1]), error


def goal_met(run, position_error: float, heading_error: float | None) -> bool:
    """Whether a final pose's errors (m, rad) are within ``run``'s goal tolerances."""
    return position_error <= run.goal_tolerance and (
        heading_error is None or abs(heading_error) <= run.goal_heading_tolerance)


@dataclass(frozen=True)
class Verdict:
    """Something that decides a run's status.

    Attributes:
        status: the status it gives.
        reason: what happened, with the time.
        stops: whether the run ends here.
    """

    status: RunStatus
    reason: str
    stops: bool


def _argmax(values: list[float]) -> int:
    """``np.argmax`` of a list of floats: the first NaN, else the first largest."""
    for i, v in enumerate(values):
        if v != v:
            return i
    return values.index(max(values))


class Judge:
    """The checks of one run, with the path progress they remember.

    Args:
        sc: the scenario.
        steps: control periods of the run.
        surface: the scenario's ``terrain.Surface`` where the caller has built it;
            None builds it where the scenario has a terrain.
    """

    def __init__(self, sc: Scenario, steps: int, surface: terrain.Surface | None = None):
        self.run = sc.run
        self.geometry = sc.controller.geometry
        self.speed = sc.controller.path_speed
        self.path = sc.path_geometry
        self.window = max(1, round(sc.run.stall_time / sc.controller.sample_time))
        self.progress = np.zeros(steps + 1)
        self.s_last = sc.initial.path_s
        self.first: Verdict | None = None  # the first failure that did not end the run
        self.k = 0
        self.end = maneuver.end_progress(self.path, self.speed)
        self.short = False  # the last instant's progress was short of the end (on its leg)
        # The ground under the UAV: the plane z = 0 unless the scenario has a [terrain].
        self.surface = None if sc.terrain.flat else surface or terrain.Surface(sc.terrain)
        self.uav_half_height = robots.bebop().hull_half_height
        self.names = ("tractor", *(f"trailer {i}"
                                   for i in range(1, self.geometry.n_trailers + 1)))
        # (N+1, 2) s, when each wheel left the ground (nan: down); None: every wheel down.
        self.off_since: np.ndarray | None = None
        # How a collision's reason names each obstacle (a box says so).
        self.obstacle_names = tuple(f"obstacle {j} (a box)" if o.is_box else f"obstacle {j}"
                                    for j, o in enumerate(sc.obstacles))

    def _advance(self, s: float) -> None:
        """Add the step's progress along the path in the direction of V_e, m."""
        ds = s - self.s_last
        if self.path.closed:
            length = self.path.length
            ds = (ds + 0.5 * length) % length - 0.5 * length
        self.s_last = s
        before = self.progress[self.k - 1] if self.k else 0.0
        self.progress[self.k] = before + ds * math.copysign(1.0, self.speed)

    def follow(self, path) -> None:
        """Judge the progress along another path from here on (a planned run's new plan).

        Progress so far is kept (the stall window runs on); the new path is
        measured from its start, progress 0.
        """
        self.path = path
        self.end = maneuver.end_progress(path, self.speed)
        self.s_last, self.short = 0.0, False

    def recent_progress(self, rows: int) -> float:
        """Progress over the last `rows` instants judged, m (inf before that many)."""
        k = self.k - 1
        return float(self.progress[k] - self.progress[k - rows]) if k >= rows else math.inf

    def last_progress(self) -> float:
        """Path progress up to the last instant judged, m, in the direction of V_e.

        Counted from the start; 0 before the first instant.
        """
        return self.progress[self.k - 1] if self.k else 0.0

    def check(self, state: SystemState, path_s: float, path_error: float,
              commands: Commands, contacts: tuple[Contact, ...],
              pose: Pose3D | None = None) -> Verdict | None:
        """Judge one control instant; returns the verdict that ends the run, if any.

        Args:
            state: the true state.
            path_s: the true PoI's arc length on the path, m.
            path_error: the true PoI's distance to the path, m.
            commands: what the controller asked for.
            contacts: the vehicles' contacts with obstacles.
            pose: the chain's roll, pitch and wheel contacts (``Backend.pose3d``);
                None where they cannot tip it (the ideal chain on the flat floor).

        Returns:
            None while the run goes on.
        """
        self._advance(path_s)
        arrived = self._arrives(path_s)
        verdict = self._failure(state, path_error, commands, contacts, pose)
        self.k += 1
        if verdict is not None and not verdict.stops:
            self.first = self.first or verdict
            return None
        if verdict is None and arrived:
            verdict = self._goal(state) if self.run.goal else Verdict(
                RunStatus.COMPLETED, f"the {self._element()} reached the end of the path at "
                f"t = {state.t:.1f} s", True)
        if verdict is not None and self.first is not None:
            status = self.first.status if verdict.status is RunStatus.COMPLETED \
                else verdict.status
            verdict = Verdict(status, f"{verdict.reason}; earlier, {self.first.reason}", True)
        return verdict

    def _failure(self, state: SystemState, path_error: float, commands: Commands,
                 contacts: tuple[Contact, ...], pose: Pose3D | None) -> Verdict | None:
        run, t = self.run, state.t
        size = [abs(g) for g in hitch_list(state.marv.psi)]  # plain floats: every instant
        worst = _argmax(size)
        if size[worst] > run.jackknife_limit:
            return Verdict(RunStatus.JACKKNIFE,
                           f"jackknife: |gamma_{worst + 1}| = {math.degrees(size[worst]):.1f}"
                           f" deg > {math.degrees(run.jackknife_limit):.0f} deg at t = {t:.1f} s",
                           True)
        if path_error > run.divergence_path_error:
            return Verdict(RunStatus.DIVERGED,
                           f"diverged: PoI {path_error:.2f} m from the path at t = {t:.1f} s "
                           f"(limit {run.divergence_path_error:g} m)", True)
        sent = np.asarray(commands.tractor, float).tolist() + \
            np.asarray(commands.uav, float).tolist()  # plain floats: checked every instant
        if not all(map(math.isfinite, sent)):
            return Verdict(RunStatus.DIVERGED, f"diverged: non-finite command at t = {t:.1f} s",
                           True)
        tipped = None if pose is None else self._tipped(t, pose)
        if tipped is not None:
            return tipped
        # Once a failure is on record, only one that ends the run still matters.
        stop_collision = RunStatus.COLLISION.value in run.stop_on
        stop_stall = RunStatus.STALLED.value in run.stop_on
        if contacts and (self.first is None or stop_collision):
            c = contacts[0]
            more = f" (and {len(contacts) - 1} more)" if len(contacts) > 1 else ""
            return Verdict(RunStatus.COLLISION, f"collision: {c.body} touched "
                           f"{self.obstacle_names[c.obstacle]} at t = {t:.1f} s{more}",
                           stop_collision)
        if self.first is None or stop_collision:
            gap = self.uav_ground_gap(state)
            if gap < run.uav_clearance:
                where = f"{gap:.3f} m above" if gap >= 0 else f"{-gap:.3f} m into"
                return Verdict(RunStatus.COLLISION, f"collision: the UAV's hull was {where} "
                               f"the ground at t = {t:.1f} s, closer than run.uav_clearance = "
                               f"{run.uav_clearance:g} m", stop_collision)
        k, w = self.k, self.window
        if k >= w and (self.first is None or stop_stall):
            done = self.progress[k] - self.progress[k - w]
            need = run.stall_fraction * abs(self.speed) * run.stall_time
            if done < need:
                return Verdict(RunStatus.STALLED,
                               f"stalled: the PoI advanced {done:.2f} m along the path in the "
                               f"{run.stall_time:g} s to t = {t:.1f} s (less than "
                               f"{need:.2f} m)", stop_stall)
        return None

    def uav_ground_gap(self, state: SystemState) -> float:
        """m, the UAV hull's bottom above the terrain under the UAV's centre (nan: non-finite)."""
        pos = state.uav.pos
        ground = 0.0 if self.surface is None else float(self.surface.height(pos[0], pos[1]))
        return float(pos[2]) - self.uav_half_height - ground

    def _tipped(self, t: float, pose: Pose3D) -> Verdict | None:
        """A body's |roll| or |pitch| past run.tip_angle, or a wheel off too long.

        A wheel's time off the ground runs from the first instant it was seen off
        (instants T_s apart), so it tips on the first instant more than
        run.wheel_off_time after that.
        """
        run = self.run
        roll, pitch = np.abs(pose.roll), np.abs(pose.pitch)
        worst = np.fmax(roll, pitch)
        if (worst > run.tip_angle).any():
            i = int(np.nanargmax(worst))
            if roll[i] >= pitch[i]:
                what = f"rolled {math.degrees(roll[i]):.1f} deg (" + \
                    ("left" if pose.roll[i] > 0 else "right") + " side up)"
            else:
                what = f"pitched {math.degrees(pitch[i]):.1f} deg (nose " + \
                    ("down" if pose.pitch[i] > 0 else "up") + ")"
            return Verdict(RunStatus.TIPPED, f"tipped: {self.names[i]} {what} at t = {t:.1f} s "
                           f"(run.tip_angle {math.degrees(run.tip_angle):g} deg)", True)
        if self.surface is None:
            # On the flat floor the hitches have no roll hinge (composer): crossing a 2 mm
            # friction patch's edge rolls the tractor and lifts a trailer wheel a few mm,
            # which is the model's stiffness, not the chain tipping. Judge the angles only.
            return None
        off = ~np.asarray(pose.wheel_contact, bool)
        if not off.any():  # the common case: every wheel down, no clock runs
            self.off_since = None
            return None
        since = np.full(off.shape, np.nan) if self.off_since is None else self.off_since
        since = np.where(off, np.where(np.isnan(since), t, since), np.nan)
        self.off_since = since
        time_off = np.where(off, t - since, -np.inf)
        e, side = np.unravel_index(int(np.argmax(time_off)), off.shape)
        if time_off[e, side] <= run.wheel_off_time + 1e-9:  # the instants' float rounding
            return None
        return Verdict(RunStatus.TIPPED, f"tipped: {self.names[e]}'s "
                       f"{('left', 'right')[side]} wheel was off the ground for "
                       f"{time_off[e, side]:.2f} s at t = {t:.1f} s (run.wheel_off_time "
                       f"{run.wheel_off_time:g} s)", True)

    def _goal(self, state: SystemState) -> Verdict:
        """The verdict at the end of a path with a goal: reached or missed (its element named)."""
        run = self.run
        pos, heading = goal_error(state, self.geometry, run)
        ok = goal_met(run, pos, heading)
        what = "reached its goal" if ok else "missed its goal"
        off = f"{pos:.3f} m off (tolerance {run.goal_tolerance:g} m; no run.goal_heading)" \
            if heading is None else (f"{pos:.3f} m and {abs(heading):.3f} rad off (tolerances "
                                     f"{run.goal_tolerance:g} m, "
                                     f"{run.goal_heading_tolerance:g} rad)")
        return Verdict(RunStatus.COMPLETED if ok else RunStatus.MISSED_GOAL,
                       f"the {goal_element.NAMES[run.goal_element]} {what} at t = {state.t:.1f} s: "
                       f"{off}", True)

    def _element(self) -> str:
        """The element whose progress ends the path: the tractor's axle on a forward end."""
        end = maneuver.direction(self.path, self.path.length, self.speed)
        return "tractor's axle" if end > 0 else "PoI"

    def _arrives(self, s: float) -> bool:
        """Whether progress s arrives at the end (``maneuver.end_arrivals``, one instant)."""
        was_short, self.short = self.short, bool(maneuver.short_of_end(self.path, s,
                                                                       self.speed))
        return self.end is not None and was_short and abs(s - self.end) <= END_TOLERANCE

    def final(self, completed_reason: str) -> tuple[RunStatus, str]:
        """Status and reason of a run that went to its end without a stopping verdict."""
        if self.first is None:
            if self.run.goal:  # a goal not reached is missed, whatever the path
                return RunStatus.MISSED_GOAL, (f"{completed_reason} before the PoI reached the "
                                               "end of its path and its goal")
            return RunStatus.COMPLETED, completed_reason
        return self.first.status, (f"{self.first.reason}; the run went on "
                                   f"(run.stop_on = {list(self.run.stop_on)}) and "
                                   f"{completed_reason}")
