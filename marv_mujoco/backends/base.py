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


@dataclass(frozen=True)
class Pose3D:
    """The out-of-plane part of the chain's pose, what OptiTrack adds to (x, y, psi).

    Attributes:
        z: (N+1,) height of each axle midpoint, m, world, tractor first.
        roll: (N+1,) rad, rotation about the element's forward axis (left side up +).
        pitch: (N+1,) rad, rotation about its left axis (nose down +, the
            right-handed z-y-x Euler angle after the heading psi).
        wheel_contact: (N+1, 2) bool, (left, right) wheel touching the ground.
    """

    z: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    wheel_contact: np.ndarray


def flat_pose3d(n_elements: int) -> Pose3D:
    """The pose of a chain on the flat floor: z, roll and pitch 0, every wheel down."""
    zero = np.zeros(n_elements)
    return Pose3D(zero, zero.copy(), zero.copy(), np.ones((n_elements, 2), bool))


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

    def pose3d(self) -> Pose3D:
        """Heights, roll, pitch and wheel contacts of the chain at the current time."""
        ...


class BackendDivergedError(RuntimeError):
    """The plant produced a non-finite or otherwise invalid state."""
