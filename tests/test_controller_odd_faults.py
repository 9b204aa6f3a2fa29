"""Faults a user controller can throw that are not plain Exceptions: each is the run's
status error with its files (exit 3), or a one-line refusal at load (exit 2)."""

import json
from dataclasses import dataclass

import numpy as np
import pytest

from marv_mujoco.cli import main
from marv_mujoco.controllers.state import Commands


@dataclass(frozen=True)
class Out:
    commands: object
    memory: object


class Base:
    name = "odd"
    signals = frozenset()

    def reset(self, config):
        return None

    def step(self, state, memory, config):
        if state.t > 1.0 + 1e-9:
            return self.fault()
        return Out(Commands(np.array([0.05, 0.0]), np.zeros(4)), None)


class CustomError(BaseException):
    pass


class RaisesBaseException(Base):
    def fault(self):
        raise CustomError("not an Exception")


class RaisesGeneratorExit(Base):
    def fault(self):
        raise GeneratorExit


class UnprintableError(Exception):
    def __str__(self):
        raise ValueError("no str")


class RaisesUnprintable(Base):
    def fault(self):
        raise UnprintableError


class _Array:
    def __array__(self, dtype=None, copy=None):
        raise RuntimeError("array boom")


class ArrayRaises(Base):
    def fault(self):
        return Out(Commands(_Array(), np.zeros(4)), None)


class _PropOut:
    memory = None

    @property
    def commands(self):
        raise RuntimeError("commands boom")


class PropertyRaises(Base):
    def fault(self):
        return _PropOut()


RUN_FAULTS = {"RaisesBaseException": "raised CustomError: not an Exception",
              "RaisesGeneratorExit": "raised GeneratorExit",
              "RaisesUnprintable": "raised UnprintableError: <unprintable",
              "ArrayRaises": "(reading its output) raised RuntimeError: array boom",
              "PropertyRaises": "(reading its output) raised RuntimeError: commands boom"}


def run(kind, tmp_path):
    out = tmp_path / "o"
    rc = main(["run", "paper-circle", "--backend", "kinematic", "--duration", "3",
               "--controller", f"tests.test_controller_odd_faults:{kind}", "--quiet",
               "--no-plots", "--out", str(out)])
    return rc, out


@pytest.mark.parametrize("kind", sorted(RUN_FAULTS))
def test_any_fault_of_a_controller_is_status_error_with_its_files(kind, tmp_path, capsys):
    rc, out = run(kind, tmp_path)
    assert rc == 3
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "error" and "step at t = 1.1 s" in s["reason"]
    assert RUN_FAULTS[kind] in s["reason"] and "\n" not in s["reason"]
    assert (out / "trajectory.npz").exists()
    assert "Traceback" not in capsys.readouterr().err


class SignalsProperty(Base):
    @property
    def signals(self):
        raise RuntimeError("signals boom")


class NumberName(Base):
    name = 5


@pytest.mark.parametrize("kind, says", [("SignalsProperty", "RuntimeError: signals boom"),
                                        ("NumberName", "name = 5 must be a non-empty string")])
def test_a_controller_whose_members_break_is_refused_at_load(kind, says, tmp_path, capsys):
    rc, out = run(kind, tmp_path)
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists()
    assert says in err and "controller.kind" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


class FailsAtOnce(Base):
    def step(self, state, memory, config):
        raise RuntimeError("no first step")


def test_a_run_with_no_instant_logged_skips_its_video_and_keeps_its_status(tmp_path, capsys):
    out = tmp_path / "o"
    rc = main(["run", "paper-circle", "--backend", "kinematic", "--duration", "2",
               "--controller", "tests.test_controller_odd_faults:FailsAtOnce", "--quiet",
               "--no-plots", "--video", "--resolution", "64x48", "--fps", "2",
               "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 3 and "Traceback" not in err and "the run logged no instant" in err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "error" and "step at t = 0.0 s" in s["reason"]
    assert not (out / "video.mp4").exists()
