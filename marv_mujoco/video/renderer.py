"""Off-screen frames of the composed scene: main camera, UAV inset, overlays, text.

One GL context and MjrContext are made for the whole video. Per frame the
pose goes into MjData (kinematics only), mjv_updateScene fills the scene,
the overlays are appended to it as extra geoms (desired point, trails), the
main view and the UAV's downward camera (picture-in-picture) are drawn with
mjr_render into two viewports of the same buffer, and mjr_overlay writes
the status line. Nothing is drawn by a second plotting library.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from marv_mujoco.controllers.params import Obstacle
from marv_mujoco.perception.clip import CameraPlanes, clip_planes
from marv_mujoco.perception.render import OffscreenGL, coarse_meshes, geom_ids, offscreen_context

from .options import QUALITIES
from .plan_marks import NO_MARKS, PLAN_GEOMS, PlanMarks


@dataclass(frozen=True)
class View:
    """Where the main camera looks.

    Attributes:
        fixed_camera: name of a model camera, or "" for a free (chase) camera.
        lookat: (3,) m, free camera target.
        distance: m, free camera distance.
        azimuth: deg.
        elevation: deg.
    """

    fixed_camera: str = ""
    lookat: tuple[float, float, float] = (0.0, 0.0, 0.0)
    distance: float = 3.5
    azimuth: float = 0.0
    elevation: float = -35.0


@dataclass(frozen=True)
class Overlay:
    """Per-frame marks drawn into the scene.

    Attributes:
        desired_point: (2,) m, the path point the formation is steered to (None: the
            controller reports none).
        poi_trail: (K, 3) m, recent PoI positions.
        uav_trail: (K, 3) m, recent UAV positions.
        text: status line, top left.
        detections: (D, 3) x, y, radius, m, of the last camera frame's detections,
            boxed in the UAV inset.
        tracks: (K, 4) x, y, radius, confirmed (1 or 0) of the map's tracks, drawn
            as discs in the main view beside the true obstacles.
        top: m, the obstacles' top height (where detections and tracks are drawn).
        plan: a planned run's plan in force (``plan_marks.PlanMarks``): its
            reference path and its footprints' outlines.
    """

    desired_point: np.ndarray | None
    poi_trail: np.ndarray
    uav_trail: np.ndarray
    text: str
    detections: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    tracks: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    top: float = Obstacle.height
    plan: PlanMarks = NO_MARKS


PLAN_BACKWARD_RGBA = (0.6, 0.2, 0.85, 0.95)  # the PoI's path where the plan reverses
PLAN_FORWARD_RGBA = (0.05, 0.65, 0.65, 0.95)  # the tractor axle's where it drives forward
FOOTPRINT_RGBA = (0.95, 0.7, 0.1, 1.0)  # opaque: a software renderer sorts transparent geoms
# Scene geoms beyond the model's: trails, the desired point and tracks, plus a plan.
OVERLAY_GEOMS = 600
DETECTION_RGBA = (0.1, 1.0, 0.2, 1.0)
CONFIRMED_RGBA = (0.15, 0.45, 1.0, 0.75)
TENTATIVE_RGBA = (0.8, 0.8, 0.8, 0.5)


_EYE = np.eye(3).ravel()


def _add_geom(scn, gtype, size, pos, rgba, mat=_EYE) -> mujoco.MjvGeom | None:
    if scn.ngeom >= scn.maxgeom:
        return None
    g = scn.geoms[scn.ngeom]
    mujoco.mjv_initGeom(g, gtype, np.asarray(size, float), np.asarray(pos, float),
                        mat, np.asarray(rgba, np.float32))
    scn.ngeom += 1
    return g


def _add_trail(scn, pts: np.ndarray, rgba, width_px: float) -> None:
    _add_lines(scn, np.stack([pts[:-1], pts[1:]], 1), rgba, width_px)


def _add_lines(scn, pairs: np.ndarray, rgba, width_px: float) -> None:
    """Line geoms from pairs[i, 0] to pairs[i, 1] ((L, 2, 3), m), while the scene has room."""
    for a, b in pairs:
        if np.linalg.norm(b - a) < 1e-6:
            continue
        g = _add_geom(scn, mujoco.mjtGeom.mjGEOM_LINE, (width_px, 0, 0), a, rgba)
        if g is None:
            return
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, width_px, np.asarray(a, float),
                             np.asarray(b, float))


def scene_geoms(model: mujoco.MjModel) -> int:
    """The main view's scene size (``maxgeom``): the model's geoms and every overlay's."""
    return model.ngeom + OVERLAY_GEOMS + PLAN_GEOMS


