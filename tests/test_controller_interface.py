"""The controller interface: the paper's stack through it, a user's controller, loading errors."""

import dataclasses
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from marv_mujoco import controller_kinds, metrics
from marv_mujoco import log as trajectory_log
from marv_mujoco import scenario as scn
from marv_mujoco.controllers import ControllerMemory, interface, stack
from marv_mujoco.controllers.interface import ControllerLoadError
from marv_mujoco.runner import Plant, simulate

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "control-interface.md"


def short(name, backend, duration, **settings):
    return scn.with_settings(scn.load(name), {"run.backend": backend, "run.duration": duration,
                                              **settings}, "test")


def direct_loop(sc):
    """The closed loop with ``stack.step`` called directly, as the runner did before the
    interface: the same plant, no controller object."""
    plant = Plant(sc)
    backend, cfg = plant.backend, plant.config
    mem = ControllerMemory(path_s=sc.initial.path_s)
    poses = []
    for k in range(plant.n_steps + 1):
        true_state = backend.observe()
        state, _fresh = plant.sensor.measure(true_state)
        out = stack.step(state, mem, cfg)
        mem = out.memory
        act = plant.channel.transmit(out.commands)
        poses.append((true_state.marv.x0, true_state.marv.y0, *true_state.marv.psi,
                      *true_state.uav.pos, *out.commands.tractor, *out.commands.uav))
        if k < plant.n_steps:
            backend.advance(act.commands, plant.sample_time)
    return np.array(poses)


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
@pytest.mark.slow
def test_paper_stack_through_the_interface_is_bit_identical(backend):
    sc = short("paper-circle", backend, 25.0)  # reaches the first obstacle's avoidance
    a = simulate(sc).log.arrays()
    assert a["avoidance_active"].any()
    ref = direct_loop(sc)
    got = np.column_stack([a["tractor_pose"][:, :2], a["tractor_pose"][:, 2:],
                           a["trailer_poses"][:, :, 2], a["uav_pos"], a["tractor_command"],
                           a["uav_command"]])
    assert got.shape == ref.shape
    assert np.array_equal(got, ref)  # bit for bit


def test_builtin_kinds_satisfy_the_protocol():
    for kind in controller_kinds.BUILTIN:
        c = controller_kinds.load(kind)
        assert isinstance(c, interface.Controller)
        assert c.signals <= interface.SIGNALS



def test_the_signals_of_an_output_are_its_fields_that_the_log_knows():
    """Neither commands and memory, nor a field the log has no key for, are signals."""
    @dataclasses.dataclass(frozen=True)
    class Output:
        commands: object
        memory: object
        path_s: float
        q_tilde: np.ndarray
        torque: float

    assert interface.output_signals(Output) == frozenset({"path_s", "q_tilde"})

def example_source() -> str:
    text = DOC.read_text()
    block = text.split("<!-- example: pure_pursuit.py -->", 1)[1]
    return re.search(r"```python\n(.*?)```", block, re.S).group(1)


@pytest.fixture(scope="module")
def example_module(tmp_path_factory):
    """The documentation's example, saved as a module on the path (and for workers)."""
    folder = tmp_path_factory.mktemp("user_controller")
    (folder / "pure_pursuit.py").write_text(example_source())
    sys.path.insert(0, str(folder))
    mp = pytest.MonkeyPatch()
    mp.setenv("PYTHONPATH", str(folder), prepend=":")
    yield folder
    mp.undo()
    sys.path.remove(str(folder))


def test_the_documented_example_is_about_thirty_lines():
    lines = [ln for ln in example_source().splitlines() if ln.strip()]
    assert len(lines) <= 32


def forward_line(backend, duration=60.0):
    doc = {"run": {"backend": backend, "duration": duration, "name": "pp"},
           "control": {"path_speed": 0.15}, "path": {"kind": "line"},
           "initial": {"lateral_offset": 0.2},
           "controller": {"kind": "pure_pursuit:PurePursuit"}}
    return scn.parse(doc, "test")


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
@pytest.mark.slow
def test_a_user_controller_runs_on_both_backends(example_module, backend):
    sc = forward_line(backend)
    res = simulate(sc)
    assert res.status.value == "completed"
    a = res.log.arrays()
    assert a["path_error"][0] == pytest.approx(0.2, abs=1e-9)
    assert a["path_error"][-100:].max() < 0.01  # pure pursuit converges onto the line
    assert np.degrees(np.abs(a["gamma"])).max() < 20.0
    # What it does not compute is absent, not faked.
    for absent in ("q_tilde", "gains", "avoidance_active", "U", "desired_point"):
        assert absent not in a
    assert trajectory_log.validate(a, 2, 0) == []
    s = metrics.run_summary(res, sc)
    assert s["gain_adjust_fraction"] is None and s["avoidance_episodes"] is None
    assert s["formation_shape_error_rms"]["rho_m"] is None
    assert s["controller"] == "pure_pursuit:PurePursuit"


