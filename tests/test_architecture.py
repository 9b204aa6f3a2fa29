"""controllers/ knows nothing of MuJoCo, and holds no mutable module state."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONTROLLER_FILES = sorted((ROOT / "controllers").glob("*.py"))
FORBIDDEN = ("mujoco", "dm_control", "marv_mujoco.backends", "marv_mujoco.runner")


@pytest.mark.parametrize("path", CONTROLLER_FILES, ids=lambda p: p.name)
def test_controllers_import_no_simulator(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names = [node.module or ""]
        for n in names:
            assert not n.startswith(FORBIDDEN), f"{path.name} imports {n}"
            assert n.split(".")[0] in {"math", "numpy", "dataclasses", "__future__", "typing"}, \
                f"{path.name} imports {n}: controllers/ is pure numpy"


@pytest.mark.parametrize("path", CONTROLLER_FILES, ids=lambda p: p.name)
def test_controllers_have_no_mutable_globals(path):
    tree = ast.parse(path.read_text())
    for node in tree.body:
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            value = node.value
            assert not isinstance(value, (ast.List, ast.Dict, ast.Set, ast.ListComp,
                                          ast.DictComp, ast.SetComp)), \
                f"{path.name}:{node.lineno} module-level mutable global"


def test_importing_controllers_loads_no_simulator():
    code = ("import sys, marv_mujoco.controllers, marv_mujoco.controllers.stack;"
            "bad=[m for m in sys.modules if m.split('.')[0] in ('mujoco','dm_control')];"
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_installed_under_project_namespace():
    import marv_mujoco.controllers as c
    import marv_mujoco.models as m
    assert c.__name__ == "marv_mujoco.controllers" and m.__name__ == "marv_mujoco.models"
    r = subprocess.run([sys.executable, "-c", "import controllers"], capture_output=True,
                       cwd="/", text=True)
    assert r.returncode != 0, "a bare top-level `controllers` package must not be installed"


PERCEPTION_PURE = ("camera.py", "detect.py", "obstacle_map.py", "../scenario/perception.py")


def _imports(path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            yield ("." * node.level) + (node.module or "")


@pytest.mark.parametrize("name", PERCEPTION_PURE)
def test_the_detector_and_the_map_never_see_the_simulator(name):
    # The pixels and the measured poses are all they get: no MuJoCo, no renderer
    # (which alone can produce segmentation), no backend or runner state.
    for n in _imports(ROOT / "marv_mujoco" / "perception" / name):
        assert not n.startswith(("mujoco", "dm_control", "marv_mujoco.backends",
                                 "marv_mujoco.runner", ".render", ".pipeline")), f"{name}: {n}"
        assert "render" not in n, f"{name} imports {n}"


def test_segmentation_is_read_by_tests_only():
    users = [p for p in (ROOT / "marv_mujoco").rglob("*.py") if ".segment(" in p.read_text()]
    assert users == [], users


def _imports_stack(path) -> bool:
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module == "stack" or (node.module is None and
                                          any(a.name == "stack" for a in node.names)):
                return True
    return False


def test_only_the_paper_controller_imports_the_papers_stack():
    # The shared types and the period's start and end live in common.py, so the
    # other laws (lq, forward, maneuver, ...) never reach into the paper's law.
    users = {p.name for p in CONTROLLER_FILES if _imports_stack(p)}
    assert users <= {"__init__.py", "paper.py"}, users


def test_the_planner_knows_nothing_of_the_simulator():
    # The planner's model is the chain's own kinematics: no MuJoCo, no backend, no runner.
    for path in sorted((ROOT / "marv_mujoco" / "planning").glob("*.py")):
        for n in _imports(path):
            assert not n.startswith(("mujoco", "dm_control", "marv_mujoco.backends",
                                     "marv_mujoco.runner", "marv_mujoco.perception")), \
                f"{path.name}: {n}"