def add_overlay(scn, overlay: Overlay) -> None:
    """Append an overlay's marks to the main view's scene (after the model's own geoms).

    The plan comes first, the trails, the desired point and the tracks after
    it; ``scene_geoms`` leaves room for all of them.
    """
    plan = overlay.plan
    for pos, size, mat in zip(*plan.boxes, strict=True):
        if _add_geom(scn, mujoco.mjtGeom.mjGEOM_LINEBOX, size, pos, FOOTPRINT_RGBA, mat) is None:
            break
    _add_lines(scn, plan.lines[~plan.forward], PLAN_BACKWARD_RGBA, 3.0)
    _add_lines(scn, plan.lines[plan.forward], PLAN_FORWARD_RGBA, 3.0)
    p = overlay.desired_point
    if p is not None:  # None: the controller reports no desired point
        _add_geom(scn, mujoco.mjtGeom.mjGEOM_SPHERE, (0.045, 0, 0),
                  (p[0], p[1], 0.045), (0.1, 0.8, 0.2, 0.9))
    _add_trail(scn, overlay.poi_trail, (0.15, 0.35, 0.95, 1.0), 3.0)
    _add_trail(scn, overlay.uav_trail, (1.0, 0.55, 0.1, 1.0), 3.0)
    for tx, ty, tr, confirmed in overlay.tracks:
        _add_geom(scn, mujoco.mjtGeom.mjGEOM_CYLINDER, (tr, 0.004, 0),
                  (tx, ty, overlay.top + 0.01),
                  CONFIRMED_RGBA if confirmed else TENTATIVE_RGBA)


