"""[terrain], [[terrain.kerbs]] and [[trailers]]: read into Scenario, bad input named in one line."""

import math
import subprocess
import sys
import tomllib

import numpy as np
import pytest
import tomli_w

from marv_mujoco import scenario as scn
from marv_mujoco.controllers import paths
from marv_mujoco.terrain import Kerb, TerrainSpec

BASE = {"path": {"kind": "circle", "radius": 2.0}, "run": {"backend": "kinematic"}}


def load(tmp_path, **tables):
    p = tmp_path / "s.toml"
    p.write_text(tomli_w.dumps({**BASE, **tables}))
    return scn.load(str(p))


def test_no_terrain_table_is_the_flat_floor_untouched():
    sc = scn.parse(dict(BASE))
    assert sc.terrain == TerrainSpec() and sc.terrain.flat and sc.trailers == ()
    assert "terrain" not in scn.to_dict(sc) and "trailers" not in scn.to_dict(sc)


def test_terrain_keys_in_degrees_and_kerbs_are_read(tmp_path):
    sc = load(tmp_path, terrain={
        "slope_deg": 10.0, "slope_direction_deg": 90.0, "noise_amplitude": 0.02,
        "noise_wavelength": 0.8, "noise_seed": 7, "rut_depth": 0.03, "rut_direction_deg": 45.0,
        "bumps": [[1.0, 2.0, 0.3, 0.05]], "resolution": 0.05,
        "kerbs": [{"center": [5.0, 0.0], "size": [1.0, 0.5], "yaw_deg": 30.0, "height": 0.04,
                   "shape": "ramp"}]})
    t = sc.terrain
    assert t.slope == pytest.approx(math.radians(10)) and t.rut_direction == pytest.approx(
        math.radians(45))
    assert t.noise_seed == 7 and t.bumps == ((1.0, 2.0, 0.3, 0.05),)
    assert t.kerbs == (Kerb((5.0, 0.0), (1.0, 0.5), math.radians(30), 0.04, "ramp"),)
    # The resolved copy reads back to the same scenario (center and size now given).
    again = scn.parse(tomllib.loads(scn.dumps(sc)), sc.source)
    assert again == sc


def test_default_grid_covers_the_path_and_the_chains_reach(tmp_path):
    sc = load(tmp_path, terrain={"slope_deg": 5.0})
    t = sc.terrain
    g = sc.controller.geometry
    reach = sum(g.hitch_offsets) + sum(g.trailer_lengths) + g.poi_offset
    pts = paths.path_polyline(sc.path_geometry, samples=200)
    lo = np.array(t.center) - 0.5 * np.array(t.size)
    hi = np.array(t.center) + 0.5 * np.array(t.size)
    assert np.all(pts.min(0) - reach - 1.0 >= lo) and np.all(pts.max(0) + reach + 1.0 <= hi)
    given = load(tmp_path, terrain={"slope_deg": 5.0, "size": [12.0, 11.0]}).terrain
    assert given.size == (12.0, 11.0) and given.center == t.center
    # An endless line: as far as the run can drive, both ways from the start.
    line = load(tmp_path, terrain={"slope_deg": 5.0},
                path={"kind": "line", "start": [0.0, 0.0], "heading": 0.0},
                run={"backend": "kinematic", "duration": 400.0}).terrain
    assert line.size[0] >= 2 * 0.15 * 400.0 and line.center[0] == pytest.approx(0.0, abs=1e-9)


def test_height_map_file_is_relative_to_the_scenario(tmp_path):
    np.save(tmp_path / "field.npy", np.arange(12.0).reshape(3, 4))
    sc = load(tmp_path, terrain={"file": "field.npy", "file_height_range": [0.0, 0.1],
                                 "size": [10.0, 10.0]})
    assert sc.terrain.file == str(tmp_path / "field.npy") and sc.terrain.has_grid


def test_trailers_payload_one_entry_per_trailer(tmp_path):
    sc = load(tmp_path, trailers=[{"payload_mass": 5.0, "payload_com": [0.05, 0.1]}, {}])
    assert sc.trailers == (scn.TrailerLoad(5.0, (0.05, 0.1)), scn.TrailerLoad())


def _bad_npy(tmp_path):
    np.save(tmp_path / "nan.npy", np.array([[0.0, np.nan], [1.0, 2.0]]))
    np.save(tmp_path / "line.npy", np.zeros(5))
    (tmp_path / "junk.png").write_bytes(b"not a png")


