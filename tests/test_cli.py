"""marv-sim run: the files, the schema, the ablation switches and the exit status."""

import json
import subprocess
import sys
import tomllib

import numpy as np
import pytest
import tomli_w

from marv_mujoco import scenario as scn

from .conftest import slow_fixture

SCHEMA = {
    "t": ("T",), "tractor_pose": ("T", 3), "trailer_poses": ("T", "N", 3), "poi": ("T", 3),
    "gamma": ("T", "N"), "uav_pos": ("T", 3), "uav_yaw": ("T",), "q": ("T", 6),
    "q_desired": ("T", 6), "tractor_velocity": ("T", 2), "tractor_command": ("T", 2),
    "uav_command": ("T", 4), "avoidance_active": ("T",), "gain_adjust_active": ("T",),
    "gains": ("T", 5),
}
SUMMARY_KEYS = {"status", "max_abs_gamma_deg", "jackknife", "min_poi_obstacle_distance_m",
                "path_progress_m", "path_error_rms_m", "formation_shape_error_rms",
                "wall_time_s", "realtime_factor"}


def run_cli(*args, cwd=None, backend="kinematic"):
    extra = ("--backend", backend) if backend else ()
    return subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "run", *args, *extra],
                          capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
@slow_fixture
def paper_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    r = run_cli("--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


def test_writes_trajectory_with_the_schema(paper_out):
    z = np.load(paper_out / "trajectory.npz")
    T, N = len(z["t"]), 2
    for key, shape in SCHEMA.items():
        want = tuple(T if s == "T" else N if s == "N" else s for s in shape)
        assert z[key].shape == want, key
    assert z["avoidance_active"].dtype == bool
    # trailer_poses are the axle midpoints of eq. (2): check the hitch geometry.
    tp, tr = z["trailer_poses"], z["tractor_pose"]
    hitch_from_front = tr[:, :2] - 0.30 * np.stack([np.cos(tr[:, 2]), np.sin(tr[:, 2])], 1)
    d = np.linalg.norm(hitch_from_front - tp[:, 0, :2], axis=1)
    np.testing.assert_allclose(d, 0.455, atol=1e-9)


def test_writes_summary_scenario_copy_and_figures(paper_out):
    s = json.loads((paper_out / "summary.json").read_text())
    assert SUMMARY_KEYS <= s.keys()
    assert s["status"] == "completed" and s["jackknife"] is False
    assert len(s["max_abs_gamma_deg"]) == 2
    assert set(s["formation_shape_error_rms"]) == {"rho_m", "alpha_deg", "beta_deg"}
    copy = scn.load(str(paper_out / "scenario.toml"))
    assert copy.controller == scn.load("paper-circle").controller
    assert copy.run.backend == "kinematic" and not (paper_out / "model.xml").exists()
    for f in ("fig3a_xy.png", "fig3b_formation_errors.png", "fig3c_gains.png", "fig3d_gamma.png"):
        assert (paper_out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_avoidance_ablation_collides_and_says_so(tmp_path):
    """Without avoidance the chain reaches the first obstacle: status collision, exit 1."""
    r = run_cli("--no-avoidance", "--no-plots", "--out", str(tmp_path))
    assert r.returncode == 1 and "Traceback" not in r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["ablation"]["avoidance"] is False
    assert s["status"] == "collision" and "touched obstacle 0" in s["reason"], s["reason"]
    z = np.load(tmp_path / "trajectory.npz")
    assert not z["avoidance_active"].any()
    assert 5.0 < z["t"][-1] < 30.0  # it stopped at the first contact (run.stop_on)


@pytest.mark.slow
def test_a_collision_that_does_not_stop_the_run_still_fails_it(tmp_path):
    doc = tomllib.loads(scn.scenario_path("paper-circle").read_text())
    doc["run"]["stop_on"] = []
    doc["ablation"] = {"avoidance": False}
    p = tmp_path / "through.toml"
    p.write_text(tomli_w.dumps(doc))
    r = run_cli(str(p), "--no-plots", "--out", str(tmp_path / "o"))
    assert r.returncode == 1, r.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["status"] == "collision" and "the run went on" in s["reason"]
    assert s["min_poi_obstacle_distance_m"] < 0.0  # the PoI crossed the first obstacle
    assert np.load(tmp_path / "o" / "trajectory.npz")["t"][-1] == pytest.approx(110.0)


@pytest.mark.slow
def test_gain_adjustment_ablation_keeps_nominal_gains(tmp_path):
    r = run_cli("--no-gain-adjustment", "--no-plots", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    z = np.load(tmp_path / "trajectory.npz")
    assert not z["gain_adjust_active"].any()
    assert np.all(z["gains"] == [1.0, 1.0, 1.0, 4.0, 4.0])


def test_gain_adjustment_acts_in_the_paper_run(paper_out):
    z = np.load(paper_out / "trajectory.npz")
    on = z["gain_adjust_active"]
    assert on.any()
    assert np.all(z["gains"][on, 3] < 4.0) and np.all(z["gains"][~on, 3] == 4.0)


def test_jackknife_exits_1_and_writes_everything(tmp_path):
    doc = tomllib.loads(scn.scenario_path("paper-circle").read_text())
    doc["run"]["jackknife_limit_deg"] = 15.0
    p = tmp_path / "jk.toml"
    p.write_text(tomli_w.dumps(doc))
    out = tmp_path / "o"
    r = run_cli(str(p), "--no-plots", "--out", str(out))
    assert r.returncode == 1 and "Traceback" not in r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "jackknife" and "gamma" in s["reason"]
    assert len(np.load(out / "trajectory.npz")["t"]) > 1


def test_bad_cli_arguments_exit_2(tmp_path):
    r = run_cli("--backend", "warp-drive", backend=None)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    r = run_cli("no-such-scenario")
    assert r.returncode == 2 and "no such scenario" in r.stderr
    r = run_cli("--duration", "-1", "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "--duration" in r.stderr


@pytest.mark.parametrize("argv,needle", [
    (("identify", "--seed", "-1"), "--seed"),
    (("sweep", "x.toml", "--workers", "0"), "--workers"),
    (("study", "ablation", "--samples", "0"), "--samples"),
    (("study", "no-such-study"), "invalid choice"),
    (("run", "--resolution", "12x7"), "--resolution"),
    (("run", "--fps", "nan"), "--fps"),
])
def test_malformed_flags_are_argparse_errors(argv, needle, capsys):
    """A malformed flag never reaches a command: argparse's usage line, exit 2."""
    from marv_mujoco.cli import main
    rc = main(list(argv))
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and err.startswith("usage:")


@pytest.mark.parametrize("value", ["inf", "1e300", "1e-9", "nan", "0"])
def test_duration_goes_through_the_scenario_validation(value, tmp_path, capsys):
    """--duration is refused exactly where run.duration in the file would be."""
    from marv_mujoco.cli import main
    rc = main(["run", "--backend", "kinematic", "--duration", value, "--out",
               str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "--duration" in err and "run.duration" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_elements_flag_switches_the_chain_task(tmp_path):
    """inside-corner: --elements poi is the paper's law, which lets a trailer hit the pillar."""
    args = ("inside-corner", "--backend", "kinematic", "--no-plots", "--quiet")
    r = run_cli(*args, "--elements", "poi", "--out", str(tmp_path / "poi"))
    assert r.returncode == 1, r.stderr
    s = json.loads((tmp_path / "poi" / "summary.json").read_text())
    assert s["status"] == "collision" and "trailer" in s["reason"]
    assert "chain_avoidance_weight" not in np.load(tmp_path / "poi" / "trajectory.npz")
    r = run_cli(*args, "--out", str(tmp_path / "all"))  # the scenario's own: "all"
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "all" / "summary.json").read_text())
    assert s["status"] == "completed" and s["min_hull_obstacle_distance_m"] > 0.1
    assert np.load(tmp_path / "all" / "trajectory.npz")["chain_avoidance_weight"].max() == 1.0
    scn_text = (tmp_path / "poi" / "scenario.toml").read_text()
    assert 'elements = "poi"' in scn_text
