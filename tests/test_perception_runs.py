"""Perception in closed loop: paper-circle-perceived on both backends, blind cameras, faults, bad input."""

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from marv_mujoco import metrics
from marv_mujoco import scenario as scn
from marv_mujoco.backends.mujoco_backend import MujocoBackend
from marv_mujoco.controllers import avoidance
from marv_mujoco.models import robots
from marv_mujoco.perception.pipeline import CAMERA
from marv_mujoco.perception.render import CameraRenderer
from marv_mujoco.runner import simulate
from marv_mujoco.status import RunStatus

from .conftest import on_backend, slow_fixture

BACKENDS = ("kinematic", "mujoco")


def _with(sc, **perception):
    return dataclasses.replace(sc, perception=dataclasses.replace(sc.perception, **perception))


def _short(sc, duration):
    return dataclasses.replace(sc, run=dataclasses.replace(sc.run, duration=duration))


@pytest.fixture(scope="module")
@slow_fixture
def perceived():
    runs = {}
    for be in BACKENDS:
        sc = on_backend(scn.load("paper-circle-perceived"), be)
        r = simulate(sc)
        log = r.log.arrays()
        runs[be] = (sc, r, log, metrics.run_summary(r, sc, log))
    return runs


def test_the_perceived_scenario_is_the_paper_scenario_with_a_camera():
    a, b = scn.load("paper-circle-perceived"), scn.load("paper-circle")
    assert a.obstacles == b.obstacles and a.controller == b.controller and a.path == b.path
    assert a.perception.perceived and a.perception.enabled and not b.perception.enabled
    assert len(a.decoys) == 1


@pytest.mark.parametrize("backend", BACKENDS)
def test_paper_circle_perceived_completes_as_safely_as_the_oracle(perceived, paper_run,
                                                                  paper_run_mujoco, backend):
    sc, r, log, s = perceived[backend]
    osc, oracle = paper_run if backend == "kinematic" else paper_run_mujoco
    o = metrics.run_summary(oracle, osc)
    assert r.status is RunStatus.COMPLETED, r.reason
    assert s["jackknife"] is False and s.get("collisions", 0) == 0
    # Measured: within 1 mm on both backends.
    assert abs(s["min_poi_obstacle_distance_m"] - o["min_poi_obstacle_distance_m"]) < 0.05
    assert max(s["max_abs_gamma_deg"]) < 95.0


@pytest.mark.parametrize("backend", BACKENDS)
def test_each_obstacle_is_confirmed_before_it_matters_and_localised(perceived, backend):
    sc, _r, _log, s = perceived[backend]
    reach = avoidance.influence_radius(sc.controller.potential)
    assert s["perception_obstacles_confirmed"] == 2 and s["perception_false_tracks"] == 0
    for o, e in zip(sc.obstacles, s["perception"]["obstacles"], strict=True):
        # Confirmed while the PoI was still outside the obstacle's influence region.
        assert e["poi_distance_at_confirmation_m"] + o.radius > reach
        assert e["centre_error_m"] <= 0.03  # measured 0.4 mm (kinematic), 0.5 mm (MuJoCo)
        assert abs(e["radius_error_m"]) <= 0.02  # measured -3 mm


def test_the_controller_only_ever_avoided_confirmed_obstacles(perceived):
    _sc, _r, log, _s = perceived["kinematic"]
    assert np.isnan(log["U"]).all() and np.isnan(log["obstacles_believed"]).all()
    # Before the first confirmation the controller knew of nothing and did not avoid.
    first = np.flatnonzero(log["map_confirmed"].any(axis=1))[0]
    assert not log["avoidance_active"][:first].any() and log["avoidance_active"][first:].any()
    # map_U holds the potentials of the confirmed tracks, and only of those.
    u = log["map_U"]
    assert np.array_equal(~np.isnan(u), log["map_confirmed"])


def test_the_decoy_is_seen_rejected_as_not_round_and_never_confirmed(perceived):
    for be in BACKENDS:
        d = perceived[be][3]["perception"]["decoys"][0]
        assert d["rejected_frames"] >= 20 and d["rejections"]["shape"] >= 20
        assert d["confirmed_as_obstacle"] is False


def test_detections_match_segmentation_ground_truth(perceived):
    """Per-frame precision and recall against the rendered geom ids (MuJoCo backend)."""
    sc, _r, log, _s = perceived["mujoco"]
    be = MujocoBackend(sc, *scn.initial_conditions(sc))
    m = be.model
    r = CameraRenderer(m, CAMERA, *sc.perception.resolution)
    obstacle = {m.geom(f"obstacle{i}").id: i for i in range(len(sc.obstacles))}
    marv = [g for g in range(m.ngeom) if m.body(m.geom_bodyid[g]).name.startswith("pioneer3dx/")]
    b = sc.perception.border
    tp = fn = fp = 0
    from scipy import ndimage
    try:
        for k in np.flatnonzero(log["frame_processed"]):
            seg = r.segment(log["qpos"][k])
            near_marv = ndimage.binary_dilation(np.isin(seg, marv), iterations=2)
            dets = log["detections"][k]
            dets = dets[~np.isnan(dets[:, 0])]
            matched = set()
            for g, i in obstacle.items():
                px = seg == g
                if not px.any():
                    continue
                rows, cols = np.nonzero(px)
                whole = rows.min() >= b and cols.min() >= b and rows.max() < seg.shape[0] - b \
                    and cols.max() < seg.shape[1] - b and not (px & near_marv).any()
                o = sc.obstacles[i]
                hit = [j for j, d in enumerate(dets) if math.hypot(d[0] - o.x, d[1] - o.y)
                       < o.radius]
                matched |= set(hit)
                if whole:
                    tp += bool(hit)
                    fn += not hit
            fp += len(dets) - len(matched)
    finally:
        r.close()
    assert tp >= 100  # measured: 126 frames, no false or missed detection
    assert tp / (tp + fp) >= 0.95 and tp / (tp + fn) >= 0.95, (tp, fp, fn)


