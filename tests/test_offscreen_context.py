"""One GL setup (perception.render.offscreen_context) for the UAV camera and the video."""

import mujoco
import numpy as np
import pytest

from marv_mujoco.perception import PerceptionSetupError
from marv_mujoco.perception.render import CameraRenderer, offscreen_context
from marv_mujoco.video.renderer import FrameRenderer

XML = """<mujoco><worldbody><light pos="0 0 3"/>
<geom type="plane" size="2 2 .1" rgba=".2 .8 .2 1"/>
<camera name="down" pos="0 0 1" xyaxes="1 0 0 0 1 0"/></worldbody></mujoco>"""


def _model():
    m = mujoco.MjModel.from_xml_string(XML)
    m.vis.global_.offwidth, m.vis.global_.offheight = 32, 24
    return m


def test_the_context_draws_off_screen():
    m = _model()
    ctx, con = offscreen_context(m, 32, 24, mujoco.mjtFontScale.mjFONTSCALE_100)
    try:
        assert con.currentBuffer == mujoco.mjtFramebuffer.mjFB_OFFSCREEN
    finally:
        con.free()
        ctx.free()
    r = CameraRenderer(m, "down", 32, 24)
    try:
        rgb = r.render(np.zeros(m.nq))
    finally:
        r.close()
    assert (rgb[..., 1] > rgb[..., 0]).all()  # the green floor fills the frame


@pytest.mark.parametrize("broken", ["GLContext", "MjrContext"])
def test_a_gl_failure_is_a_perception_setup_error_naming_mujoco_gl(monkeypatch, broken):
    def fail(*args, **kwargs):
        raise mujoco.FatalError("gladLoadGL error") if broken == "MjrContext" \
            else RuntimeError("no display")
    monkeypatch.setattr(mujoco, broken, fail)
    with pytest.raises(PerceptionSetupError, match="MUJOCO_GL=egl"):
        CameraRenderer(_model(), "down", 32, 24)
    # The video renderer lets it through: video.gl picked the backend and reports it.
    with pytest.raises((RuntimeError, mujoco.FatalError)):
        FrameRenderer(_model(), 32, 24, inset_camera="")


def test_the_camera_and_the_fast_video_draw_coarse_meshes_the_high_video_does_not():
    def quality(m):
        q = m.vis.quality
        return q.numslices, q.numstacks, q.numquads
    default = quality(_model())
    for make, want in ((lambda m: CameraRenderer(m, "down", 32, 24), (12, 6, 1)),
                       (lambda m: FrameRenderer(m, 32, 24, "fast", ""), (12, 6, 1)),
                       (lambda m: FrameRenderer(m, 32, 24, "high", ""), default)):
        m = _model()
        make(m).close()
        assert quality(m) == want
    assert default != (12, 6, 1)
