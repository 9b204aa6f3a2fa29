"""The paper's controller behind the controller interface (``controllers.interface``).

Reversing (V_e < 0) it is the paper's stack, ``stack.step``, unchanged.
Forward (V_e > 0) the paper has no law; the forward law of
``controllers.forward`` drives. On a manoeuvre (``controllers.maneuver``) the
stack drives the backward legs and the forward law the forward ones.
"""

from __future__ import annotations

from . import forward, interface, maneuver, stack
from .common import ControllerConfig, ControllerMemory, ControllerOutput
from .state import SystemState

PAPER_SIGNALS = interface.output_signals(ControllerOutput)


class PaperController:
    """Formation control, path following, NSB avoidance, compensation, gain adjustment."""

    name = "paper"
    signals = PAPER_SIGNALS

    def reset(self, config: ControllerConfig):
        """The first period's memory (a ``ManeuverMemory`` on a manoeuvre)."""
        return maneuver.first_memory(config, ControllerMemory(path_s=config.start_s))

    def step(self, state: SystemState, memory, config: ControllerConfig) -> ControllerOutput:
        """One period (see the module docstring for which law drives)."""
        return maneuver.step(state, memory, config, stack.step, forward.step)
