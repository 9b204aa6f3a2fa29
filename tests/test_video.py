"""Headless MP4 videos: frame count, codec, content, camera geometry, replay and errors."""

import dataclasses
import math
import os
import signal
import subprocess
import sys
import threading

import imageio
import imageio_ffmpeg
import mujoco
import numpy as np
import pytest

from marv_mujoco import composer
from marv_mujoco import scenario as scn
from marv_mujoco.runner import simulate
from marv_mujoco.video.encoder import Encoder, EncoderSettings, VideoWriteError
from marv_mujoco.video.frames import frame_specs
from marv_mujoco.video.options import VideoOptions
from marv_mujoco.video.poses import frame_times, interpolate
from marv_mujoco.video.renderer import FrameRenderer, View
from marv_mujoco.video.writer import iter_frames, scene_for, write_video

from .conftest import slow_fixture


def short(duration, backend="mujoco"):
    sc = scn.load("paper-circle")
    return dataclasses.replace(sc, run=dataclasses.replace(sc.run, duration=duration,
                                                           backend=backend))


@pytest.fixture(scope="module")
@slow_fixture
def clip(tmp_path_factory):
    sc = short(3.0)
    log = simulate(sc).log.arrays()
    path = tmp_path_factory.mktemp("video") / "clip.mp4"
    info = write_video(sc, log, path, VideoOptions(width=640, height=360), progress=False)
    return sc, log, path, info


def decode(path):
    with imageio.get_reader(str(path), "ffmpeg") as r:
        meta = r.get_meta_data()
        frames = [np.asarray(f) for f in r]
    return meta, frames


def test_clip_has_frame_count_resolution_and_codec(clip):
    _sc, _log, path, info = clip
    meta, frames = decode(path)
    # 3 s at 30 fps from t = 0: 91 frames, counted in the file, not by the renderer.
    assert len(frames) == imageio_ffmpeg.count_frames_and_secs(str(path))[0] == 91
    assert info["frames"] == len(frame_times(3.0, 30, 1)) == 91
    assert frames[0].shape == (360, 640, 3)
    assert meta["codec"] == "h264" and meta["fps"] == pytest.approx(30.0)


def test_frames_are_neither_blank_nor_constant(clip):
    _sc, _log, path, _info = clip
    _meta, frames = decode(path)
    for f in frames[::15]:
        assert f.std() > 10.0  # not blank
    diffs = [np.abs(a.astype(int) - b.astype(int)).mean() for a, b in zip(frames[:-1], frames[1:], strict=True)]
    assert min(diffs) > 0.0  # every frame differs from the previous one


def test_speed_shortens_the_video():
    assert len(frame_times(10.0, 30, 2.0)) == 151 and len(frame_times(10.0, 30, 1.0)) == 301


@pytest.mark.slow
def test_render_from_saved_log_reproduces_the_frames(tmp_path):
    from marv_mujoco.outputs import write_run
    sc = short(1.0)
    res = simulate(sc)
    write_run(res, sc, tmp_path, plots=False)
    opts = VideoOptions(width=320, height=180)
    original = [f.copy() for f in iter_frames(sc, res.log.arrays(), opts)]
    sc2 = scn.load(str(tmp_path / "scenario.toml"))
    with np.load(tmp_path / "trajectory.npz") as z:
        saved = {k: z[k] for k in z.files}
    replay = [f.copy() for f in iter_frames(sc2, saved, opts)]
    assert len(original) == len(replay) == 31
    for a, b in zip(original, replay, strict=True):
        assert np.array_equal(a, b)


@pytest.mark.slow
def test_kinematic_runs_render_in_the_same_scene():
    sc = short(2.0, "kinematic")
    log = simulate(sc).log.arrays()
    frames = [f.copy() for f in iter_frames(sc, log, VideoOptions(width=320, height=180))]
    assert len(frames) == 61 and frames[-1].std() > 10.0
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 0.5


