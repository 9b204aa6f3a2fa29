import dataclasses
import os
import tomllib

# Off-screen rendering in-process needs the GL backend fixed before mujoco is imported.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

import pytest  # noqa: E402

from marv_mujoco import scenario as scn  # noqa: E402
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


def detection(x, y, r=0.15, sigma=0.01):
    """A detection of a disc at (x, y), m, seen by 500 pixels."""
    return Detection(x, y, r, sigma, 500)


def always(_x, _y):
    """A visibility test that sees everywhere."""
    return True


def never(_x, _y):
    """A visibility test that sees nowhere."""
    return False
