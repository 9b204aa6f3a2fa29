"""``render()`` of the environments: the video's renderer, posed from the live state."""

from __future__ import annotations

import math
import os
import sys

import numpy as np

from marv_mujoco.controllers import chain
from marv_mujoco.scenario import Scenario
from marv_mujoco.video.options import VideoOptions

TRAIL = 50  # control instants of PoI and UAV trail drawn


class EnvRenderer:
    """One GL context and renderer for an environment's whole life.

    Args:
        sc: the scenario (its composed scene is rendered).
        camera: "chase" (unsmoothed: the current pose) or "overview".
        width: px.
        height: px.
    """

    def __init__(self, sc: Scenario, camera: str, width: int = 640, height: int = 480):
        if "mujoco" not in sys.modules:
            from marv_mujoco.video import gl
            software = gl.select_backend().software
        elif "MUJOCO_GL" not in os.environ:
            raise RuntimeError("rendering off-screen needs MUJOCO_GL=egl (or osmesa) set before "
                               "mujoco is imported")
        else:
            software = True
        from marv_mujoco.video.frames import open_renderer
        self.camera = camera
        self.renderer, self.layout = open_renderer(
            sc, VideoOptions(width=width, height=height, camera=camera), software)
        self.poi: list[np.ndarray] = []
        self.uav: list[np.ndarray] = []

    def close(self) -> None:
        """Free the GL context."""
        self.renderer.close()

    def _qpos(self, env) -> np.ndarray:
        extra = env.plant.backend.extra_log()
        if "qpos" in extra:
            return np.asarray(extra["qpos"], float)
        from marv_mujoco.backends.scene_pose import qpos_of_state
        return qpos_of_state(env.true_state, env.scenario.controller.geometry, self.layout)

    def frame(self, env) -> np.ndarray:
        """The frame of the environment's current true state (a copy)."""
        from marv_mujoco.video.frames import CHASE_DISTANCE, CHASE_ELEVATION, CHASE_UAV_WEIGHT
        from marv_mujoco.video.renderer import Overlay, View
        s = env.true_state
        m = s.marv
        psi = np.asarray(m.psi, float)
        geom = env.scenario.controller.geometry
        poi = np.array([*chain.poi_of(m.x0, m.y0, psi, geom), 0.01])
        uav = np.asarray(s.uav.pos, float)
        if env.elapsed_steps == 0:
            self.poi, self.uav = [], []
        self.poi = (self.poi + [poi])[-TRAIL:]
        self.uav = (self.uav + [uav])[-TRAIL:]
        if self.camera == "chase":
            w = CHASE_UAV_WEIGHT
            ground = np.array([0.5 * (m.x0 + poi[0]), 0.5 * (m.y0 + poi[1]), 0.0])
            target = (1.0 - w) * ground + w * uav
            heading = psi[-1] + (math.pi if env.scenario.controller.path_speed < 0 else 0.0)
            view = View("", tuple(float(v) for v in target), CHASE_DISTANCE,
                        math.degrees(heading), CHASE_ELEVATION)
        else:
            view = View("overview")
        cp = env.plant.config.path.closest(poi[0], poi[1], env._hint)
        g = np.degrees(chain.hitch_angles(psi))
        text = f"t {s.t:6.1f} s   " + "  ".join(f"gamma{i + 1} {v:+6.1f} deg"
                                                for i, v in enumerate(g))
        ov = Overlay(np.array([cp.x, cp.y]), np.array(self.poi), np.array(self.uav), text)
        return self.renderer.render(self._qpos(env), view, ov).copy()
