"""Facts and steps with one home: a scenario's run is switched only by scenario.with_run."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE_DIRS = ("marv_mujoco", "controllers", "models", "scripts")
# The home of run switching, and the one place that may not use it.
RUN_REPLACERS = frozenset({
    "marv_mujoco/scenario/io.py",  # with_run and with_seed themselves
    "scripts/bench_against.py",  # its worker imports another checkout, maybe without with_run
})


def run_replacements(tree: ast.AST) -> list[int]:
    """Lines that call ``dataclasses.replace`` on a run, or with ``run=``."""
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
        if name != "replace":
            continue
        first = node.args[0] if node.args else None
        on_run = isinstance(first, ast.Attribute) and first.attr == "run"
        if on_run or any(k.arg == "run" for k in node.keywords):
            found.append(node.lineno)
    return sorted(set(found))


def test_runs_are_switched_by_with_run():
    bad = []
    for d in SOURCE_DIRS:
        for path in sorted((ROOT / d).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel not in RUN_REPLACERS:
                tree = ast.parse(path.read_text(encoding="utf-8"))
                bad += [f"{rel}:{n}" for n in run_replacements(tree)]
    assert not bad, ("dataclasses.replace skips the rules that depend on a run's fields; "
                     "use scenario.with_run: " + ", ".join(bad))


def test_finder_sees_both_spellings():
    src = ("sc = dataclasses.replace(sc, run=dataclasses.replace(sc.run, seed=1))\n"
           "r = replace(sc.run, backend='kinematic')\n"
           "c = dataclasses.replace(sc.controller, path_speed=1.0)\n"
           "s = text.replace('a', 'b')\n")
    assert run_replacements(ast.parse(src)) == [1, 2]


def test_obstacle_colour_has_one_home():
    import colorsys
    import math

    from marv_mujoco import composer
    from marv_mujoco import scenario as scn

    sc = scn.load("paper-circle")
    root, _names = composer.compose(sc)
    geom = root.find("geom", "obstacle0")
    assert tuple(geom.rgba[:3]) == scn.OBSTACLE_RGB
    assert scn.Decoy(center=(0.0, 0.0)).rgb == scn.OBSTACLE_RGB
    # The detector looks for that colour: its hue is the spec's, to the 0.01 rad.
    hue = 2 * math.pi * colorsys.rgb_to_hsv(*scn.OBSTACLE_RGB)[0]
    assert abs(hue - scn.PerceptionSpec().hue) < 0.01


def test_cli_choices_are_the_libraries():
    from marv_mujoco import cli
    from marv_mujoco import scenario as scn
    from marv_mujoco.sweep.engines import ENGINES

    sub = next(a for a in cli._build_parser()._actions if a.dest == "command").choices
    choices = {(name, a.dest): a.choices for name, p in sub.items() for a in p._actions}
    assert choices["sweep", "engine"] is ENGINES
    assert choices["study", "engine"] is ENGINES
    assert choices["run", "backend"] is scn.BACKENDS
