"""``judge.Judge`` for B runs at once: the same checks, in the same order, as arrays.

Each row has its own progress record, check counter and first non-stopping
failure; a row is checked only when asked (``rows``), so rows reset or left
out keep their records. A non-finite command diverges a row, and an open
path's end, where a row arrives at it (``maneuver.end_arrivals``: short of it
at the row's previous check), is judged against ``run.goal`` where the
scenario has one. The
record keeps only the last stall window + 1 checks (a ring), all the checks
read: its memory does not grow with the episode's length.
"""

from __future__ import annotations

import math

import numpy as np

from marv_mujoco import goal_element
from marv_mujoco.controllers import maneuver
from marv_mujoco.controllers.chain import hitch_angles_batch
from marv_mujoco.controllers.paths import END_TOLERANCE
from marv_mujoco.judge import goal_met, goal_offset
from marv_mujoco.models import robots
from marv_mujoco.scenario import Scenario
from marv_mujoco.status import RunStatus

# Row codes: index into CODES; NONE is no verdict.
NONE = -1
CODES = (RunStatus.JACKKNIFE, RunStatus.DIVERGED, RunStatus.COLLISION, RunStatus.STALLED,
         RunStatus.COMPLETED, RunStatus.MISSED_GOAL)
JACKKNIFE, DIVERGED, COLLISION, STALLED, COMPLETED, MISSED_GOAL = range(len(CODES))


