"""What the video draws of a planned run: the plan in force at each frame.

Each frame shows the plan that the log row of that frame followed (its
``plan_version``): the plan's reference path as lines (the PoI's where the
plan reverses, the tractor axle's where it drives forward) and its swept
footprint, the chain's collision hull (``models.robots.chain_hull``) at the
planned axles and headings, outlined about every ``FOOTPRINT_SPACING`` of the
plan. Earlier plans are not drawn: the status text names the version and,
for ``REPLAN_NOTE`` after a replan, its reason.

The marks are lines appended to MuJoCo's scene after the model's own geoms,
so they can never displace the robot; they are subsampled to at most
``PLAN_GEOMS`` geoms (``renderer.FrameRenderer`` sizes its scene for them), so
that the trails and tracks drawn after them are not dropped either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marv_mujoco.controllers import chain, footprints
from marv_mujoco.controllers.maneuver import FORWARD
from marv_mujoco.models import robots

PLAN_Z = 0.012  # m above the floor: over the static markers, under the trails
FOOTPRINT_SPACING = 0.3  # m of plan between two outlined footprints, at most budget allows
PATH_GEOMS = 150  # line geoms for a plan's reference path, at most
FOOTPRINT_GEOMS = 1050  # line geoms for its footprints' outlines, at most
PLAN_GEOMS = PATH_GEOMS + FOOTPRINT_GEOMS
REPLAN_NOTE = 4.0  # s of log time a replan's reason stays in the status text


@dataclass(frozen=True)
class PlanMarks:
    """One plan's marks, in the world frame, m.

    Attributes:
        lines: (L, 2, 3) the reference path as line pieces, start and end.
        forward: (L,) whether each piece is a forward leg's (the tractor axle's).
        outline: (E, 4, 3) corners of each drawn hull rectangle, counter-clockwise.
        rows: the plan's samples whose footprints are drawn, in order.
    """

    lines: np.ndarray
    forward: np.ndarray
    outline: np.ndarray
    rows: np.ndarray

    @property
    def geoms(self) -> int:
        """Line geoms these marks take in the scene (one per path piece, four per rectangle)."""
        return len(self.lines) + 4 * len(self.outline)


NO_MARKS = PlanMarks(np.zeros((0, 2, 3)), np.zeros(0, bool), np.zeros((0, 4, 3)),
                     np.zeros(0, np.int64))


def footprint_rows(s: np.ndarray, rects: int) -> np.ndarray:
    """The samples whose footprints are outlined: about every FOOTPRINT_SPACING, both ends.

    Args:
        s: (K,) the plan's progress at each sample, m, increasing.
        rects: hull rectangles per footprint (four line geoms each).

    Returns:
        Sample indices, increasing, at most FOOTPRINT_GEOMS // (4 * rects) of them.
    """
    most = max(1, FOOTPRINT_GEOMS // (4 * rects))
    n = min(most, int(float(s[-1] - s[0]) // FOOTPRINT_SPACING) + 2)
    if n < 2:
        return np.zeros(1, np.int64)
    at = np.searchsorted(s, np.linspace(float(s[0]), float(s[-1]), n))
    return np.unique(np.minimum(at, len(s) - 1)).astype(np.int64)


def _path_lines(segments) -> tuple[np.ndarray, np.ndarray]:
    """Each segment's polyline cut to at most PATH_GEOMS pieces in all, by its share of length."""
    total = sum(seg.length for seg in segments) or 1.0
    spare = max(0, PATH_GEOMS - len(segments))
    lines, forward = [], []
    for seg in segments:
        pieces = 1 + int(math.floor(spare * seg.length / total))
        idx = np.unique(np.round(np.linspace(0, len(seg.points) - 1, pieces + 1)).astype(int))
        pts = np.column_stack([seg.points[idx], np.full(len(idx), PLAN_Z)])
        lines.append(np.stack([pts[:-1], pts[1:]], 1))
        forward.append(np.full(len(idx) - 1, seg.direction == FORWARD))
    return np.concatenate(lines), np.concatenate(forward)


def plan_marks(plan, n_trailers: int) -> PlanMarks:
    """The marks of a plan (``planning.Plan``) for a chain of N trailers."""
    hull = chain.Hull(robots.chain_hull(n_trailers))
    rows = footprint_rows(np.asarray(plan.s, float), len(hull.rect))
    axles = np.asarray(plan.axles, float)[rows][:, hull.element]
    psi = np.asarray(plan.psi, float)[rows][:, hull.element]
    corners = footprints.rect_corners(axles, psi, hull.rect).reshape(-1, 4, 2)
    outline = np.concatenate([corners, np.full((*corners.shape[:2], 1), PLAN_Z)], -1)
    lines, forward = _path_lines(plan.segments)
    return PlanMarks(lines, forward, outline, rows)


class PlanTrack:
    """The plan in force at each log row of a planned run, and its marks.

    Args:
        log: the trajectory arrays (``plan_version``, ``t``).
        records: the run's plans (``planned_run.PlanRecord``), in version order.
        n_trailers: N.
    """

    def __init__(self, log: dict, records, n_trailers: int):
        self.records = {r.version: r for r in records}
        self.marks = {v: plan_marks(r.plan, n_trailers) for v, r in self.records.items()}
        rows = len(log["t"])
        self.version = (np.asarray(log["plan_version"]).astype(np.int64)
                        if "plan_version" in log and self.records else np.full(rows, -1))

    def at(self, k: int) -> PlanMarks:
        """The marks of the plan that log row k followed (none: no plan for it)."""
        return self.marks.get(int(self.version[k]), NO_MARKS)

    def text(self, k: int, t: float) -> str:
        """The status text's plan part at log row k and time t (s): version, a replan's reason."""
        r = self.records.get(int(self.version[k]))
        if r is None:
            return ""
        note = f"   plan v{r.version}"
        if r.version and t - r.t < REPLAN_NOTE:
            note += f"\nreplanned at t {r.t:.1f} s: {r.why}"
        return note
