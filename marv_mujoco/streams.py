"""Independent random streams, one per fault, all derived from ``run.seed``.

Each fault draws from its own ``numpy.random.Generator`` spawned from
``SeedSequence(seed)`` with a fixed spawn key, so switching one fault on or
off, or changing its level, never changes another fault's draws.
"""

from __future__ import annotations

import numpy as np

# Spawn keys; new faults get new numbers, existing ones never change.
MEASUREMENT_NOISE = 1
MEASUREMENT_DROP = 2
TRACTOR_COMMAND_DROP = 3
UAV_COMMAND_DROP = 4
WIND_GUST = 5
OBSTACLE_ERROR = 6
PIXEL_NOISE = 7
FRAME_DROP = 8
TERRAIN = 9


def stream(seed: int, key: int) -> np.random.Generator:
    """The generator of one fault.

    Args:
        seed: ``run.seed``.
        key: one of the module's spawn keys.

    Returns:
        A PCG64 generator independent of every other key's.
    """
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(key,))))
