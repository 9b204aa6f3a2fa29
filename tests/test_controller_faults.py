"""A controller that fails, or breaks the interface, ends its run with status error and all
its files; a controller cannot rewrite the plant or the log through its inputs."""

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.cli import main
from marv_mujoco.controllers import ControllerMemory, stack
from marv_mujoco.controllers.paper import PaperController
from marv_mujoco.controllers.state import Commands
from marv_mujoco.runner import simulate
from marv_mujoco.status import ExitCode, RunStatus

FAULT_T = 1.0  # s: every fault strikes at the first period after this time
ROWS_BEFORE = 11  # rows logged before it: t = 0.0 .. 1.0 s


@dataclass(frozen=True)
class Out:
    commands: object
    memory: object
    q: object = None


class Creep:
    """Drives straight ahead slowly; the faults below break it after FAULT_T."""

    name = "creep"
    signals = frozenset()

    def reset(self, config):
        return None

    def good(self, memory):
        return Out(Commands(np.array([0.05, 0.0]), np.zeros(4)), memory, np.zeros(6))

    def fault(self, state, memory):
        raise NotImplementedError

    def step(self, state, memory, config):
        return self.fault(state, memory) if state.t > FAULT_T + 1e-9 else self.good(memory)


class Raises(Creep):
    def fault(self, state, memory):
        raise RuntimeError("lost the path\nat line 2")  # two lines: reported as one


class ExitsZero(Creep):
    def fault(self, state, memory):
        raise SystemExit(0)


class ExitsThree(Creep):
    def fault(self, state, memory):
        raise SystemExit(3)


class WrongShape(Creep):
    def fault(self, state, memory):
        return Out(Commands(np.zeros(3), np.zeros(4)), memory)


class NoneOutput(Creep):
    def fault(self, state, memory):
        return None


class TupleCommands(Creep):
    def fault(self, state, memory):
        return Out((0.05, 0.0), memory)


class StringCommands(Creep):
    def fault(self, state, memory):
        return Out("forward", memory)


class StringEntries(Creep):
    def fault(self, state, memory):
        return Out(Commands(np.array(["a", "b"]), np.zeros(4)), memory)


class DeclaredNotReturned(Creep):
    signals = frozenset({"q"})

    def fault(self, state, memory):
        return Commands(np.zeros(2), np.zeros(4))  # commands without the output record


class SignalWrongShape(Creep):
    signals = frozenset({"q"})

    def fault(self, state, memory):
        return Out(Commands(np.zeros(2), np.zeros(4)), memory, np.zeros(5))


class SignalNone(Creep):
    signals = frozenset({"q"})

    def fault(self, state, memory):
        return Out(Commands(np.zeros(2), np.zeros(4)), memory, None)


class WritesItsState(Creep):
    def fault(self, state, memory):
        state.uav.pos[:] = -50.0
        return self.good(memory)


class WritesItsHeading(Creep):
    def fault(self, state, memory):
        state.marv.psi[-1] += 1.0
        return self.good(memory)


class Stop(BaseException):
    """Neither an Exception nor an interrupt."""


class RaisesBase(Creep):
    def fault(self, state, memory):
        raise Stop("custom base exception")


class RaisingProperty(Creep):
    def fault(self, state, memory):
        class Lazy:
            memory = None

            @property
            def commands(self):
                raise ZeroDivisionError("not computed")

        return Lazy()


class ResetRaises(Creep):
    def reset(self, config):
        raise ValueError("no gains for this path")


# kind: (what the reason names, rows logged)
FAULTS = {
    "Raises": ("step at t = 1.1 s raised RuntimeError: lost the path at line 2", ROWS_BEFORE),
    "ExitsZero": ("step at t = 1.1 s raised SystemExit: 0", ROWS_BEFORE),
    "ExitsThree": ("step at t = 1.1 s raised SystemExit: 3", ROWS_BEFORE),
    "WrongShape": ("returned commands.tractor has shape (3,), expected (2,)", ROWS_BEFORE),
    "NoneOutput": ("returned None: no commands", ROWS_BEFORE),
    "TupleCommands": ("returned commands = (0.05, 0.0) without .tractor", ROWS_BEFORE),
    "StringCommands": ("returned commands = 'forward' without .tractor", ROWS_BEFORE),
    "StringEntries": ("returned commands.tractor = array(['a', 'b']", ROWS_BEFORE),
    "DeclaredNotReturned": ("returned Commands(", ROWS_BEFORE),
    "SignalWrongShape": ("returned signal q has shape (5,), expected (6,)", ROWS_BEFORE),
    "SignalNone": ("returned signal q = None is not numeric", ROWS_BEFORE),
    "WritesItsState": ("raised ValueError: assignment destination is read-only", ROWS_BEFORE),
    "WritesItsHeading": ("raised ValueError: assignment destination is read-only", ROWS_BEFORE),
    "RaisesBase": ("step at t = 1.1 s raised Stop: custom base exception", ROWS_BEFORE),
    "RaisingProperty": ("step at t = 1.1 s (reading its output) raised ZeroDivisionError: not computed",
                        ROWS_BEFORE),
    "ResetRaises": ("reset raised ValueError: no gains for this path", 0),
}
PLOTTED = {"Raises", "ExitsZero", "ResetRaises"}  # the figures as a normal run draws them


