"""The terrain scenarios are deterministic: the same run twice gives the same log, bit for bit."""

import numpy as np
import pytest

from marv_mujoco.runner import simulate
from marv_mujoco.scenario import load
from marv_mujoco.scenario.io import with_run


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
@pytest.mark.parametrize("name", ["slope-circle", "rough-field"])
def test_a_terrain_run_repeats_bit_for_bit(name, backend):
    sc = with_run(load(name), "test", backend=backend, duration=2.0)
    a, b = (simulate(sc).log.arrays() for _ in range(2))
    assert a.keys() == b.keys() and "element_z" in a
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k