class BatchJudge:
    """The checks of B runs of one scenario's run settings and path.

    Args:
        sc: the scenario (its run settings, path and speed; every row shares them).
        steps: control periods of an episode (unused: the record is a ring of the
            stall window's checks).
        rows: B.
    """

    def __init__(self, sc: Scenario, steps: int, rows: int):
        self.run = sc.run
        self.goal = sc.run.goal and not sc.path_geometry.closed  # a closed path has no end
        self.speed = sc.controller.path_speed
        self.path = sc.path_geometry
        self.window = max(1, round(sc.run.stall_time / sc.controller.sample_time))
        # Cumulative progress of check k is at column k % (window + 1).
        self.progress = np.zeros((rows, self.window + 1))
        self.s_last = np.zeros(rows)
        self.first = np.full(rows, NONE)
        self.k = np.zeros(rows, int)
        self.end = maneuver.end_progress(self.path, self.speed)
        self.short = np.zeros(rows, bool)  # the last check's progress was short of the end
        self.stop_collision = RunStatus.COLLISION.value in sc.run.stop_on
        self.stop_stall = RunStatus.STALLED.value in sc.run.stop_on
        self._need = sc.run.stall_fraction * abs(self.speed) * sc.run.stall_time
        self._uav_half_height = robots.bebop().hull_half_height

    def reset_rows(self, rows: np.ndarray, path_s: np.ndarray) -> None:
        """Start the given rows' records afresh, their PoIs at arc lengths path_s."""
        self.progress[rows] = 0.0
        self.s_last[rows] = path_s
        self.first[rows] = NONE
        self.k[rows] = 0
        self.short[rows] = False  # a row's first check never arrives (``Judge``)

    def last_progress(self, rows: np.ndarray) -> np.ndarray:
        """(R,) the rows' cumulative progress at their last check, m (0 before any)."""
        k = self.k[rows]
        return np.where(k > 0, self.progress[rows, (k - 1) % self.progress.shape[1]], 0.0)

    def check(self, rows: np.ndarray, psi: np.ndarray, poi: np.ndarray, path_s: np.ndarray,
              path_error: np.ndarray, commands: np.ndarray, contact: np.ndarray,
              uav_z: np.ndarray | None = None,
              tractor: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``Judge.check`` for the given rows.

        Args:
            rows: (R,) row indices.
            psi: (R, N+1) true headings, rad.
            poi: (R, 2) true PoI positions, m, world (the goal's check).
            path_s: (R,) true PoI arc lengths, m.
            path_error: (R,) true PoI distances to the path, m.
            commands: (R, C) what the rows' controllers asked for (a non-finite
                one diverges the row).
            contact: (R,) a vehicle touches an obstacle.
            uav_z: (R,) the UAVs' heights, m (a hull closer to the flat floor than
                run.uav_clearance is a collision, as ``Judge.uav_ground_gap``); None:
                not judged.
            tractor: (R, 2) true tractor axle midpoints, m, world: the goal's check
                where ``run.goal_element`` is "tractor" (needed there only).

        Returns:
            ((R,) code of the verdict that ends the row, NONE if it goes on;
            (R,) the status code the row ends with, the first failure's where
            there is one).
        """
        run = self.run
        arrived = self._arrives(rows, path_s)
        ds = path_s - self.s_last[rows]
        if self.path.closed:
            length = self.path.length
            ds = (ds + 0.5 * length) % length - 0.5 * length
        self.s_last[rows] = path_s
        k = self.k[rows]
        here = self.last_progress(rows) + ds * math.copysign(1.0, self.speed)
        ring = self.progress.shape[1]
        self.progress[rows, k % ring] = here
        first = self.first[rows]
        gamma = np.abs(hitch_angles_batch(psi))
        jk = gamma.max(axis=1) > run.jackknife_limit
        dv = (path_error > run.divergence_path_error) | ~np.isfinite(commands).all(axis=1)
        if uav_z is not None:
            contact = contact | (uav_z - self._uav_half_height < run.uav_clearance)
        col = contact & ((first == NONE) | self.stop_collision)
        w = self.window
        back = self.progress[rows, np.maximum(k - w, 0) % ring]
        stl = (k >= w) & ((first == NONE) | self.stop_stall) & (here - back < self._need)
        code = np.select([jk, dv, col, stl], [JACKKNIFE, DIVERGED, COLLISION, STALLED], NONE)
        stops = (code == JACKKNIFE) | (code == DIVERGED) | \
            ((code == COLLISION) & self.stop_collision) | ((code == STALLED) & self.stop_stall)
        self.k[rows] = k + 1
        failed_on = (code != NONE) & ~stops
        self.first[rows] = np.where(failed_on & (first == NONE), code, first)
        code = np.where(failed_on, NONE, code)
        code = np.where((code == NONE) & arrived, self._end_code(psi, poi, tractor), code)
        first = self.first[rows]
        status = np.where((code != NONE) & (first != NONE),
                          np.where(code == COMPLETED, first, code), code)
        return code, status

    def _end_code(self, psi: np.ndarray, poi: np.ndarray,
                  tractor: np.ndarray | None) -> np.ndarray:
        """(R,) the code of rows at the path's end: COMPLETED, or MISSED_GOAL off the goal."""
        if not self.goal:
            return np.full(len(psi), COMPLETED)
        run = self.run
        if tractor is None and run.goal_element == goal_element.TRACTOR:
            raise ValueError("BatchJudge.check needs the tractor's positions to judge "
                             "run.goal_element = 'tractor'")
        position, psi_e = goal_element.element_pose(run.goal_element, tractor, psi, poi)
        # ``judge.goal_offset`` and ``judge.goal_met`` row by row: the one rule (without
        # run.goal_heading only the position is judged).
        ok = np.array([goal_met(run, *goal_offset(run, p, float(h)))
                       for p, h in zip(position, psi_e, strict=True)], bool)
        return np.where(ok, COMPLETED, MISSED_GOAL)

    def _arrives(self, rows: np.ndarray, s: np.ndarray) -> np.ndarray:
        """(R,) whether the rows' progress s arrives at the end (``Judge._arrives``)."""
        was_short = self.short[rows]
        self.short[rows] = maneuver.short_of_end(self.path, s, self.speed)
        if self.end is None:
            return np.zeros(len(s), bool)
        return was_short & (np.abs(s - self.end) <= END_TOLERANCE)

    def final(self, rows: np.ndarray) -> np.ndarray:
        """(R,) status codes of rows that ran their whole episode (``Judge.final``)."""
        return np.where(self.first[rows] != NONE, self.first[rows],
                        MISSED_GOAL if self.goal else COMPLETED)
