"""The UAV's camera frames: one GL context and one renderer for a whole run.

The scene is whatever composed model the run has: the MuJoCo backend's own
(posed from its live state) or, for the kinematic backend, the same composed
scene posed from the ideal state (``backends.scene_pose``). Either way a frame
is qpos -> mj_kinematics -> mjv_updateScene -> mjr_render from the model's
camera, so perception is the same in kind on both backends. Markers (geom
group 1: the path, the influence discs) are not in the camera's view. The
clip planes follow the camera's height and field of view (``clip``), not the
scene's size; a pose whose frame cannot show the floor raises
``BlindCameraError``.

The look is the fast one of a software renderer: no shadows, reflections,
skybox or multisampling, coarse primitive meshes.
"""

from __future__ import annotations

import mujoco
import numpy as np

from . import BlindCameraError, PerceptionSetupError
from .clip import CameraPlanes, clip_planes


def geom_ids(rgb: np.ndarray, scn: mujoco.MjvScene) -> np.ndarray:
    """Model geom id of every pixel of a segmentation frame (-1 for none).

    Args:
        rgb: (H, W, 3) uint8, drawn with mjRND_SEGMENT and mjRND_IDCOLOR.
        scn: the scene it was drawn from (its geoms' order is the colour code).

    Returns:
        (H, W) int.
    """
    code = rgb.astype(np.int64)
    idx = code[..., 0] + 256 * code[..., 1] + 65536 * code[..., 2] - 1
    n = scn.ngeom
    lut = np.full(n + 1, -1)
    for i in range(n):
        g = scn.geoms[i]
        if g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
            lut[i] = g.objid
    return np.where((idx >= 0) & (idx < n), lut[np.clip(idx, 0, n)], -1)


def coarse_meshes(model: mujoco.MjModel) -> None:
    """Draw primitives with few facets (the fast look of a software renderer).

    On llvmpipe the vertex work dominates: 12 x 6 facets instead of 28 x 16
    doubles the video's frame rate (measured: 20 -> 46 fps with the inset).
    Visual settings only; the physics is untouched.

    Args:
        model: changed in place.
    """
    model.vis.quality.numslices, model.vis.quality.numstacks = 12, 6
    model.vis.quality.numquads = 1


def offscreen_context(model: mujoco.MjModel, width: int, height: int,
                      font_scale: mujoco.mjtFontScale
                      ) -> tuple[mujoco.GLContext, mujoco.MjrContext]:
    """A current GL context and an MjrContext drawing into its off-screen buffer.

    The one home of the GL setup of the UAV camera and the video renderer. The GL
    backend is whatever MUJOCO_GL chose when mujoco was imported.

    Args:
        model: the scene (its off-screen size must already cover width x height).
        width: px.
        height: px.
        font_scale: the MjrContext's font size.

    Returns:
        The GL context and the MjrContext; free both when done.

    Raises:
        mujoco.FatalError, RuntimeError: off-screen OpenGL cannot start.
    """
    ctx = mujoco.GLContext(width, height)
    ctx.make_current()
    con = mujoco.MjrContext(model, font_scale)
    mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
    return ctx, con


class OffscreenGL:
    """What owns an ``offscreen_context``: its GL context ``ctx`` and MjrContext ``con``."""

    ctx: mujoco.GLContext
    con: mujoco.MjrContext

    def close(self) -> None:
        """Free the GL resources."""
        self.con.free()
        self.ctx.free()


class CameraRenderer(OffscreenGL):
    """Frames of one model camera at a fixed resolution.

    Args:
        model: the composed scene (its visual settings are adjusted in place;
            they do not touch the physics).
        camera: the model camera's name.
        width: px.
        height: px.
        ground: the terrain's height (x, y) -> m (``CameraPlanes``); None: flat floor.
    """

    def __init__(self, model: mujoco.MjModel, camera: str, width: int, height: int,
                 ground=None):
        m = self.model = model
        self.width, self.height = width, height
        m.vis.global_.offwidth = max(m.vis.global_.offwidth, width)
        m.vis.global_.offheight = max(m.vis.global_.offheight, height)
        m.vis.quality.offsamples = 0
        coarse_meshes(m)
        self.data = mujoco.MjData(m)
        try:
            self.ctx, self.con = offscreen_context(m, width, height,
                                                   mujoco.mjtFontScale.mjFONTSCALE_100)
        except (mujoco.FatalError, RuntimeError) as exc:
            raise PerceptionSetupError(
                f"the UAV camera needs off-screen OpenGL, which failed ({exc}): set "
                "MUJOCO_GL=egl (or osmesa) before mujoco is imported; marv-sim does so "
                "itself") from None
        self.scn = mujoco.MjvScene(m, maxgeom=m.ngeom + 10)
        self.seg_scn = mujoco.MjvScene(m, maxgeom=m.ngeom + 10)
        for s in (self.scn, self.seg_scn):
            s.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            s.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            # The camera looks down: the sky is never in view (0.5 ms a frame on llvmpipe).
            s.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = False
        self.seg_scn.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        self.seg_scn.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        self.opt = mujoco.MjvOption()
        self.opt.geomgroup[1] = 0  # the camera sees the world, not the markers
        self.pert = mujoco.MjvPerturb()
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.cam.fixedcamid = m.camera(camera).id
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.planes = CameraPlanes(m, self.cam.fixedcamid, width / height, self.opt.geomgroup,
                                   ground)
        self._buf = np.empty((height, width, 3), np.uint8)

    def _draw(self, qpos: np.ndarray, scn: mujoco.MjvScene) -> np.ndarray:
        m, d = self.model, self.data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)
        near, far = self.planes.planes(d)
        z = self.planes.height(d)
        if not near < z < far:
            raise BlindCameraError(
                f"the camera is {z:.3g} m above the ground, outside its clip planes "
                f"({near:.3g}..{far:.3g} m): the frame cannot show the floor")
        self.ctx.make_current()
        with clip_planes(m, near, far):
            mujoco.mjv_updateScene(m, d, self.opt, self.pert, self.cam,
                                   mujoco.mjtCatBit.mjCAT_ALL, scn)
        mujoco.mjr_render(self.rect, scn, self.con)
        mujoco.mjr_readPixels(self._buf, None, self.rect, self.con)
        return self._buf[::-1]

    def render(self, qpos: np.ndarray) -> np.ndarray:
        """The camera's RGB frame of the scene at `qpos`.

        Args:
            qpos: (nq,) the scene's pose.

        Returns:
            (height, width, 3) uint8, top row first (a new array).
        """
        return self._draw(qpos, self.scn).copy()

    def segment(self, qpos: np.ndarray) -> np.ndarray:
        """Model geom id of every pixel, -1 for none (ground truth for evaluation only).

        Args:
            qpos: (nq,) the scene's pose.

        Returns:
            (height, width) int, top row first.
        """
        return geom_ids(self._draw(qpos, self.seg_scn), self.seg_scn)