class FrameRenderer(OffscreenGL):
    """Renders frames of one model at a fixed resolution.

    Args:
        model: the composed scene (its visual settings are adjusted in place).
        width: px.
        height: px.
        quality: "fast" (no shadows, reflections or multisampling, and coarser
            primitive meshes; the default on a software renderer) or "high"
            (MuJoCo's full look).
        inset_camera: model camera shown as picture-in-picture ("" for none).
        segmentation: render geom ids instead of colours (for tests).
        ground: the terrain's height (x, y) -> m, for the inset's clip planes
            (``perception.clip.CameraPlanes``); None: the flat floor.
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, quality: str = "fast",
                 inset_camera: str = "bebop/down", segmentation: bool = False, ground=None):
        if quality not in QUALITIES:
            raise ValueError(f"quality = {quality!r}: allowed {', '.join(QUALITIES)}")
        m = self.model = model
        self.width, self.height = width, height
        m.vis.global_.offwidth = max(width, 1)
        m.vis.global_.offheight = max(height, 1)
        m.vis.quality.offsamples = 4 if quality == "high" else 0
        if quality == "fast":
            coarse_meshes(m)
        self.data = mujoco.MjData(m)
        self.ctx, self.con = offscreen_context(m, width, height,
                                               mujoco.mjtFontScale.mjFONTSCALE_150)
        self.scn = mujoco.MjvScene(m, maxgeom=scene_geoms(m))
        self.inset_scn = mujoco.MjvScene(m, maxgeom=m.ngeom + 50)
        for s in (self.scn, self.inset_scn):
            s.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = quality == "high"
            s.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = quality == "high"
            s.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = segmentation
            s.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = segmentation
        self.segmentation = segmentation
        self.opt = mujoco.MjvOption()
        self.inset_opt = mujoco.MjvOption()
        self.inset_opt.geomgroup[1] = 0  # the inset is the camera's view: no path markers
        self.pert = mujoco.MjvPerturb()
        self.cam = mujoco.MjvCamera()
        self.inset_cam = mujoco.MjvCamera()
        self.inset = ""
        if inset_camera and not segmentation:
            self.inset_cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self.inset_cam.fixedcamid = m.camera(inset_camera).id
            self.inset = inset_camera
            # The inset shows what the UAV's camera sees: the same clip planes.
            self.inset_planes = CameraPlanes(m, self.inset_cam.fixedcamid, width / height,
                                             self.inset_opt.geomgroup, ground)
        self.rgb = np.empty((height, width, 3), np.uint8)

    def _set_camera(self, view: View) -> None:
        c = self.cam
        if view.fixed_camera:
            c.type = mujoco.mjtCamera.mjCAMERA_FIXED
            c.fixedcamid = self.model.camera(view.fixed_camera).id
        else:
            c.type = mujoco.mjtCamera.mjCAMERA_FREE
            c.lookat[:] = view.lookat
            c.distance, c.azimuth, c.elevation = view.distance, view.azimuth, view.elevation

    def segment(self, qpos: np.ndarray, view: View) -> np.ndarray:
        """Model geom id of every pixel (-1 for none); needs segmentation=True.

        Args:
            qpos: (nq,) scene pose.
            view: camera.

        Returns:
            (height, width) int array, top row first.
        """
        return geom_ids(self.render(qpos, view, None), self.scn)

    def render(self, qpos: np.ndarray, view: View, overlay: Overlay | None) -> np.ndarray:
        """One frame.

        Args:
            qpos: (nq,) scene pose.
            view: main camera.
            overlay: marks and text, or None.

        Returns:
            (height, width, 3) uint8 RGB, top row first (a view of an internal
            buffer: copy it to keep it).
        """
        return self.render_into(self.rgb, qpos, view, overlay)[::-1]

    def render_into(self, out: np.ndarray, qpos: np.ndarray, view: View,
                    overlay: Overlay | None) -> np.ndarray:
        """One frame read back into ``out``, bottom row first (OpenGL's order, no copy).

        Args:
            out: (height, width, 3) uint8, C-contiguous.
            qpos: (nq,) scene pose.
            view: main camera.
            overlay: marks and text, or None.

        Returns:
            out.
        """
        m, d = self.model, self.data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_camlight(m, d)
        self._set_camera(view)
        mujoco.mjv_updateScene(m, d, self.opt, self.pert, self.cam, mujoco.mjtCatBit.mjCAT_ALL,
                               self.scn)
        if overlay is not None and not self.segmentation:
            add_overlay(self.scn, overlay)
        full = mujoco.MjrRect(0, 0, self.width, self.height)
        mujoco.mjr_render(full, self.scn, self.con)
        if self.inset:
            w, h = self.width // 4, self.height // 4
            x, y, b = self.width - w - 12, self.height - h - 12, 2
            with clip_planes(m, *self.inset_planes.planes(d)):
                mujoco.mjv_updateScene(m, d, self.inset_opt, self.pert, self.inset_cam,
                                       mujoco.mjtCatBit.mjCAT_ALL, self.inset_scn)
            if overlay is not None and not self.segmentation:
                for dx, dy, dr in overlay.detections:
                    z = overlay.top + 0.005
                    c = np.array([[dx - dr, dy - dr, z], [dx + dr, dy - dr, z],
                                  [dx + dr, dy + dr, z], [dx - dr, dy + dr, z],
                                  [dx - dr, dy - dr, z]])
                    _add_trail(self.inset_scn, c, DETECTION_RGBA, 2.0)
            mujoco.mjr_rectangle(mujoco.MjrRect(x - b, y - b, w + 2 * b, h + 2 * b),
                                 1.0, 1.0, 1.0, 1.0)
            inset = mujoco.MjrRect(x, y, w, h)
            mujoco.mjr_render(inset, self.inset_scn, self.con)
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT,
                               inset, "UAV camera", "", self.con)
        if overlay is not None and overlay.text and not self.segmentation:
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT,
                               full, overlay.text, "", self.con)
        mujoco.mjr_readPixels(out, None, full, self.con)
        return out
