"""A perceived run's log: render refuses one that lacks a key it needs, in one line."""

import json
import shutil

import numpy as np
import pytest

from marv_mujoco import log as trajectory_log
from marv_mujoco import scenario as scn
from marv_mujoco.cli import main
from marv_mujoco.video.frames import frame_specs, scene_for
from marv_mujoco.video.options import VideoOptions

from .test_input_guards import refused


@pytest.fixture(scope="module")
def perceived_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("perceived") / "r"
    assert main(["run", "paper-circle-perceived", "--backend", "kinematic", "--duration", "1",
                 "--no-plots", "--quiet", "--out", str(out)]) == 0
    sc = scn.load(str(out / "scenario.toml"))
    with np.load(out / "trajectory.npz") as z:
        arrays = {k: z[k] for k in z.files}
    return out, sc, arrays


def _without(tmp_path, arrays, key):
    path = tmp_path / f"no-{key}.npz"
    np.savez_compressed(path, **{k: v for k, v in arrays.items() if k != key})
    return path


@pytest.mark.slow
def test_each_key_is_either_required_or_not_needed_to_render(perceived_run, tmp_path):
    _out, sc, arrays = perceived_run
    assert {"map", "map_confirmed", "detections", "frame_processed"} <= arrays.keys()
    _model, layout = scene_for(sc)
    opts = VideoOptions()
    for key in sorted(arrays):
        path = _without(tmp_path, arrays, key)
        try:
            log = trajectory_log.load(path, sc)
        except trajectory_log.LogError as exc:
            assert "not a trajectory of this scenario" in str(exc) and key in str(exc), exc
            continue
        # Accepted: then the video must not need it (no KeyError half-way).
        assert sum(1 for _ in frame_specs(sc, log, opts, layout)) > 0, key


def test_render_of_a_perceived_log_without_its_map_is_refused_in_one_line(perceived_run,
                                                                          tmp_path, capsys):
    out, _sc, arrays = perceived_run
    run = shutil.copytree(out, tmp_path / "r")
    np.savez_compressed(run / "trajectory.npz",
                        **{k: v for k, v in arrays.items() if k != "map"})
    refused(capsys, ["render", str(run / "trajectory.npz")],
            "not a trajectory of this scenario", "missing map")
    assert not (run / "video.mp4").exists()


FULL_MAP = """
[perception]
max_tracks = 1

[[obstacles]]
x = 1.65
y = -0.8
radius = 0.1

[[obstacles]]
x = 2.35
y = -0.8
radius = 0.1
"""


@pytest.mark.slow
def test_a_full_map_is_counted_in_the_log_and_the_summary_and_warned_about(tmp_path, capsys):
    base = scn.scenario_path("paper-circle-perceived").read_text()
    base = base[:base.index("[perception]")]  # its perception table and obstacles replaced
    p = tmp_path / "full.toml"
    p.write_text(base + FULL_MAP.replace("[perception]", "[perception]\nenabled = true\n"
                                         'obstacles = "perceived"'))
    out = tmp_path / "r"
    assert main(["run", str(p), "--backend", "kinematic", "--duration", "2", "--no-plots",
                 "--quiet", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    with np.load(out / "trajectory.npz") as z:
        count, t, frames = z["map_overflow"], z["t"], z["frame_processed"]
    # One slot, two posts in every frame: the second is dropped from the first frame on.
    assert count[0] == 1 and count[-1] == frames.sum() and np.all(np.diff(count) >= 0)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["perception"]["map_overflow"] == {
        "dropped_detections": int(frames.sum()), "first_s": 0.0, "max_tracks": 1}
    assert f"map was full (1 tracks) from t = 0.0 s and dropped {int(frames.sum())}" in err
    assert "perception.max_tracks" in err and t[-1] == pytest.approx(2.0)
