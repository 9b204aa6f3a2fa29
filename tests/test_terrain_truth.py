"""What the loader, the environments and the outputs say on a terrain must be true there."""

import numpy as np
import pytest

from marv_mujoco import scenario as scn


def _slope(**terrain):
    doc = {"path": {"kind": "circle", "radius": 2.0},
           "run": {"backend": "kinematic", "duration": 2.0},
           "terrain": {"slope_deg": 10.0, **terrain}}
    return scn.parse(doc)


def test_env_formation_error_is_measured_above_the_ground():
    """The UAV starts on its formation point above the slope: its observed error is 0 there."""
    from marv_mujoco.envs import MarvFormationEnv, PaperPolicy
    env = MarvFormationEnv(_slope())
    obs, _ = env.reset(seed=1)
    err = obs[env.obs_spec.slices["uav_position_error"]]
    assert np.allclose(err, 0.0, atol=1e-9), err
    _, _, _, _, info = env.step(PaperPolicy(env)(obs))
    assert info["reward_terms"]["formation"] > -0.1   # not the -4 of a UAV 0.35 m off


def test_uav_start_check_uses_the_start_above_the_terrain():
    """The loader judges the UAV where the backends start it: above the ground under the PoI."""
    # The plane is 2.1 m high under the start: the flat formation height is underground
    # there, but the UAV starts 1.3 m above the slope, a valid start.
    sc = _slope(slope_origin=[-10.0, 0.0])
    z = scn.initial_conditions(sc)[2][2]
    assert z > 2.0
    # An obstacle standing on the ground, as tall as the UAV's flat start: on a
    # plane rising 0.13 m from the PoI to the UAV its top reaches the UAV's hull.
    doc = {"path": {"kind": "circle", "radius": 2.0},
           "run": {"backend": "kinematic", "duration": 2.0},
           "terrain": {"slope_deg": 10.0, "slope_direction_deg": 270.0},
           "obstacles": [{"x": 2.0, "y": -0.75, "radius": 0.05, "height": 1.2}]}
    with pytest.raises(scn.ScenarioError, match=r"obstacles\[0\].*overlaps the UAV's start"):
        scn.parse(doc)


def _field_scenario(folder):
    folder.mkdir(parents=True, exist_ok=True)
    np.save(folder / "field.npy", np.arange(16.0).reshape(4, 4))
    p = folder / "s.toml"
    p.write_text('[run]\nbackend = "kinematic"\nduration = 2.0\n[path]\nkind = "circle"\n'
                 'radius = 2.0\n[terrain]\nfile = "field.npy"\nfile_height_range = [0.0, 0.02]\n'
                 "size = [10.0, 10.0]\n")
    return p


def test_resolved_copy_of_a_height_map_scenario_loads_from_anywhere(tmp_path, monkeypatch):
    """A run's scenario.toml (``dumps``) names the height map so that it loads again."""
    src = _field_scenario(tmp_path / "here")
    monkeypatch.chdir(tmp_path)
    sc = scn.load("here/s.toml")               # a path relative to the working folder
    copy = tmp_path / "run" / "scenario.toml"
    copy.parent.mkdir()
    copy.write_text(scn.dumps(sc))
    again = scn.load(str(copy))
    assert again.terrain == sc.terrain and again.terrain.file == str(src.parent / "field.npy")
    # Settings re-resolved from the document keep naming the same file.
    assert scn.with_run(again, "--duration", duration=1.0).terrain == sc.terrain


