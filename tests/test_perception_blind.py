"""A camera that cannot see says so: clip planes from the camera's geometry, blank frames are errors."""

import dataclasses

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.backends.mujoco_backend import MujocoBackend
from marv_mujoco.backends.scene_pose import qpos_of_state, scene_layout
from marv_mujoco.controllers import MarvState, Obstacle, SystemState, UavState, chain
from marv_mujoco.perception import BlindCameraError
from marv_mujoco.perception.detect import colour_mask
from marv_mujoco.perception.pipeline import CAMERA
from marv_mujoco.perception.render import CameraRenderer
from marv_mujoco.runner import simulate
from marv_mujoco.scenario.perception import Decoy, PerceptionSpec
from marv_mujoco.status import RunStatus

from .conftest import on_backend

OBSTACLE = Obstacle(0.0, -1.0, 0.15, 0.35)
SPEC = PerceptionSpec(enabled=True)


def _scene(settings, decoys=()):
    sc = scn.with_settings(scn.load("paper-circle"), settings, "test") if settings \
        else scn.load("paper-circle")
    return dataclasses.replace(sc, obstacles=(OBSTACLE,), decoys=decoys, perception=SPEC)


def _render(sc, uav):
    be = MujocoBackend(sc, *scn.initial_conditions(sc))
    r = CameraRenderer(be.model, CAMERA, *SPEC.resolution)
    try:
        tractor, gamma, _, _ = scn.initial_conditions(sc)
        psi = chain.headings(tractor[2], gamma)
        s = SystemState(0.0, MarvState(tractor[0], tractor[1], psi, 0.0, 0.0, np.zeros(len(psi))),
                        UavState(np.array(uav, float), np.zeros(3), 0.0, 0.0))
        return be.model.stat.extent, r.render(qpos_of_state(s, sc.controller.geometry,
                                                             scene_layout(be)))
    finally:
        r.close()


# The scene's size must not matter: a 50 m circle put the near plane (0.01 x the
# extent) past the obstacle's top, and a 70 m one or a 100 m decoy past the floor.
SCENES = {"2 m circle": ({}, ()), "50 m circle": ({"path.radius": 50.0}, ()),
          "70 m circle": ({"path.radius": 70.0}, ()),
          "100 m decoy": ({}, (Decoy((0.0, 60.0), (100.0, 100.0)),))}


@pytest.mark.parametrize("name", SCENES)
@pytest.mark.slow
def test_the_obstacle_top_is_seen_whatever_the_scenes_size(name):
    extent, rgb = _render(_scene(*SCENES[name]), (OBSTACLE.x, OBSTACLE.y + 0.3, 1.3))
    top = colour_mask(rgb, SPEC)
    # A 0.15 m top 0.95 m below the camera covers about 500 px; the floor is visible too.
    assert top.sum() > 400, (name, extent, top.sum())
    assert len(np.unique(rgb.reshape(-1, 3), axis=0)) > 10
    if name != "2 m circle":
        assert extent > 50.0  # the scene really is large


def test_a_camera_at_the_floor_is_an_error_not_an_empty_frame():
    with pytest.raises(BlindCameraError, match="above the ground"):
        _render(_scene({}), (OBSTACLE.x + 1.0, OBSTACLE.y, 0.003))


def test_a_blank_frame_ends_the_run_as_an_error_and_keeps_its_log(monkeypatch):
    sc = on_backend(scn.load("paper-circle-perceived"), "kinematic")
    sc = dataclasses.replace(sc, run=dataclasses.replace(sc.run, duration=3.0))
    draw = CameraRenderer.render

    def black_after_1s(self, qpos):
        rgb = draw(self, qpos)
        black_after_1s.calls += 1
        return rgb if black_after_1s.calls <= 6 else np.zeros_like(rgb)

    black_after_1s.calls = 0
    monkeypatch.setattr(CameraRenderer, "render", black_after_1s)
    r = simulate(sc)
    assert r.status is RunStatus.ERROR
    assert "blind at t = 1.2 s" in r.reason and "one colour (0, 0, 0)" in r.reason, r.reason
    log = r.log.arrays()
    assert log["t"][-1] == pytest.approx(1.1) and log["frame_processed"].sum() == 6


def test_the_videos_uav_inset_sees_the_obstacle_in_a_70_m_scene():
    from marv_mujoco.video.renderer import FrameRenderer, View

    sc = _scene({"path.radius": 70.0})
    be = MujocoBackend(sc, *scn.initial_conditions(sc))
    tractor, gamma, _, _ = scn.initial_conditions(sc)
    psi = chain.headings(tractor[2], gamma)
    s = SystemState(0.0, MarvState(tractor[0], tractor[1], psi, 0.0, 0.0, np.zeros(len(psi))),
                    UavState(np.array([OBSTACLE.x, OBSTACLE.y + 0.3, 1.3]), np.zeros(3), 0.0,
                             0.0))
    r = FrameRenderer(be.model, 320, 240)
    try:
        rgb = r.render(qpos_of_state(s, sc.controller.geometry, scene_layout(be)),
                       View(lookat=(OBSTACLE.x, OBSTACLE.y, 0.0)), None).copy()
    finally:
        r.close()
    w, h = 320 // 4, 240 // 4
    inset = rgb[12:12 + h, 320 - 12 - w:320 - 12]  # top right, 12 px in
    # The obstacle's top, and the floor's checkerboard around it (black when clipped).
    assert colour_mask(inset, SPEC).sum() > 10 and np.median(inset) > 100


@pytest.mark.parametrize("margin, blind", [(0.03, False), (100.0, True)])
def test_a_self_mask_over_the_whole_frame_is_an_error(margin, blind):
    """A camera whose every pixel is masked as the MARV itself sees nothing: it says so."""
    sc = scn.with_settings(scn.load("paper-circle-perceived"),
                           {"run.backend": "kinematic", "run.duration": 1.0,
                            "perception.self_mask_margin": margin}, "test")
    r = simulate(sc)
    if blind:
        assert r.status is RunStatus.ERROR
        assert "blind at t = 0.0 s" in r.reason and "self_mask_margin = 100 m" in r.reason
        assert "covers the whole frame" in r.reason
    else:
        assert r.status is RunStatus.COMPLETED, r.reason
        assert r.log.arrays()["frame_processed"].sum() == 6  # 5 Hz over 0..1 s