@pytest.mark.slow
def test_marv_pixel_centroid_follows_the_logged_trajectory():
    """Top-down view: the MARV's pixels move the way its logged pose, projected, does."""
    sc = short(12.0)
    log = simulate(sc).log.arrays()
    model, layout = scene_for(sc)
    from marv_mujoco.backends.scene_pose import qpos_track
    track = qpos_track(log, layout)
    W, H = 640, 360
    r = FrameRenderer(model, W, H, "fast", segmentation=True)
    try:
        cam = model.camera("overview")
        d = mujoco.MjData(model)
        mujoco.mj_forward(model, d)
        cpos = d.cam_xpos[cam.id]
        f = (H / 2) / math.tan(math.radians(model.cam_fovy[cam.id] / 2))
        marv = {model.geom(i).id for i in range(model.ngeom)
                if model.body(model.geom_bodyid[i]).name.startswith("pioneer3dx")}

        def centroid(t):
            ids = r.segment(interpolate(track, log["t"], t, layout.quat_slices), View("overview"))
            rows, cols = np.nonzero(np.isin(ids, list(marv)))
            assert len(rows) > 100
            return np.array([cols.mean(), rows.mean()])

        def projected(t):
            pts = [interpolate(log["tractor_pose"][:, :2], log["t"], t),
                   interpolate(log["poi"][:, :2], log["t"], t)]
            X, Y = np.mean(pts, axis=0)
            z = cpos[2] - 0.1
            return np.array([W / 2 + f * (X - cpos[0]) / z, H / 2 - f * (Y - cpos[1]) / z])

        c0, c1 = centroid(0.0), centroid(12.0)
        p0, p1 = projected(0.0), projected(12.0)
        dc, dp = c1 - c0, p1 - p0
        assert np.linalg.norm(dp) > 20  # it moved on screen
        assert dc @ dp / (np.linalg.norm(dc) * np.linalg.norm(dp)) > 0.97
        assert np.linalg.norm(dc) == pytest.approx(np.linalg.norm(dp), rel=0.2)
        assert np.linalg.norm(c0 - p0) < 25 and np.linalg.norm(c1 - p1) < 25
    finally:
        r.close()


def run_cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "marv_mujoco.cli", *args], capture_output=True,
                          text=True, env=env)


