"""A run's perception: the UAV camera's frames -> detections -> map, once per frame period.

The frame shows the true world (the backend's state); the detector places
what it sees with the *measured* UAV and MARV poses, so the sensing layer's
noise, delay and drops reach the map. Image faults (pixel noise, lost
frames) draw from their own seeded streams. Ground truth (which obstacles
are in view) is computed from the true pose for the log only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marv_mujoco import streams
from marv_mujoco.backends.scene_pose import qpos_of_state, scene_layout
from marv_mujoco.controllers import footprints
from marv_mujoco.controllers.params import Obstacle
from marv_mujoco.controllers.state import SystemState
from marv_mujoco.models import robots
from marv_mujoco.terrain import Surface

from . import BlindCameraError
from .camera import CameraPose, Intrinsics, project
from .detect import FrameResult, SelfMask, body_parts, detect
from .obstacle_map import ObstacleMap, Track
from .render import CameraRenderer

CAMERA = "bebop/down"  # the composed scene's name of the UAV's camera
RIM_POINTS = 16  # points of an obstacle's top rim tested for being in view


@dataclass(frozen=True)
class PerceptionRow:
    """What perception did in one control period (logged).

    Attributes:
        frame: a frame was processed this period.
        dropped: this period's frame was lost.
        result: the detector's output (empty without a frame).
        tracks: the map after this period.
        in_view: (M,) bool, each true obstacle's top wholly in the image (true pose).
        overflow: detections dropped so far because every map slot was taken.
    """

    frame: bool
    dropped: bool
    result: FrameResult
    tracks: tuple[Track, ...]
    in_view: np.ndarray
    overflow: int = 0


class Perception:
    """Camera, detector and map of one run.

    Args:
        sc: the scenario (``sc.perception`` enabled).
        backend: the run's backend: a MuJoCo one is rendered from its live
            state; otherwise the composed scene is posed from the ideal state.
    """

    def __init__(self, sc, backend):
        from marv_mujoco.backends.mujoco_backend import MujocoBackend
        from marv_mujoco.scenario import initial_conditions

        spec = self.spec = sc.perception
        self.geom = sc.controller.geometry
        self.period = int(round(1.0 / (spec.rate_hz * sc.controller.sample_time)))
        bebop = robots.bebop()
        w, h = spec.resolution
        self.intr = Intrinsics(w, h, bebop.camera_fovy)
        self.mount = bebop.camera_pos
        if isinstance(backend, MujocoBackend):
            model, self._live = backend.model, backend
        else:
            scene = MujocoBackend(sc, *initial_conditions(sc))
            model, self._live, self._layout = scene.model, None, scene_layout(scene)
        # On a terrain an obstacle's top is its height above the ground under its centre,
        # and the detector back-projects onto that (``detect``'s ground).
        self._ground = None if sc.terrain.flat else Surface(sc.terrain).height
        self.renderer = CameraRenderer(model, CAMERA, w, h, self._ground)
        self.mask = SelfMask(self.intr, body_parts(self.geom), spec.self_mask_margin)
        # Pixel centres spread over the frame, edges included, to tell a frame the
        # self-mask hides entirely (9 x 7 rays: a few microseconds a frame).
        cols, rows = np.meshgrid(np.linspace(0.5, w - 0.5, 9), np.linspace(0.5, h - 0.5, 7))
        self._probe = (cols.ravel(), rows.ravel())
        self.map = ObstacleMap(spec)
        self._noise = streams.stream(sc.run.seed, streams.PIXEL_NOISE)
        self._drop = streams.stream(sc.run.seed, streams.FRAME_DROP)
        ang = np.linspace(0.0, 2.0 * math.pi, RIM_POINTS, endpoint=False)
        base = [self._ground_at(o.x, o.y) for o in sc.obstacles]
        self._rims = np.array([[[*xy, o.height + b] for xy in
                                footprints.grown_outline(o, 0.0, RIM_POINTS // 4)] if o.is_box
                               else [[o.x + o.radius * math.cos(a), o.y + o.radius * math.sin(a),
                                      o.height + b] for a in ang]
                               for o, b in zip(sc.obstacles, base, strict=True)]).reshape(-1, 3)
        self._n_true = len(sc.obstacles)
        self._none = FrameResult((), ())

    def _ground_at(self, x: float, y: float) -> float:
        """The terrain's height at (x, y), m (0.0 on the flat floor)."""
        return 0.0 if self._ground is None else float(self._ground(x, y))

    def close(self) -> None:
        """Free the GL context."""
        self.renderer.close()

    def obstacles(self) -> tuple[Obstacle, ...]:
        """The confirmed obstacles (what the controller may avoid)."""
        return self.map.obstacles()

    def _qpos(self, state: SystemState) -> np.ndarray:
        if self._live is not None:
            return np.array(self._live.data.qpos)
        return qpos_of_state(state, self.geom, self._layout)

    def _inside(self, cols, rows, in_front) -> np.ndarray:
        b = self.spec.border
        return in_front & (cols >= b) & (cols <= self.intr.width - b) & (rows >= b) \
            & (rows <= self.intr.height - b)

    def _truth_in_view(self, true: SystemState) -> np.ndarray:
        if not self._n_true:
            return np.zeros(0, bool)
        pose = CameraPose.of_uav(true.uav.pos, true.uav.yaw, self.mount)
        inside = self._inside(*project(self.intr, pose, self._rims))
        return inside.reshape(self._n_true, RIM_POINTS).all(axis=1)

    def step(self, k: int, true: SystemState, measured: SystemState) -> PerceptionRow:
        """Perception at control instant k.

        Args:
            k: the control period's index (a frame every ``period`` of them).
            true: the plant's state (what the camera sees).
            measured: the controller's state (where perception believes it is).

        Returns:
            The period's row; ``obstacles()`` then gives the updated map.

        Raises:
            BlindCameraError: the frame cannot show the floor (one colour, or the
                camera outside its clip planes); the runner ends the run as ``error``.
        """
        in_view = self._truth_in_view(true)
        if k % self.period:
            return PerceptionRow(False, False, self._none, tuple(self.map.tracks), in_view,
                                 self.map.overflow)
        sp = self.spec
        # The drop stream draws once per frame, the noise stream once per rendered frame.
        lost = self._drop.random() < sp.drop_rate
        if lost:
            return PerceptionRow(False, True, self._none, tuple(self.map.tracks), in_view,
                                 self.map.overflow)
        try:
            rgb = self.renderer.render(self._qpos(true))
        except BlindCameraError as exc:
            raise BlindCameraError(f"the UAV camera is blind at t = {true.t:.1f} s: {exc}") \
                from None
        if (rgb == rgb[0, 0]).all():  # the floor's texture is never one colour
            raise BlindCameraError(
                f"the UAV camera is blind at t = {true.t:.1f} s: its frame is one colour "
                f"{tuple(int(v) for v in rgb[0, 0])}, so it cannot show the floor")
        if sp.pixel_noise > 0.0:
            noisy = rgb + sp.pixel_noise * self._noise.standard_normal(rgb.shape)
            rgb = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
        u, m = measured.uav, measured.marv
        pose = CameraPose.of_uav(u.pos, u.yaw, self.mount)
        body = self.mask.pose(m.x0, m.y0, m.psi, self.geom)

        def masked(cols, rows):
            return self.mask.masked(pose, body, cols, rows)

        if masked(*self._probe).all():  # a mask over the whole frame: nothing can be seen
            raise BlindCameraError(
                f"the UAV camera is blind at t = {true.t:.1f} s: the mask of the MARV's own "
                f"bodies (perception.self_mask_margin = {sp.self_mask_margin:g} m) covers "
                "the whole frame")
        result = detect(rgb, self.intr, pose, sp, masked, self._ground)

        def visible(x: float, y: float) -> bool:
            top = sp.obstacle_height + self._ground_at(x, y)
            c, r, front = project(self.intr, pose, np.array([[x, y, top]]))
            return bool(self._inside(c, r, front)[0] and not masked(c, r)[0])

        self.map.update(result.detections, true.t, visible)
        return PerceptionRow(True, False, result, tuple(self.map.tracks), in_view,
                             self.map.overflow)