@pytest.mark.parametrize("tables,needle", [
    ({"terrain": {"slope_deg": 90.0}}, "terrain.slope_deg = 90.0: must be within 0..30 deg"),
    ({"terrain": {"slope_deg": -5.0}}, "terrain.slope_deg = -5.0: must be >= 0"),
    ({"terrain": {"resolution": 0.001, "slope_deg": 1.0}}, "terrain.resolution = 0.001"),
    ({"terrain": {"size": [0.0, 5.0]}}, "terrain.size = (0.0, 5.0): must be > 0"),
    ({"terrain": {"slope_deg": 1.0, "size": [300.0, 300.0], "resolution": 0.05}},
     "terrain.size = [300.0, 300.0]: 6001 x 6001 samples"),
    ({"terrain": {"noise_amplitude": 0.02, "noise_wavelength": 0.05}},
     "terrain.noise_wavelength = 0.05: must be >= 2 terrain.resolution"),
    ({"terrain": {"rut_depth": 0.02, "rut_width": 2.0, "rut_spacing": 1.0}},
     "terrain.rut_width = 2.0: must be <= terrain.rut_spacing"),
    ({"terrain": {"bumps": [[0.0, 0.0, -1.0, 0.1]]}}, "terrain.bumps[0]"),
    ({"terrain": {"file": "missing.npy"}}, "terrain.file = "),
    ({"terrain": {"file": "field.tif"}}, "must be a .png or .npy height map"),
    ({"terrain": {"file": "nan.npy", "file_height_range": [0.0, 1.0]}}, "non-finite heights"),
    ({"terrain": {"file": "line.npy"}}, "must hold a 2-D grid"),
    ({"terrain": {"file": "junk.png"}}, "cannot be read as a .png height map"),
    ({"terrain": {"kerbs": [{"center": [5.0, 0.0], "size": [1.0, 1.0], "height": -0.05}]}},
     "terrain.kerbs[0].height = -0.05: must be > 0"),
    ({"terrain": {"kerbs": [{"center": [5.0, 0.0], "size": [1.0, 1.0], "shape": "wall"}]}},
     "terrain.kerbs[0].shape = 'wall': allowed: box, ramp"),
    ({"terrain": {"kerbs": [{"center": [5.0, 0.0]}]}}, "needs center = [x, y] and size"),
    ({"terrain": {"kerbs": [{"center": [2.0, 0.0], "size": [3.0, 3.0], "height": 0.05}]}},
     "the start is on this kerb"),
    ({"terrain": {"slope_deg": 5.0, "center": [50.0, 50.0], "size": [5.0, 5.0]}},
     "the start is off the terrain"),
    ({"terrain": {"roughness": 1.0}}, "terrain.roughness = 1.0: unknown key"),
    ({"trailers": [{"payload_mass": 1.0}]}, "needs one [[trailers]] entry per trailer (2)"),
    ({"trailers": [{"payload_mass": -1.0}, {}]}, "trailers[0].payload_mass = -1.0: must be >= 0"),
    ({"trailers": [{"payload_com": [1.0]}, {}]}, "trailers[0].payload_com"),
])
def test_bad_terrain_is_one_clear_line(tmp_path, tables, needle):
    _bad_npy(tmp_path)
    with pytest.raises(scn.ScenarioError) as e:
        load(tmp_path, **tables)
    msg = str(e.value)
    assert needle in msg and "\n" not in msg and str(tmp_path / "s.toml") in msg


@pytest.mark.parametrize("terrain,needle", [
    ({"slope_deg": 95.0}, "terrain.slope_deg"),
    ({"file": "nowhere.png"}, "no such file"),
])
def test_cli_refuses_bad_terrain_with_exit_2(tmp_path, terrain, needle):
    p = tmp_path / "s.toml"
    p.write_text(tomli_w.dumps({**BASE, "terrain": terrain}))
    r = subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "run", str(p), "--out",
                        str(tmp_path / "out"), "--no-plots"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr and needle in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_a_trailers_payload_is_set_by_its_dotted_key(tmp_path):
    sc = load(tmp_path, trailers=[{}, {}])
    again = scn.with_settings(sc, {"trailers[1].payload_mass": 7.5}, "--set")
    assert again.trailers[1].payload_mass == 7.5 and again.trailers[0].payload_mass == 0.0
    with pytest.raises(scn.ScenarioError, match="trailers"):
        scn.with_settings(scn.parse(dict(BASE)), {"trailers[0].payload_mass": 1.0}, "--set")


def test_a_kerb_under_the_chassis_between_the_wheels_is_refused(tmp_path):
    tractor = scn.initial_conditions(scn.parse(dict(BASE)))[0]
    ahead = [tractor[0] + 0.1 * math.cos(tractor[2]), tractor[1] + 0.1 * math.sin(tractor[2])]
    with pytest.raises(scn.ScenarioError, match=r"kerbs\[0\].*the tractor .*stands over it"):
        load(tmp_path, terrain={"kerbs": [{"center": ahead, "size": [0.1, 0.1], "height": 0.03}]})