@pytest.mark.slow
def test_unstartable_gl_backend_fails_clearly(tmp_path):
    env = dict(os.environ, MUJOCO_GL="osmesa")
    env.pop("PYOPENGL_PLATFORM", None)
    if subprocess.run([sys.executable, "-c", "import ctypes.util,sys; "
                       "sys.exit(0 if ctypes.util.find_library('OSMesa') else 1)"]).returncode == 0:
        env["MUJOCO_GL"] = "no-such-backend"
    r = run_cli("run", "--duration", "1", "--video", "--out", str(tmp_path / "o"), env=env)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and "no OpenGL backend" in r.stderr and "install" in r.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_cli_video_and_render(tmp_path):
    out = tmp_path / "run"
    r = run_cli("run", "--duration", "2", "--no-plots", "--video", "--resolution", "320x180",
                "--camera", "overview", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert (out / "video.mp4").stat().st_size > 1000
    r = run_cli("render", str(out / "trajectory.npz"), "--video", str(tmp_path / "again.mp4"),
                "--resolution", "320x180", "--camera", "overview")
    assert r.returncode == 0, r.stderr
    _m, a = decode(out / "video.mp4")
    _m, b = decode(tmp_path / "again.mp4")
    assert len(a) == len(b) == 61
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("args,needle", [
    (("--resolution", "12x7"), "--resolution"), (("--resolution", "wide"), "--resolution"),
    (("--fps", "0"), "--fps"), (("--speed", "-2"), "--speed")])
@pytest.mark.slow
def test_bad_video_options_exit_2(tmp_path, args, needle):
    r = run_cli("run", "--duration", "1", "--video", *args, "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr


def test_render_of_a_missing_log_exits_2(tmp_path):
    r = run_cli("render", str(tmp_path / "nope.npz"))
    assert r.returncode == 2 and "no such trajectory" in r.stderr


@pytest.mark.slow
def test_serial_and_threaded_writers_give_identical_frames(tmp_path):
    """The writer thread and ffmpeg's flip change nothing in the decoded frames."""
    sc = short(3.0, "kinematic")
    log = simulate(sc).log.arrays()
    opts = VideoOptions(width=640, height=360)
    decoded = []
    for depth in (0, 3):
        path = tmp_path / f"q{depth}.mp4"
        write_video(sc, log, path, opts, progress=False, settings=EncoderSettings(queue=depth))
        decoded.append(decode(path)[1])
    assert len(decoded[0]) == len(decoded[1]) == 91
    for a, b in zip(*decoded, strict=True):
        assert np.array_equal(a, b)
    # And the frames are the renderer's, top row first (not upside down).
    first = next(iter_frames(sc, log, opts)).astype(int)
    assert np.abs(decoded[1][0].astype(int) - first).mean() < 3.0
    assert np.abs(decoded[1][0].astype(int) - first[::-1]).mean() > 10.0


def _no_writer_thread():
    return not any(t.name == "ffmpeg-writer" for t in threading.enumerate())


@pytest.mark.parametrize("fault", ["encoder killed", "ctrl-c"])
@pytest.mark.slow
def test_a_fault_mid_video_leaves_no_file_and_no_thread(tmp_path, monkeypatch, fault):
    sc = short(3.0, "kinematic")
    log = simulate(sc).log.arrays()
    path = tmp_path / "video.mp4"
    path.write_bytes(b"the earlier video")
    submit, sent, pids = Encoder.submit, [], []

    def faulty(self, buf):
        sent.append(1)
        pids.append(self.pid)
        if len(sent) == 10:
            if fault == "ctrl-c":
                raise KeyboardInterrupt
            os.kill(self.pid, signal.SIGKILL)
        return submit(self, buf)

    monkeypatch.setattr(Encoder, "submit", faulty)
    error = KeyboardInterrupt if fault == "ctrl-c" else VideoWriteError
    with pytest.raises(error):
        write_video(sc, log, path, VideoOptions(width=320, height=180), progress=False)
    assert path.read_bytes() == b"the earlier video"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["video.mp4"]  # no temporary left
    assert _no_writer_thread()
    with pytest.raises(ProcessLookupError):  # ffmpeg is gone (and reaped)
        os.kill(pids[-1], 0)


@pytest.mark.slow
def test_the_chase_view_shows_the_whole_formation_over_the_paper_video():
    """Segmentation every 2 s of the paper video: the UAV's rotors span >= 55 px (the floor
    asked for is 40; the former 5 m view gave 50), and the UAV and the whole MARV lie
    inside the frame, 40 px from its edges, and clear of the UAV-camera inset."""
    sc = scn.with_settings(scn.load("paper-circle"), {"run.backend": "kinematic"}, "t")
    log = simulate(sc).log.arrays()
    model, layout = scene_for(sc)
    root = [model.body(model.geom_bodyid[i]).name.split("/")[0] for i in range(model.ngeom)]
    groups = {"uav": [i for i, r in enumerate(root) if r == "bebop"],
              "marv": [i for i, r in enumerate(root) if r == "pioneer3dx"]}
    W, H = 1280, 720
    r = FrameRenderer(model, W, H, "fast", segmentation=True)
    try:
        specs = list(frame_specs(sc, log, VideoOptions(), layout))[::60]
        assert len(specs) == 56
        for s in specs:
            ids = r.segment(s.qpos, s.view)
            for name, geoms in groups.items():
                mask = np.isin(ids, geoms)
                ys, xs = np.nonzero(mask)
                assert xs.size, (name, s.t)
                margin = min(xs.min(), W - 1 - xs.max(), ys.min(), H - 1 - ys.max())
                assert margin >= 40, (name, s.t, margin)
                # The inset covers the top-right quarter-size corner (renderer.py).
                assert not mask[:H // 4 + 14, W - W // 4 - 14:].any(), (name, s.t)
            ys, xs = np.nonzero(np.isin(ids, groups["uav"]))
            span = max(xs.max() - xs.min(), ys.max() - ys.min()) + 1
            assert span >= 55, (s.t, span)
    finally:
        r.close()


def test_markers_float_clear_of_the_floor():
    """Visual markers (group 1) have no face on the floor plane, where they would z-fight."""
    model, _ = scene_for(scn.load("paper-circle"))
    markers = [i for i in range(model.ngeom) if model.geom_group[i] == 1]
    assert any(model.geom(i).name.startswith("influence") for i in markers)
    for i in markers:
        bottom = model.geom_pos[i][2] - model.geom_size[i][2]
        assert bottom >= composer.MARKER_LIFT - 1e-12, model.geom(i).name