def line_scenario(kind: str, duration: float = 3.0) -> scn.Scenario:
    doc = {"run": {"backend": "kinematic", "duration": duration, "name": "faulty"},
           "control": {"path_speed": 0.15}, "path": {"kind": "line"},
           "controller": {"kind": f"tests.test_controller_faults:{kind}"}}
    return scn.parse(doc, "test")


@pytest.mark.parametrize("kind", sorted(FAULTS))
def test_a_failing_controller_ends_the_run_with_status_error(kind, tmp_path, capsys):
    needle, rows = FAULTS[kind]
    path = tmp_path / "faulty.toml"
    path.write_text(scn.dumps(line_scenario(kind)))
    out = tmp_path / "o"
    plots = kind in PLOTTED
    rc = main(["run", str(path), "--quiet", "--out", str(out), *([] if plots else ["--no-plots"])])
    captured = capsys.readouterr()
    assert rc == ExitCode.RUN_ERROR == 3
    assert "Traceback" not in captured.err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == RunStatus.ERROR.value == "error"
    reason = s["reason"]
    assert "\n" not in reason and reason.startswith(f"controller 'creep' ({kind})")
    assert needle in reason, reason
    assert captured.out.strip().splitlines()[-1] == f"error: {reason}; outputs in {out}"
    with np.load(out / "trajectory.npz") as z:
        assert len(z["t"]) == rows
        if rows:  # what was computed is the unmodified plant's
            assert np.all(z["uav_pos"][:, 2] > 0.0)
    assert scn.load(str(out / "scenario.toml")).controller_spec.kind.endswith(kind)
    figures = s["figures"]
    assert len(figures) == (4 if rows and plots else 0)
    assert all((out / f).exists() for f in figures)


def test_ctrl_c_inside_a_controller_is_an_interrupt(tmp_path, monkeypatch):
    def interrupted(self, state, memory):
        raise KeyboardInterrupt

    monkeypatch.setattr(Raises, "fault", interrupted)
    path = tmp_path / "faulty.toml"
    path.write_text(scn.dumps(line_scenario("Raises")))
    rc = main(["run", str(path), "--quiet", "--no-plots", "--out", str(tmp_path / "o")])
    assert rc == ExitCode.INTERRUPTED == 130
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["reason"] == "interrupted at t = 1.0 s"
    with np.load(tmp_path / "o" / "trajectory.npz") as z:
        assert len(z["t"]) == ROWS_BEFORE


class Vandal(PaperController):
    """The paper's controller, then a write into every array of its input it can reach."""

    name = "vandal"

    def step(self, state, memory, config):
        out = super().step(state, memory, config)
        for a in (state.uav.pos, state.uav.vel, state.marv.psi, state.marv.psi_rate):
            try:
                a[:] = -50.0
            except ValueError:
                pass  # read-only: what the runner must give
        for a in (config.path.__dict__.values()):
            if isinstance(a, np.ndarray):
                try:
                    a[:] = 0.0
                except ValueError:
                    pass
        return out


@pytest.mark.parametrize("name", ["paper-circle", "parking", "figure-eight"])
def test_a_controller_cannot_rewrite_the_truth(name):
    sc = scn.with_settings(scn.load(name), {"run.backend": "kinematic", "run.duration": 8.0},
                           "test")
    clean = simulate(sc)
    vandal = simulate(sc, controller=Vandal())
    assert vandal.status is clean.status and vandal.reason == clean.reason
    a, b = clean.log.arrays(), vandal.log.arrays()
    for key in ("t", "uav_pos", "uav_velocity", "tractor_pose", "trailer_poses", "gamma",
                "psi_rate", "path_s", "path_error", "tractor_command", "uav_command"):
        assert np.array_equal(a[key], b[key], equal_nan=True), key  # bit for bit


def test_the_paper_controller_gets_a_read_only_state():
    seen = []

    class Spy(PaperController):
        def step(self, state, memory, config):
            seen.append([a.flags.writeable for a in (state.uav.pos, state.uav.vel,
                                                      state.marv.psi, state.marv.psi_rate)])
            return super().step(state, memory, config)

    sc = scn.with_settings(scn.load("paper-circle"), {"run.backend": "kinematic",
                                                      "run.duration": 1.0}, "test")
    assert simulate(sc, controller=Spy()).status is RunStatus.COMPLETED
    assert len(seen) == 11 and not any(any(f) for f in seen)


def test_non_finite_commands_stay_a_divergence():
    class Nan(Creep):
        def fault(self, state, memory):
            return Out(Commands(np.array([math.nan, 0.0]), np.zeros(4)), memory)

    sc = line_scenario("Creep")
    res = simulate(sc, controller=Nan())
    assert res.status is RunStatus.DIVERGED and "non-finite command at t = 1.1 s" in res.reason


def test_a_stack_step_with_a_read_only_state_is_unchanged():
    """The paper's law never writes its input: bit-identical on frozen arrays."""
    from marv_mujoco.guard import read_only
    from marv_mujoco.runner import Plant

    sc = scn.with_settings(scn.load("paper-circle"), {"run.backend": "kinematic"}, "test")
    plant = Plant(sc)
    state = plant.backend.observe()
    mem = ControllerMemory(path_s=sc.initial.path_s)
    a = stack.step(state, mem, plant.config)
    b = stack.step(read_only(plant.backend.observe()), mem, plant.config)
    assert np.array_equal(a.commands.tractor, b.commands.tractor)
    assert np.array_equal(a.commands.uav, b.commands.uav)
