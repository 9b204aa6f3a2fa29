"""A non-editable install finds its package data and claims no generic top-level names."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import slow_fixture

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
@slow_fixture
def installed(tmp_path_factory) -> Path:
    """A non-editable install of a clean copy of the tree (build leftovers would hide gaps)."""
    tmp = tmp_path_factory.mktemp("pkg")
    src, target = tmp / "src", tmp / "site"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        "build", "*.egg-info", ".venv", "venv", "runs", ".git", "__pycache__", ".pytest_cache"))
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation",
                        "--quiet", "--target", str(target), str(src)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    return target


def test_non_editable_install_finds_scenarios_and_models(installed, tmp_path):
    target = installed
    top = sorted(p.name for p in target.iterdir() if not p.name.endswith((".dist-info", ".egg-info")))
    assert "controllers" not in top and "models" not in top, top
    code = ("import marv_mujoco, marv_mujoco.controllers as c, marv_mujoco.scenario as s;"
            f"assert marv_mujoco.__file__.startswith({str(target)!r}), marv_mujoco.__file__;"
            f"assert c.__file__.startswith({str(target)!r});"
            "import importlib.resources as ir;"
            "assert (ir.files('marv_mujoco.models') / 'README.md').is_file();"
            "print(s.load('paper-circle').run.name)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
                       env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "paper-circle"


def test_non_editable_install_carries_every_module(installed):
    """Every module of the source tree is in the installed copy (none left out)."""
    target = installed
    roots = {"marv_mujoco": ROOT / "marv_mujoco", "marv_mujoco.controllers": ROOT / "controllers"}
    expected = set()
    for pkg, folder in roots.items():
        for f in folder.rglob("*.py"):
            rel = f.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            expected.add(".".join([pkg, *parts]))
    installed = set()
    for f in (target / "marv_mujoco").rglob("*.py"):
        rel = f.relative_to(target).with_suffix("")
        installed.add(".".join(p for p in rel.parts if p != "__init__"))
    assert expected <= installed, sorted(expected - installed)