def _contact_run(sc):
    r = simulate(sc)
    return r, r.log.arrays()


def test_a_blind_camera_gives_no_obstacles_and_the_physics_reports_the_collision():
    sc = _short(on_backend(scn.load("paper-circle-perceived"), "mujoco"), 40.0)
    r, log = _contact_run(_with(sc, drop_rate=1.0))
    assert log["frame_dropped"].sum() == (log["frame_processed"].size + 1) // 2
    assert not log["frame_processed"].any() and np.isnan(log["map"]).all()
    assert not log["avoidance_active"].any()
    assert r.status is RunStatus.COLLISION and "obstacle 0" in r.reason or "obstacle0" in r.reason


def test_a_camera_that_is_off_gives_no_obstacles_either():
    sc = _short(on_backend(scn.load("paper-circle-perceived"), "kinematic"), 40.0)
    r, log = _contact_run(_with(sc, enabled=False))
    assert "map" not in log and not log["avoidance_active"].any()
    assert r.status is RunStatus.COLLISION
    # The same scenario with the oracle's list avoids it.
    r2, _ = _contact_run(_with(sc, enabled=False, obstacles="oracle"))
    assert r2.status is RunStatus.COMPLETED


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.slow
def test_perception_runs_with_faults_are_bit_identical(backend):
    sc = _short(on_backend(scn.load("paper-circle-perceived"), backend), 20.0)
    sc = _with(sc, pixel_noise=12.0, drop_rate=0.3)
    sc = dataclasses.replace(sc, sensing=dataclasses.replace(
        sc.sensing, position_std=0.005, heading_std=0.005, delay_steps=1))
    a, b = simulate(sc).log.arrays(), simulate(sc).log.arrays()
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k
    assert a["frame_dropped"].any() and a["detections"][~np.isnan(a["detections"])].size


@pytest.mark.slow
def test_a_camera_pose_error_moves_the_map_by_as_much():
    # A measured UAV 4 cm off in x and y places everything 4 cm off in x and y (the
    # shared 4 cm in z changes the scale by 4 / 91, a few mm at the obstacles).
    sc = _short(on_backend(scn.load("paper-circle-perceived"), "kinematic"), 30.0)
    sc = dataclasses.replace(sc, sensing=dataclasses.replace(sc.sensing, position_bias=0.04))
    s = metrics.run_summary(simulate(sc), sc)
    err = s["perception"]["obstacles"][0]["centre_error_m"]
    assert err == pytest.approx(0.04 * math.sqrt(2), abs=0.01)


BAD = [
    ({"resolution": [0, 120]}, "perception.resolution"),
    ({"resolution": [160, 5000]}, "perception.resolution"),
    ({"resolution": [160.5, 120]}, "perception.resolution"),
    ({"rate_hz": 20.0}, "perception.rate_hz"),
    ({"rate_hz": 3.0}, "perception.rate_hz"),
    ({"rate_hz": 0.0}, "perception.rate_hz"),
    ({"hue_tolerance": 4.0}, "perception.hue_tolerance"),
    ({"min_saturation": 1.5}, "perception.min_saturation"),
    ({"min_value": -0.1}, "perception.min_value"),
    ({"drop_rate": 1.5}, "perception.drop_rate"),
    ({"confirm_ratio": 1.2}, "perception.confirm_ratio"),
    ({"confirm_after": 0}, "perception.confirm_after"),
    ({"max_radius": 0.03}, "perception.max_radius"),
    ({"pixel_noise": 300.0}, "perception.pixel_noise"),
    ({"border": 70}, "perception.border"),
    ({"smoothing": 0}, "perception.smoothing"),
    ({"smoothing": 500}, "perception.smoothing"),
    ({"obstacles": "map"}, "perception.obstacles"),
    ({"enabled": "yes"}, "perception.enabled"),
]


def _doc(**perception):
    import tomllib

    doc = tomllib.loads(scn.dumps(scn.load("paper-circle-perceived")))
    doc["perception"].update(perception)
    return doc


@pytest.mark.parametrize(("change", "key"), BAD)
def test_bad_perception_input_names_the_key(change, key):
    with pytest.raises(scn.ScenarioError, match=key.replace(".", r"\.")):
        scn.parse(_doc(**change), "bad.toml")


