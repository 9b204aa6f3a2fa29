"""The judge's per-instant checks on plain floats agree with numpy's."""

import numpy as np

from marv_mujoco import judge


def test_argmax_is_numpys_first_nan_else_first_largest():
    rng = np.random.default_rng(4)
    pool = [0.0, 1.0, 2.0, np.nan, np.inf, 0.5]
    for _ in range(3000):
        v = [float(x) for x in rng.choice(pool, rng.integers(1, 6))]
        assert judge._argmax(v) == int(np.argmax(v)), v