def test_sweep_reads_height_maps_relative_to_the_file_that_names_them(tmp_path, monkeypatch):
    """A base's map is next to the base; a map named in the sweep file, next to the sweep."""
    from marv_mujoco.sweep import jobs, spec
    base = _field_scenario(tmp_path / "bases")
    (tmp_path / "sweeps").mkdir()
    np.save(tmp_path / "sweeps" / "other.npy", np.eye(5))
    sweep = tmp_path / "sweeps" / "w.toml"
    sweep.write_text(f'[sweep]\nname = "w"\nbase = "../bases/{base.name}"\n'
                     '[grid]\n"terrain.noise_seed" = [1]\n')
    other = tmp_path / "sweeps" / "v.toml"
    other.write_text(f'[sweep]\nname = "v"\nbase = "../bases/{base.name}"\n'
                     '[grid]\n"terrain.file" = ["other.npy"]\n')
    monkeypatch.chdir(tmp_path)                # neither folder is the working one
    for path, want in ((sweep, base.parent / "field.npy"),
                       (other, tmp_path / "sweeps" / "other.npy")):
        (job,) = jobs.expand(spec.load(str(path.relative_to(tmp_path))))
        assert not job.invalid, job.invalid
        # The executor parses the job's document with no file of its own (sweep.execute).
        assert scn.parse(job.doc, "run 0").terrain.file == str(want)


@pytest.mark.parametrize(("table", "key"), [("terrain", "slope_deg"), ("run", "tip_angle_deg")])
def test_a_degree_key_refused_for_its_sign_is_named_in_degrees(table, key):
    doc = {"path": {"kind": "circle", "radius": 2.0}, "run": {"backend": "kinematic"}}
    doc.setdefault(table, {})[key] = -5.0
    with pytest.raises(scn.ScenarioError) as e:
        scn.parse(doc)
    assert f"{table}.{key} = -5.0: must be" in str(e.value), str(e.value)


def test_height_map_of_complex_numbers_or_out_of_range_heights_is_refused(tmp_path):
    src = _field_scenario(tmp_path)
    np.save(tmp_path / "field.npy", (np.arange(16.0) + 1j).reshape(4, 4))
    with pytest.raises(scn.ScenarioError, match="terrain.file = .*real numbers"):
        scn.load(str(src))
    np.save(tmp_path / "field.npy", np.eye(4))
    src.write_text(src.read_text().replace("[0.0, 0.02]", "[0.0, 1e6]"))
    with pytest.raises(scn.ScenarioError, match=r"terrain.file_height_range = \[0.0, 1000000.0\]"):
        scn.load(str(src))


def test_sweeping_the_trailer_count_resizes_the_trailers_loads(tmp_path):
    from marv_mujoco.sweep import jobs, spec
    base = tmp_path / "b.toml"
    base.write_text('[run]\nbackend = "kinematic"\n[path]\nkind = "circle"\nradius = 2.0\n'
                    "[[trailers]]\npayload_mass = 2.0\n[[trailers]]\npayload_mass = 3.0\n")
    sweep = tmp_path / "w.toml"
    sweep.write_text('[sweep]\nname = "w"\nbase = "b.toml"\n[grid]\n"marv.n_trailers" = [1, 3]\n')
    one, three = jobs.expand(spec.load(str(sweep)))
    assert not one.invalid and not three.invalid, (one.invalid, three.invalid)
    loads = [t.payload_mass for t in scn.parse(three.doc, "run 1").trailers]
    assert loads == [2.0, 3.0, 3.0]
    assert [t.payload_mass for t in scn.parse(one.doc, "run 0").trailers] == [2.0]


def test_video_pose_of_a_kinematic_terrain_run_keeps_every_wheel_on_the_ground():
    """The rendered chain climbs the slope with the run, not frozen at its start's height."""
    import mujoco

    from marv_mujoco.backends.scene_pose import qpos_track
    from marv_mujoco.runner import simulate
    from marv_mujoco.terrain import Surface
    from marv_mujoco.video.frames import scene_for
    sc = scn.with_run(scn.load("slope-circle"), "test", backend="kinematic", duration=20.0)
    log = simulate(sc).log.arrays()
    assert np.ptp(log["element_z"][:, -1]) > 0.1           # the last trailer went downhill
    model, layout = scene_for(sc)
    q = qpos_track(log, layout)
    wheels = [*layout.tractor_wheels_q, *(j for pair in layout.trailer_wheels_q for j in pair)]
    bodies = [int(model.jnt_bodyid[np.flatnonzero(model.jnt_qposadr == j)[0]]) for j in wheels]
    radii = [layout.wheel_radius] * 2 + [layout.trailer_wheel_radius] * (len(wheels) - 2)
    surface, d = Surface(sc.terrain), mujoco.MjData(model)
    for k in range(0, len(q), 25):
        d.qpos[:] = q[k]
        mujoco.mj_kinematics(model, d)
        c = d.xpos[bodies]
        gap = c[:, 2] - np.array(radii) - surface.height(c[:, 0], c[:, 1])
        assert np.all(np.abs(gap) < 0.01), (k, gap)