@pytest.mark.slow
def test_a_user_controller_writes_every_output(example_module, tmp_path):
    from marv_mujoco.outputs import write_run

    sc = forward_line("kinematic", 10.0)
    res = simulate(sc)
    write_run(res, sc, tmp_path, plots=True)
    for name in ("trajectory.npz", "summary.json", "scenario.toml", "fig3a_xy.png",
                 "fig3b_formation_errors.png", "fig3c_gains.png", "fig3d_gamma.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    # The saved scenario loads again, controller kind included.
    assert scn.load(str(tmp_path / "scenario.toml")).controller_spec.kind == \
        "pure_pursuit:PurePursuit"


@pytest.mark.slow
def test_a_user_controller_runs_in_a_sweep(example_module, tmp_path):
    base = tmp_path / "base.toml"
    base.write_text(scn.dumps(forward_line("kinematic", 20.0)))
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('[sweep]\nname = "pp"\nbase = "base.toml"\n\n'
                     '[grid]\n"initial.lateral_offset" = [0.1, 0.3]\n')
    r = subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "sweep", str(sweep),
                        "--out", str(tmp_path / "out"), "--workers", "2"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    rows = (tmp_path / "out" / "results.csv").read_text().splitlines()
    assert len(rows) == 3 and all(",completed," in row for row in rows[1:])


@pytest.mark.slow
def test_a_user_controller_renders_a_video(example_module):
    from marv_mujoco.video.options import VideoOptions
    from marv_mujoco.video.writer import iter_frames

    sc = forward_line("mujoco", 2.0)
    a = simulate(sc).log.arrays()
    frames = [f.copy() for f in iter_frames(sc, a, VideoOptions(width=320, height=180))]
    assert len(frames) == 61 and frames[-1].std() > 10.0
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 0.1


class _NoStep:
    name = "x"
    signals = frozenset()

    def reset(self, config):
        return None


class _ListSignals(_NoStep):
    signals = ["path_s"]

    def step(self, state, memory, config):
        return None


class _BadSignal(_NoStep):
    signals = frozenset({"path_s", "torque"})

    def step(self, state, memory, config):
        return None


@pytest.mark.parametrize("kind, needle", [
    ("no_such_module_xyz:Ctrl", "cannot import module 'no_such_module_xyz'"),
    ("tests.test_controller_interface:_ListSignals", "must be a frozenset"),
    ("math:NoSuchClass", "has no attribute 'NoSuchClass'"),
    ("tests.test_controller_interface:_NoStep", "missing step"),
    ("tests.test_controller_interface:_BadSignal", "unknown signals torque"),
    ("pid", "expected one of lq, paper"),
])
def test_bad_kinds_are_refused_in_one_line(kind, needle):
    with pytest.raises(ControllerLoadError, match=re.escape(needle)):
        controller_kinds.load(kind)
    with pytest.raises(scn.ScenarioError) as e:
        scn.with_settings(scn.load("paper-circle"), {"controller.kind": kind}, "--controller")
    assert "controller.kind" in str(e.value) and "\n" not in str(e.value)


def test_cli_bad_controller_exits_2_without_traceback(tmp_path):
    r = subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "run", "paper-circle",
                        "--controller", "nowhere:Ctrl", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert "controller.kind" in r.stderr and not (tmp_path / "o").exists()


def test_lq_log_has_only_the_lq_signals():
    sc = short("paper-circle", "kinematic", 5.0, **{"controller.kind": "lq"})
    a = simulate(sc).log.arrays()
    for absent in ("U", "avoidance_active", "avoidance_weight", "gains", "gain_adjust_active"):
        assert absent not in a
    for present in ("q_tilde", "desired_point", "tractor_kinematic_ref", "uav_velocity_ref"):
        assert present in a
    assert math.isfinite(a["path_error"][-1])


@pytest.mark.parametrize("settings", [{"controller.kind": "lq"}, None])
def test_the_environments_refuse_other_controllers_and_manoeuvres(settings):
    from marv_mujoco.envs.formation_env import MarvFormationEnv

    sc = scn.with_settings(scn.load("paper-circle"), settings, "t") if settings \
        else scn.load("parking")
    with pytest.raises(scn.ScenarioError, match="the environments drive the paper's stack"):
        MarvFormationEnv(sc)


def test_a_module_that_fails_on_import_is_reported_in_one_line(tmp_path, monkeypatch):
    (tmp_path / "broken_ctrl.py").write_text("raise RuntimeError('no licence server')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ControllerLoadError, match="RuntimeError: no licence server"):
        controller_kinds.load("broken_ctrl:Ctrl")
