"""The interface every simulation backend implements.

A backend owns the plant: it integrates the vehicles between control instants
under a zero-order-hold command and reports the measured state. The runner
(``marv_mujoco.runner``) and the controllers never see how it does so.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from marv_mujoco.controllers.state import Commands, SystemState


@dataclass(frozen=True)
class Contact:
    """A vehicle touching an obstacle.

    Attributes:
        obstacle: index of the obstacle in the scenario.
        body: what touched it (a collision geom's name, or "tractor", "trailer 2", "uav").
        vehicle: "marv" or "uav".
    """

    obstacle: int
    body: str
    vehicle: str = "marv"


class Backend(Protocol):
    """A simulated plant: the MARV chain and the UAV."""

    name: str

    def observe(self) -> SystemState:
        """Measured state at the current time."""
        ...

    def advance(self, commands: Commands, duration: float) -> None:
        """Hold `commands` for `duration` seconds of simulated time."""
        ...

    def extra_log(self) -> dict[str, np.ndarray]:
        """Backend-specific per-instant signals to log beside the common schema."""
        ...

    def obstacle_contacts(self) -> tuple[Contact, ...]:
        """The vehicles' contacts with obstacles at the current time."""
        ...


class BackendDivergedError(RuntimeError):
    """The plant produced a non-finite or otherwise invalid state."""