def test_kinematic_run_is_the_same_with_or_without_payload():
    """docs/models.md: the ideal chain has no mass, so a payload changes nothing there."""
    from marv_mujoco.runner import simulate
    sc = _slope()
    loaded = scn.parse({**sc.raw, "trailers": [{"payload_mass": 10.0}] * 2})
    assert loaded.trailers[0].payload_mass == 10.0
    a, b = simulate(sc).log.arrays(), simulate(loaded).log.arrays()
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_a_grid_the_path_leaves_is_refused_but_a_short_drive_on_it_is_not():
    """Off the grid there is no ground in MuJoCo: a run must not drive the path off it."""
    small = {"noise_amplitude": 0.01, "center": [2.0, 0.0], "size": [6.0, 6.0]}
    with pytest.raises(scn.ScenarioError, match=r"terrain.size = \[6.0, 6.0\]: the path leaves"):
        scn.parse({"path": {"kind": "circle", "radius": 2.0},
                   "run": {"backend": "kinematic", "duration": 60.0}, "terrain": small})
    # 2 s at 0.15 m/s stays on it: only the distance the run can drive counts.
    scn.parse({"path": {"kind": "circle", "radius": 2.0},
               "run": {"backend": "kinematic", "duration": 2.0}, "terrain": small})


def test_a_height_map_that_is_a_folder_is_named_so(tmp_path):
    src = _field_scenario(tmp_path)
    (tmp_path / "field.npy").unlink()
    (tmp_path / "field.npy").mkdir()
    with pytest.raises(scn.ScenarioError, match="terrain.file = .*field.npy'?: is a folder"):
        scn.load(str(src))


def test_uav_camera_sees_a_slope_that_lies_below_z_0():
    """The camera's clip planes stand on the ground under it, not on the plane z = 0."""
    from marv_mujoco import metrics
    from marv_mujoco.runner import simulate
    doc = scn.read_scenario(scn.scenario_path("paper-circle-perceived"))
    # 1.3 m down under the start: the camera flies near z = 0, 1.3 m above the ground.
    doc["terrain"] = {"slope_deg": 10.0, "slope_origin": [9.4, 0.0]}
    doc["run"] = {**doc.get("run", {}), "backend": "kinematic", "duration": 8.0}
    sc = scn.parse(doc)
    result = simulate(sc)
    summary = metrics.run_summary(result, sc)
    assert summary["status"] == "completed", summary["reason"]
    assert summary["perception_obstacles_confirmed"] == 1


def test_grey_and_alpha_png_heights_come_from_the_grey_channel(tmp_path):
    import imageio.v3 as iio

    from marv_mujoco.terrain import TerrainSpec, _file_samples
    grey = np.tile(np.arange(0, 200, 20, dtype=np.uint8), (10, 1))       # a ramp along x
    alpha = np.tile(np.array([255, 0], np.uint8), (10, 5))               # varying opacity
    iio.imwrite(tmp_path / "la.png", np.dstack([grey, alpha]))
    spec = TerrainSpec(file=str(tmp_path / "la.png"), file_height_range=(0.0, 1.0),
                       size=(9.0, 9.0), resolution=1.0)
    assert np.allclose(_file_samples(spec, 10, 10)[0], np.linspace(0.0, 1.0, 10))