def test_perception_without_a_uav_camera_is_refused(monkeypatch):
    def no_camera():
        raise KeyError("no <camera name='down'> in the model")

    monkeypatch.setattr(robots, "bebop", no_camera)
    with pytest.raises(scn.ScenarioError, match="perception.enabled.*no usable down camera"):
        scn.parse(_doc(), "bad.toml")


def test_the_cli_exits_2_with_one_line_on_bad_perception_input(tmp_path):
    import tomli_w

    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(_doc(resolution=[0, 120])))
    r = subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "run", str(path),
                        "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "perception.resolution" in r.stderr
    assert not (tmp_path / "o").exists()


def _without_gl_choice():
    import os

    return {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}


@pytest.mark.slow
def test_the_cli_switches_to_perceived_obstacles(tmp_path):
    # No MUJOCO_GL in the environment: the CLI chooses the off-screen backend itself.
    out = tmp_path / "o"
    r = subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "run", "paper-circle",
                        "--backend", "kinematic", "--duration", "20", "--obstacles", "perceived",
                        "--no-plots", "--quiet", "--out", str(out)], capture_output=True, text=True,
                       env=_without_gl_choice())
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["perception"]["obstacles"][0]["first_confirmed_s"] is not None
    assert scn.load(str(out / "scenario.toml")).perception.perceived


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_perception_run_writes_the_perception_keys_of_the_schema(perceived, backend):
    from marv_mujoco import log as schema

    sc, _r, log, _s = perceived[backend]
    keys = {k.name for k in schema.SCHEMA if k.source == schema.PERCEPTION}
    assert keys <= set(log)
    assert schema.validate(log, 2, len(sc.obstacles), schema.widths(sc.perception)) == []
    assert log["map"].shape[1:] == (sc.perception.max_tracks, 5)
    # Frames at 5 Hz: every other control period, from the first.
    assert np.array_equal(np.flatnonzero(log["frame_processed"]),
                          np.arange(0, len(log["t"]), 2))
    # Ground truth in view: each obstacle is wholly in view for a stretch before it is passed.
    assert log["obstacles_in_view"].any(axis=0).all()


def test_the_video_boxes_the_detections_in_the_inset_and_draws_the_map(perceived):
    from marv_mujoco.video.frames import frame_specs, open_renderer
    from marv_mujoco.video.options import VideoOptions

    sc, _r, log, _s = perceived["kinematic"]
    opts = VideoOptions(width=640, height=480, fps=1, speed=1)
    r, layout = open_renderer(sc, opts)
    try:
        specs = list(frame_specs(sc, log, opts, layout))
        seen = [s for s in specs if len(s.overlay.detections)]
        assert seen and all(len(s.overlay.tracks) for s in specs[-5:])
        spec = seen[len(seen) // 2]
        with_marks = r.render(spec.qpos, spec.view, spec.overlay).astype(int)
        bare = dataclasses.replace(spec.overlay, detections=np.zeros((0, 3)),
                                   tracks=np.zeros((0, 4)))
        without = r.render(spec.qpos, spec.view, bare).astype(int)
    finally:
        r.close()
    green = (with_marks[..., 1] > 200) & (with_marks[..., 0] < 90) & (with_marks[..., 2] < 120)
    h, w = green.shape
    inset = np.zeros_like(green)
    inset[:h // 4 + 14, w - w // 4 - 14:] = True
    assert green[inset].sum() >= 10 and not green[~inset].any()
    changed = np.abs(with_marks - without).sum(axis=2) > 30
    assert changed[~inset].sum() >= 10  # the map's discs in the main view


def test_the_environments_refuse_perceived_obstacles_rather_than_use_the_oracle():
    from marv_mujoco.envs.formation_env import MarvFormationEnv

    with pytest.raises(scn.ScenarioError, match="do not run perception"):
        MarvFormationEnv("paper-circle-perceived")


@pytest.mark.slow
def test_compare_runs_a_perceived_scenario_on_both_backends(tmp_path):
    out = tmp_path / "c"
    r = subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "compare",
                        "paper-circle-perceived", "--duration", "10", "--out", str(out)],
                       capture_output=True, text=True, env=_without_gl_choice())
    assert r.returncode == 0, r.stderr
    for be in BACKENDS:
        s = json.loads((out / be / "summary.json").read_text())
        assert s["perception"]["frames"] == 51


@pytest.mark.slow
def test_the_box_filter_keeps_the_detector_working_through_pixel_noise():
    sc = _short(on_backend(scn.load("paper-circle-perceived"), "kinematic"), 40.0)
    # Noise of 32 levels (std, each channel): filtered, the obstacle is found and passed.
    r = simulate(_with(sc, pixel_noise=32.0))
    s = metrics.run_summary(r, sc, r.log.arrays())
    assert r.status is RunStatus.COMPLETED
    assert s["perception"]["obstacles"][0]["centre_error_m"] < 0.01
    # Unfiltered, half that noise breaks the blobs apart and the MARV hits it.
    r = simulate(_with(sc, pixel_noise=16.0, smoothing=1))
    assert r.status is RunStatus.COLLISION
