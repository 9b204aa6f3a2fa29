"""The C terrain RK4 (backends/rk4_terrain.c) gives kinematic_terrain.rk4's doubles."""

import dataclasses
import math

import numpy as np
import pytest

from marv_mujoco import runner
from marv_mujoco import scenario as scn
from marv_mujoco.backends import BackendDivergedError, kinematic_terrain, rk4_kernel
from marv_mujoco.controllers.state import Commands
from marv_mujoco.scenario.io import with_run
from marv_mujoco.terrain import Kerb, Surface, TerrainSpec

ROUGH = TerrainSpec(slope=math.radians(9.0), slope_direction=2.0, noise_amplitude=0.04,
                    noise_wavelength=0.9, bumps=((0.5, -0.4, 0.6, 0.08),), center=(0.3, -0.2),
                    size=(6.0, 5.0), resolution=0.05)


@pytest.fixture
def fresh_load():
    rk4_kernel.load_terrain.cache_clear()
    yield rk4_kernel.load_terrain
    rk4_kernel.load_terrain.cache_clear()


def _kernel():
    kernel = rk4_kernel.load_terrain(kinematic_terrain.rk4)
    if kernel is None:
        pytest.skip("no C compiler here: the backend integrates in Python")
    return kernel


@pytest.mark.parametrize("spec", [ROUGH, TerrainSpec(kerbs=(Kerb((0.0, 0.0), (1.0, 1.0)),))],
                         ids=["rough", "kerb-only"])
def test_the_c_terrain_kernel_gives_the_python_kernels_doubles(spec):
    kernel, surface = _kernel(), Surface(spec)
    rng = np.random.default_rng(11)
    for _ in range(150):
        n = int(rng.integers(1, 5))
        links = tuple((float(a), float(b)) for a, b in rng.uniform(0.05, 0.8, (n, 2)))
        k = (links, *rng.uniform(0.2, 2.0, 6).tolist(), *rng.normal(0.0, 2.0, 6).tolist(),
             *rng.uniform(0.1, 3.0, 4).tolist())
        x = rng.normal(0.0, 1.0, n + 13).tolist()
        x[:2] = rng.uniform(-4.0, 4.0, 2).tolist()     # on the grid and off it
        steps, h = int(rng.integers(1, 20)), float(rng.uniform(1e-4, 0.01))
        assert kernel(list(x), n, k, steps, h, surface) == \
            kinematic_terrain.rk4(list(x), n, k, steps, h, surface)


def _sloped(duration=3.0):
    sc = with_run(scn.load("paper-circle"), "test", backend="kinematic", duration=duration)
    return dataclasses.replace(sc, terrain=dataclasses.replace(ROUGH, center=(2.0, 1.0),
                                                               size=(12.0, 12.0)))


def test_without_the_terrain_kernel_a_terrain_run_is_the_same(fresh_load, monkeypatch):
    _kernel()
    sc = _sloped()
    with_c = runner.simulate(sc).log.arrays()
    monkeypatch.setenv("MARV_RK4_KERNEL", "python")
    fresh_load.cache_clear()
    assert fresh_load(kinematic_terrain.rk4) is None
    without = runner.simulate(sc).log.arrays()
    assert "element_z" in with_c
    for key, a in with_c.items():
        assert a.tobytes() == without[key].tobytes(), key


def test_a_terrain_blow_up_in_c_is_reported_as_python_reports_it(fresh_load, monkeypatch):
    _kernel()
    messages = []
    for mode in ("c", "python"):
        monkeypatch.setenv("MARV_RK4_KERNEL", mode)
        fresh_load.cache_clear()
        be = runner.make_backend(_sloped())
        with pytest.raises(BackendDivergedError) as err:
            be.advance(Commands(np.array([1e308, math.inf]), np.zeros(4)), 0.1)
        messages.append(str(err.value))
    assert messages[0] == messages[1]
