"""The controller interface: what the runner needs from any controller.

A controller is an object with

- ``name``: a short label for logs and reports;
- ``signals``: the names of the attributes its outputs carry beyond ``commands``
  and ``memory`` (a subset of :data:`SIGNALS`); the log writes exactly those
  keys, so what a controller does not compute is absent, never faked;
- ``reset(config) -> memory``: the memory of the first period;
- ``step(state, memory, config) -> output``: one control period. The output is
  a frozen record with ``commands`` (``state.Commands``), ``memory`` (for the
  next period) and the attributes named in ``signals``.

``config`` is ``common.ControllerConfig`` (parameters, path, obstacles, hull);
``state`` is ``state.SystemState``. The scenario names a controller with
``[controller] kind``, which ``marv_mujoco.controller_kinds`` resolves.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any, Protocol, runtime_checkable

# Output attributes the log knows, with their meaning (the log's keys of the same name
# are documented in docs/outputs.md): units as there.
SIGNALS = frozenset({
    "q", "q_desired", "q_tilde", "desired_point", "path_s", "path_error", "U",
    "avoidance_weight", "avoidance_active", "gain_adjust_active", "gains",
    "poi_velocity_ref", "trailer_ref", "tractor_kinematic_ref", "uav_velocity_ref",
    "chain_weight",
})


def output_signals(output_type) -> frozenset:
    """The signals a frozen output dataclass carries: its fields that the log knows.

    Args:
        output_type: the dataclass a controller's ``step`` returns.
    """
    return frozenset(f.name for f in fields(output_type)) & SIGNALS


@runtime_checkable
class Controller(Protocol):
    """Any controller the runner can drive (see the module docstring)."""

    name: str
    signals: frozenset

    def reset(self, config) -> Any:
        """Memory of the first control period."""

    def step(self, state, memory, config) -> Any:
        """One control period: commands, the next memory and the signals."""


class ControllerLoadError(ValueError):
    """A controller kind that cannot be loaded (the message says which and why, in one line)."""


def check(controller) -> None:
    """Raise ControllerLoadError unless `controller` satisfies the protocol.

    Args:
        controller: an instance.
    """
    what = type(controller).__name__
    missing = [a for a in ("name", "signals", "reset", "step") if not hasattr(controller, a)]
    if missing:
        raise ControllerLoadError(f"controller {what} does not satisfy the protocol: missing "
                                  + ", ".join(missing) + " (see docs/control-interface.md)")
    if not callable(controller.reset) or not callable(controller.step):
        raise ControllerLoadError(f"controller {what}: reset and step must be methods")
    if not isinstance(controller.name, str) or not controller.name.strip():
        raise ControllerLoadError(f"controller {what}: name = {controller.name!r} must be a "
                                  "non-empty string")
    if not isinstance(controller.signals, (set, frozenset)):
        raise ControllerLoadError(f"controller {what}: signals = {controller.signals!r} must be "
                                  "a frozenset of signal names")
    unknown = set(controller.signals) - SIGNALS
    if unknown:
        raise ControllerLoadError(f"controller {what}: unknown signals "
                                  f"{', '.join(sorted(unknown))}; allowed: "
                                  + ", ".join(sorted(SIGNALS)))
