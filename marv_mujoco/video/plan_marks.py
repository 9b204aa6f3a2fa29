"""What the video draws of a planned run: the plan in force at each frame.

Each frame shows the plan that the log row of that frame followed (its
``plan_version``): the plan's reference path as lines (the PoI's where the
plan reverses, the tractor axle's where it drives forward) and its swept
footprint, the chain's collision hull (``models.robots.chain_hull``) at the
planned axles and headings, outlined about every ``FOOTPRINT_SPACING`` of the
plan. Earlier plans are not drawn: the status text names the version and,
for ``REPLAN_NOTE`` after a replan, its reason.

The marks are lines (the path) and flat wire boxes (``mjGEOM_LINEBOX``, one
per hull rectangle) appended to MuJoCo's scene after the model's own geoms,
so they can never displace the robot; they are subsampled to at most
``PLAN_GEOMS`` geoms (``renderer.FrameRenderer`` sizes its scene for them), so
that the trails and tracks drawn after them are not dropped either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from marv_mujoco.controllers import chain, footprints
from marv_mujoco.controllers.maneuver import FORWARD
from marv_mujoco.models import robots

PLAN_Z = 0.012  # m above the floor: over the static markers, under the trails
PATH_Z = PLAN_Z + 0.004  # m, the path over its footprints' outlines
FOOTPRINT_SPACING = 0.3  # m of plan between two outlined footprints, at most budget allows
PATH_GEOMS = 150  # line geoms for a plan's reference path, at most
FOOTPRINT_GEOMS = 450  # wire-box geoms for its footprints' outlines, one per rectangle, at most
PLAN_GEOMS = PATH_GEOMS + FOOTPRINT_GEOMS
REPLAN_NOTE = 4.0  # s of log time a replan's reason stays in the status text


def outline_boxes(outline: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat rectangles as wire boxes (one ``mjGEOM_LINEBOX`` geom each, not four lines).

    Args:
        outline: (E, 4, 3) corners, m, as ``footprints.rect_corners`` orders them:
            rear and front on the right side, then front and rear on the left.

    Returns:
        Centres (E, 3), half sizes (E, 3) (the height 0) and rotations (E, 9),
        row-major, whose columns are each rectangle's forward, left and up axes.
    """
    along, across = outline[:, 1] - outline[:, 0], outline[:, 3] - outline[:, 0]
    la = np.linalg.norm(along, axis=-1, keepdims=True)
    lc = np.linalg.norm(across, axis=-1, keepdims=True)
    ux, uy = along / np.maximum(la, 1e-12), across / np.maximum(lc, 1e-12)
    mat = np.stack([ux, uy, np.cross(ux, uy)], -1).reshape(-1, 9)
    size = np.concatenate([0.5 * la, 0.5 * lc, np.zeros_like(la)], -1)
    return outline.mean(axis=1), size, mat


@dataclass(frozen=True)
class PlanMarks:
    """One plan's marks, in the world frame, m.

    Attributes:
        lines: (L, 2, 3) the reference path as line pieces, start and end.
        forward: (L,) whether each piece is a forward leg's (the tractor axle's).
        outline: (E, 4, 3) corners of each drawn hull rectangle, counter-clockwise.
        rows: the plan's samples whose footprints are drawn, in order.
        boxes: derived, each rectangle as the flat wire box that draws it
            (``outline_boxes``), made once per plan rather than per frame.
    """

    lines: np.ndarray
    forward: np.ndarray
    outline: np.ndarray
    rows: np.ndarray
    boxes: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "boxes", outline_boxes(self.outline))

    @property
    def geoms(self) -> int:
        """Geoms these marks take in the scene (one per path piece, one per rectangle)."""
        return len(self.lines) + len(self.outline)


NO_MARKS = PlanMarks(np.zeros((0, 2, 3)), np.zeros(0, bool), np.zeros((0, 4, 3)),
                     np.zeros(0, np.int64))


def footprint_rows(s: np.ndarray, rects: int) -> np.ndarray:
    """The samples whose footprints are outlined: about every FOOTPRINT_SPACING, both ends.

    Args:
        s: (K,) the plan's progress at each sample, m, increasing.
        rects: hull rectangles per footprint (a geom each).

    Returns:
        Sample indices, increasing, at most FOOTPRINT_GEOMS // rects of them.
    """
    most = max(1, FOOTPRINT_GEOMS // rects)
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
        pts = np.column_stack([seg.points[idx], np.full(len(idx), PATH_Z)])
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
        note = f"\nplan v{r.version}"  # a line of its own: the first one is full at 360p
        if r.version and t - r.t < REPLAN_NOTE:
            note += f", replanned at t {r.t:.1f} s: {r.why}"
        return note
