import dataclasses
import math
import os
import tomllib

# Off-screen rendering in-process needs the GL backend fixed before mujoco is imported.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from marv_mujoco import scenario as scn  # noqa: E402
from marv_mujoco.controllers import chain  # noqa: E402
from marv_mujoco.controllers.state import Commands  # noqa: E402
from marv_mujoco.perception.detect import Detection  # noqa: E402
from marv_mujoco.runner import simulate  # noqa: E402

_SLOW = "_marv_slow_fixture"


def slow_fixture(fn):
    """Mark a fixture as a full-scenario run (put it under ``@pytest.fixture``).

    Every test that uses it, directly or through other fixtures, is marked
    ``slow`` at collection (``pytest_collection_modifyitems``): a mark on a
    fixture does not reach its tests in pytest, and a hand mark is forgotten.
    """
    setattr(fn, _SLOW, True)
    return fn


def uses_slow_fixture(item) -> bool:
    """Whether a collected test's fixture closure holds a ``slow_fixture``."""
    info = getattr(item, "_fixtureinfo", None)
    defs = info.name2fixturedefs.values() if info is not None else ()
    return any(getattr(d.func, _SLOW, False) for group in defs for d in group)


def pytest_collection_modifyitems(config, items):
    for item in items:
        if uses_slow_fixture(item) and item.get_closest_marker("slow") is None:
            item.add_marker(pytest.mark.slow)


def on_backend(sc, backend):
    return dataclasses.replace(sc, run=dataclasses.replace(sc.run, backend=backend))


@pytest.fixture(scope="session")
@slow_fixture
def paper_run():
    """The paper scenario on the kinematic backend (the paper's own simulation)."""
    sc = on_backend(scn.load("paper-circle"), "kinematic")
    return sc, simulate(sc)


@pytest.fixture(scope="session")
@slow_fixture
def paper_run_mujoco():
    """The paper scenario on the MuJoCo backend."""
    sc = on_backend(scn.load("paper-circle"), "mujoco")
    return sc, simulate(sc)


def paper_doc(run: dict, **tables) -> dict:
    """paper-circle's TOML document: `run` updates its [run] table, `tables` replace others."""
    d = tomllib.loads(scn.scenario_path("paper-circle").read_text())
    d["run"] = dict(d["run"], **run)
    d.update(tables)
    return d


def drive_and_measure_slip(be, geom) -> tuple[float, float]:
    """Drive a backend backward on a weaving turn for 4 s; its axles' largest speeds, m/s.

    Returns:
        The largest |forward| and |sideways| speed of any axle midpoint (central
        differences of the observed poses, 10 ms apart, ends trimmed).
    """
    poses = []
    for k in range(400):
        cmd = Commands(np.array([-0.15, 0.3 * math.sin(0.05 * k)]), np.zeros(4))
        be.advance(cmd, 0.01)
        st = be.observe()
        axles = chain.axle_positions(st.marv.x0, st.marv.y0, st.marv.psi, geom)
        poses.append(np.column_stack([axles, st.marv.psi]))
    p = np.array(poses)
    v = np.gradient(p[:, :, :2], 0.01, axis=0)[5:-5]
    psi = p[5:-5, :, 2]
    lateral = -v[..., 0] * np.sin(psi) + v[..., 1] * np.cos(psi)
    forward = v[..., 0] * np.cos(psi) + v[..., 1] * np.sin(psi)
    return float(np.max(np.abs(forward))), float(np.max(np.abs(lateral)))


def detection(x, y, r=0.15, sigma=0.01):
    """A detection of a disc at (x, y), m, seen by 500 pixels."""
    return Detection(x, y, r, sigma, 500)


def always(_x, _y):
    """A visibility test that sees everywhere."""
    return True


def never(_x, _y):
    """A visibility test that sees nowhere."""
    return False
