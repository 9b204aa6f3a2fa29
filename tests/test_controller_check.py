"""interface.check: each way a controller can break the protocol, and the exact refusal."""

import pytest

from marv_mujoco.controllers import interface
from marv_mujoco.controllers.interface import ControllerLoadError, check

ALLOWED = ", ".join(sorted(interface.SIGNALS))


class Good:
    name = "good"
    signals = frozenset({"path_s", "U"})

    def reset(self, config):
        return None

    def step(self, state, memory, config):
        return None


class NoNameNoStep:
    signals = frozenset()

    def reset(self, config):
        return None


class StepNotCallable(Good):
    step = 3


class ResetNotCallable(Good):
    reset = None


class BlankName(Good):
    name = "  "


class NumberName(Good):
    name = 7


class ListSignals(Good):
    signals = ["path_s"]


class UnknownSignals(Good):
    signals = frozenset({"path_s", "torque", "force"})


@pytest.mark.parametrize("controller, message", [
    (NoNameNoStep(), "controller NoNameNoStep does not satisfy the protocol: missing name, step "
                     "(see docs/control-interface.md)"),
    (StepNotCallable(), "controller StepNotCallable: reset and step must be methods"),
    (ResetNotCallable(), "controller ResetNotCallable: reset and step must be methods"),
    (BlankName(), "controller BlankName: name = '  ' must be a non-empty string"),
    (NumberName(), "controller NumberName: name = 7 must be a non-empty string"),
    (ListSignals(), "controller ListSignals: signals = ['path_s'] must be a frozenset of "
                    "signal names"),
    (UnknownSignals(), f"controller UnknownSignals: unknown signals force, torque; allowed: "
                       f"{ALLOWED}"),
])
def test_each_broken_controller_is_refused_with_its_class_and_what_is_wrong(controller, message):
    with pytest.raises(ControllerLoadError) as e:
        check(controller)
    assert str(e.value) == message


def test_a_controller_that_keeps_the_protocol_passes_and_a_plain_set_of_signals_is_allowed():
    check(Good())
    plain = Good()
    plain.signals = {"q"}
    check(plain)
