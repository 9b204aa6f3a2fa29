"""The chain's planner: a map, a start and a goal in, a ``segments`` path out.

Pure numpy over ``controllers/`` (the chain's kinematics, its hull, the
obstacles' footprints); it knows nothing of MuJoCo, the backends or the
runner. The search is a hybrid A* over the whole chain's state whose motion
primitives are the chain's exact kinematics under ideal tracking: forward, the
tractor's axle drives an arc; backward, the PoI does (the way the paper's law
reverses). Its result is a ``controllers.maneuver.Maneuver`` that any tracking
controller follows unchanged, plus the planned chain at every 2 cm.

Entry point: :func:`plan`.
"""

from .problem import ChainStart, Goal, NoPlanError, Plan, Problem
from .search import plan  # noqa: E402

__all__ = ("ChainStart", "Goal", "NoPlanError", "Plan", "Problem", "plan")
