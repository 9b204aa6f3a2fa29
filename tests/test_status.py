"""One status enum and one exit-code table serve the runner, the sweeps and the CLI."""

import ast
from pathlib import Path

import pytest

from marv_mujoco.status import EXIT_MEANINGS, MEANINGS, ExitCode, RunStatus, exit_code, tally

ROOT = Path(__file__).resolve().parents[1] / "marv_mujoco"


def test_every_status_and_exit_code_has_a_meaning():
    assert set(MEANINGS) == set(RunStatus) and all(MEANINGS.values())
    assert set(EXIT_MEANINGS) == set(ExitCode) and all(EXIT_MEANINGS.values())


@pytest.mark.parametrize("status,code", [
    (RunStatus.COMPLETED, 0), (RunStatus.JACKKNIFE, 1), (RunStatus.DIVERGED, 1),
    (RunStatus.TIPPED, 1),
    (RunStatus.INVALID, 2), (RunStatus.INTERRUPTED, 130)])
def test_exit_code_of_a_status(status, code):
    assert exit_code(status) == code


def test_statuses_without_a_vehicle_outcome():
    assert {s for s in RunStatus if s.no_outcome} == {RunStatus.INVALID, RunStatus.ERROR,
                                                      RunStatus.DIVERGED}


def test_every_status_but_completed_and_interrupted_is_a_failure():
    """One definition: what exit status 1 and docs/outputs.md call failures, and invalid/error."""
    assert {s for s in RunStatus if s.succeeded} == {RunStatus.COMPLETED}
    assert {s for s in RunStatus if not s.failed} == {RunStatus.COMPLETED,
                                                      RunStatus.INTERRUPTED}
    for s in RunStatus:  # exit 1: the vehicles failed; 2: the input; 3: the run itself
        assert s.failed == (exit_code(s) in (ExitCode.RUN_FAILED, ExitCode.BAD_INPUT,
                                             ExitCode.RUN_ERROR))


def test_the_tally_counts_jackknifes_and_collisions_as_failures():
    statuses = [RunStatus.COMPLETED, RunStatus.JACKKNIFE, RunStatus.JACKKNIFE,
                RunStatus.COLLISION, RunStatus.MISSED_GOAL, RunStatus.INVALID]
    assert tally(statuses) == ("1 succeeded, 5 failed (2 jackknife, 1 collision, "
                               "1 missed_goal, 1 invalid)")
    assert tally([RunStatus.COMPLETED] * 3) == "3 succeeded, 0 failed"


def test_no_module_spells_a_status_outside_the_enum():
    """A status string literal anywhere else would be a second home for it."""
    values = {s.value for s in RunStatus} - {"error", "invalid"}  # also ordinary words
    for path in ROOT.rglob("*.py"):
        if path.name == "status.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare):
                for c in [node.left, *node.comparators]:
                    if isinstance(c, ast.Constant) and c.value in values:
                        pytest.fail(f"{path.name}:{node.lineno} compares with {c.value!r}")
