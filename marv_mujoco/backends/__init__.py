"""Simulation backends behind one interface (``base.Backend``)."""

from marv_mujoco.scenario import BACKENDS

from .base import Backend, BackendDivergedError, Contact
from .kinematic import KinematicBackend

__all__ = ["BACKENDS", "Backend", "BackendDivergedError", "Contact", "KinematicBackend"]
