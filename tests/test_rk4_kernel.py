"""The kinematic backend's C RK4 gives the Python kernel's doubles, and falls back to it."""

import dataclasses
import math

import numpy as np
import pytest

from marv_mujoco import runner
from marv_mujoco import scenario as scn
from marv_mujoco.backends import BackendDivergedError, kinematic, rk4_kernel
from marv_mujoco.controllers.state import Commands


@pytest.fixture
def fresh_load():
    rk4_kernel.load.cache_clear()
    yield rk4_kernel.load
    rk4_kernel.load.cache_clear()


def _kernel():
    kernel = rk4_kernel.load(kinematic._rk4)
    if kernel is None:
        pytest.skip("no C compiler here: the backend integrates in Python")
    return kernel


def test_the_c_kernel_gives_the_python_kernels_doubles_on_random_states():
    kernel = _kernel()
    rng = np.random.default_rng(7)
    for _ in range(300):
        n = int(rng.integers(1, 6))
        links = tuple((float(a), float(b)) for a, b in rng.uniform(0.05, 0.8, (n, 2)))
        k = (links, *rng.uniform(0.2, 2.0, 6).tolist(), *rng.normal(0.0, 2.0, 6).tolist(),
             *rng.uniform(0.1, 3.0, 4).tolist())
        x = rng.normal(0.0, 3.0, n + 13).tolist()
        steps, h = int(rng.integers(1, 20)), float(rng.uniform(1e-4, 0.01))
        assert kernel(list(x), n, k, steps, h) == kinematic._rk4(list(x), n, k, steps, h)


def test_without_the_kernel_a_run_is_the_same(fresh_load, monkeypatch):
    _kernel()
    sc = scn.load("paper-circle")
    sc = dataclasses.replace(sc, run=dataclasses.replace(sc.run, backend="kinematic",
                                                         duration=3.0))
    with_c = runner.simulate(sc).log.arrays()
    monkeypatch.setenv("MARV_RK4_KERNEL", "python")
    fresh_load.cache_clear()
    assert fresh_load(kinematic._rk4) is None
    without = runner.simulate(sc).log.arrays()
    for key, a in with_c.items():
        assert a.tobytes() == without[key].tobytes(), key


def test_a_probe_that_differs_keeps_python(fresh_load, monkeypatch):
    _kernel()
    fresh_load.cache_clear()
    monkeypatch.setattr(rk4_kernel, "_probe", lambda c, py: False)
    assert fresh_load(kinematic._rk4) is None


def _diverge(mode, monkeypatch, fresh_load):
    monkeypatch.setenv("MARV_RK4_KERNEL", mode)
    fresh_load.cache_clear()
    sc = scn.load("paper-circle")
    be = runner.make_backend(dataclasses.replace(sc, run=dataclasses.replace(
        sc.run, backend="kinematic")))
    with pytest.raises(BackendDivergedError) as err:
        be.advance(Commands(np.array([1e308, math.inf]), np.zeros(4)), 0.1)
    return str(err.value)


def test_a_blow_up_in_c_is_reported_as_python_reports_it(fresh_load, monkeypatch):
    _kernel()
    assert _diverge("c", monkeypatch, fresh_load) == _diverge("python", monkeypatch,
                                                              fresh_load)
