"""The UAV camera's clip planes, from the camera's own geometry, not the scene's size.

MuJoCo places a camera's near and far planes at ``vis.map.znear`` and
``vis.map.zfar`` times ``stat.extent``, the size of the whole scene. On a 50 m
path that puts the near plane a metre below the camera, past the obstacles'
tops, and at 70 m past the floor: the frame is black. Here the planes are set
for each frame from what this camera can see: the near plane at a fraction of
the distance to the nearest thing in the scene (each geom's bounding sphere, the
floor), the far plane beyond the farthest floor point in the field of view.
"""

from __future__ import annotations

import math
from contextlib import contextmanager

import mujoco
import numpy as np

NEAR_FRACTION = 0.5  # of the distance to the nearest geom or the floor
MIN_NEAR = 0.005  # m: closer than this the depth buffer's precision would suffer
FAR_MARGIN = 2.0  # times the farthest floor point in view


class CameraPlanes:
    """Per-frame clip planes of one model camera.

    Args:
        model: the composed scene.
        camera: the camera's id.
        aspect: width / height of its image.
        geomgroup: (6,) the groups the camera draws (``MjvOption.geomgroup``).
        ground: the terrain's height (x, y) -> m, arrays broadcast
            (``terrain.Surface.height``); None: the flat floor z = 0.
    """

    def __init__(self, model: mujoco.MjModel, camera: int, aspect: float, geomgroup,
                 ground=None):
        self.model, self.camera = model, camera
        self._ground = ground
        t = math.tan(0.5 * math.radians(float(model.cam_fovy[camera])))
        # Half the footprint's diagonal per metre of height, on level ground.
        self._reach = t * math.sqrt(1.0 + aspect * aspect)
        # The farthest floor point in view lies along a corner ray: its length per
        # metre of height is |(aspect t, t, 1)|.
        self._corner = math.sqrt(1.0 + t * t * (1.0 + aspect * aspect))
        root = model.body_rootid[model.cam_bodyid[camera]]
        group = model.geom_group
        flags = np.asarray(geomgroup, bool)
        shown = (group >= 0) & (group < len(flags)) & flags[np.clip(group, 0, len(flags) - 1)]
        own = model.body_rootid[model.geom_bodyid] == root
        # The ground (a plane, or a terrain's heightfields) is judged by `ground`, not
        # by a bounding sphere that spans the whole grid.
        floor = np.isin(model.geom_type, (mujoco.mjtGeom.mjGEOM_PLANE,
                                          mujoco.mjtGeom.mjGEOM_HFIELD))
        self._geoms = np.flatnonzero(shown & ~own & ~floor)

    def _ground_below(self, pos) -> tuple[float, float]:
        """(under, lowest), m: the ground under the camera, and the lowest around its view.

        The lowest ground is sampled over twice the footprint (5 x 5 points), so a
        slope's downhill side in view stays inside the far plane. Both 0 on the
        flat floor (``ground`` None).
        """
        if self._ground is None:
            return 0.0, 0.0
        x, y, z = (float(c) for c in pos)
        under = float(self._ground(x, y))
        r = 2.0 * self._reach * max(z - under, 0.0)
        gx, gy = np.meshgrid(x + np.linspace(-r, r, 5), y + np.linspace(-r, r, 5))
        return under, min(under, float(np.min(self._ground(gx, gy))))

    def height(self, data: mujoco.MjData) -> float:
        """m, the camera above the ground under it (the floor z = 0 without a terrain).

        After ``mj_kinematics``.
        """
        pos = data.cam_xpos[self.camera]
        return float(pos[2]) - self._ground_below(pos)[0]

    def planes(self, data: mujoco.MjData) -> tuple[float, float]:
        """(near, far), m from the camera, for the pose in `data` (after ``mj_kinematics``).

        The near plane lies at ``NEAR_FRACTION`` of the distance to the nearest
        surface (a geom's bounding sphere, or the ground below), at least
        ``MIN_NEAR``; the far plane ``FAR_MARGIN`` times beyond the farthest
        ground point in the field of view (from the lowest ground around it).
        """
        pos = data.cam_xpos[self.camera]
        under, lowest = self._ground_below(pos)
        nearest = float(pos[2]) - under
        z = float(pos[2]) - lowest
        if len(self._geoms):
            dist = np.linalg.norm(data.geom_xpos[self._geoms] - pos, axis=1) \
                - self.model.geom_rbound[self._geoms]
            nearest = min(nearest, float(dist.min()))
        near = max(MIN_NEAR, NEAR_FRACTION * nearest)
        far = max(FAR_MARGIN * abs(z) * self._corner, 2.0 * near)
        return near, far


@contextmanager
def clip_planes(model: mujoco.MjModel, near: float, far: float):
    """The model's clip planes at `near` and `far` metres while the scene is updated.

    ``mjv_updateScene`` copies them into the scene's camera; the model's own
    values are restored after, so any other view of the model keeps its planes.
    """
    m = model.vis.map
    saved = m.znear, m.zfar
    extent = model.stat.extent
    m.znear, m.zfar = near / extent, far / extent
    try:
        yield
    finally:
        m.znear, m.zfar = saved
