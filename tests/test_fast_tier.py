"""The fast tier: every full-scenario run is marked slow, and the docs give both commands."""

from pathlib import Path

from .conftest import uses_slow_fixture

ROOT = Path(__file__).resolve().parents[1]
EVERYDAY = 'python -m pytest -m "not slow"'


def test_every_test_that_uses_a_full_scenario_fixture_is_marked_slow(request):
    unmarked = [item.nodeid for item in request.session.items
                if uses_slow_fixture(item) and item.get_closest_marker("slow") is None]
    assert unmarked == []


def test_the_readme_runs_the_tests_exactly_as_ci_does():
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert ci.startswith("python3 -m venv .venv && ") and "pytest" in ci
    assert ci in (ROOT / "README.md").read_text()


def test_the_everyday_command_is_in_the_readme_and_the_developers_guide():
    for page in ("README.md", "docs/development.md"):
        assert EVERYDAY in (ROOT / page).read_text(), page
