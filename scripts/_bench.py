"""What the benchmark scripts share: pinning the process to one core.

Imported by the ``bench_*.py`` scripts beside it (``python scripts/bench_x.py``
puts this folder on ``sys.path``).
"""

from __future__ import annotations

import os


def pin_to_one_core() -> list[int]:
    """Pin this process to the lowest-numbered core it may run on.

    One core for the timed work: the scheduler does not move it between cores,
    so repeats are comparable.

    Returns:
        The cores it was allowed before, sorted (to restore them with
        ``os.sched_setaffinity(0, cores)``); empty where the OS cannot pin.
    """
    if not hasattr(os, "sched_setaffinity"):
        return []
    cores = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cores[0]})
    return cores
