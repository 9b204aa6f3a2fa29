"""The paper's controller stack, pure numpy (no simulator import).

Installed as ``marv_mujoco.controllers``. Public entry point: :func:`step`
with :class:`ControllerConfig`, :class:`ControllerMemory` and
:class:`~marv_mujoco.controllers.state.SystemState`.
"""

from .common import ControllerConfig, ControllerMemory, ControllerOutput
from .params import ControllerParams, Obstacle
from .stack import step
from .state import Commands, MarvState, SystemState, UavState

__all__ = (
    "Commands", "ControllerConfig", "ControllerMemory", "ControllerOutput", "ControllerParams",
    "MarvState", "Obstacle", "SystemState", "UavState", "step",
)
