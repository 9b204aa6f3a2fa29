"""The floor diagram of docs/development.md holds: no import runs up a floor, and none closes a circle.

The diagram's "## Layout" block lists the package's units (a module ``x.py``
or a folder ``x/``) from the top floor down, floors separated by ``---``
lines. Every module of the package must belong to a unit; every import,
lazy and type-checking ones included, must go to the same floor or one below;
and the imports between modules, and between units, must form no circle.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "marv_mujoco"
# Folders installed under the package's namespace (pyproject's package-dir).
MAPPED = {"controllers": ROOT / "controllers", "models": ROOT / "models"}
UNIT = re.compile(r"^[a-z_]+(\.py|/)$")


def floors() -> list[list[str]]:
    """The diagram's units, top floor first."""
    text = (ROOT / "docs" / "development.md").read_text()
    block = text.split("## Layout", 1)[1].split("```", 2)[1]
    result = [[]]
    for line in block.splitlines():
        if line.startswith("---"):
            result.append([])
            continue
        if not line or line[0].isspace():
            continue
        for token in line.split():
            if not UNIT.match(token):
                break
            result[-1].append(token)
    return [f for f in result if f]


def modules() -> dict[str, Path]:
    """Every module of the package, by dotted name."""
    found = {}
    roots = {PACKAGE: ROOT / PACKAGE, **{f"{PACKAGE}.{k}": v for k, v in MAPPED.items()}}
    for prefix, folder in roots.items():
        for path in folder.rglob("*.py"):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            name = ".".join([prefix, *parts])
            if prefix == PACKAGE and rel.parts[0] in MAPPED:
                continue
            found[name] = path
    return found


def unit_of(module: str) -> str | None:
    """The diagram's unit of a dotted module name (None: the package's own __init__)."""
    parts = module.split(".")[1:]
    if not parts:
        return None
    return parts[0] + ("/" if f"{PACKAGE}.{parts[0]}" in PACKAGES else ".py")


MODULES = modules()
PACKAGES = {name for name, path in MODULES.items() if path.name == "__init__.py"}


def imports_of(module: str) -> set[str]:
    """The package's modules that `module` imports anywhere in its text."""
    path = MODULES[module]
    base = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            head = node.module or ""
            if node.level:
                head = ".".join(base[:len(base) - node.level + 1] + ([head] if head else []))
            targets = [head] + [f"{head}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in MODULES:
                t = t.rpartition(".")[0]
            if t.startswith(PACKAGE + ".") and t != module:
                out.add(t)
    return out


GRAPH = {m: imports_of(m) for m in MODULES}


def floor_of() -> dict[str, int]:
    return {unit: i for i, floor in enumerate(floors()) for unit in floor}


def test_every_module_is_on_a_floor():
    level = floor_of()
    missing = sorted({unit_of(m) for m in MODULES} - set(level) - {None})
    assert not missing, f"units missing from docs/development.md's Layout: {missing}"
    stale = sorted(u for u in level if u != "scripts/" and u not in {unit_of(m) for m in MODULES})
    assert not stale, f"the Layout names units that do not exist: {stale}"


def upward(graph: dict[str, set[str]], level: dict[str, int]) -> list[str]:
    """The imports of `graph` that run from a lower floor to a higher one."""
    return sorted(f"{m} -> {t}" for m, ts in graph.items() for t in ts
                  if unit_of(m) and unit_of(t) and unit_of(m) != unit_of(t)
                  and level[unit_of(t)] < level[unit_of(m)])


def test_no_import_runs_up_a_floor():
    found = upward(GRAPH, floor_of())
    assert not found, "imports from a lower floor to a higher one:\n" + "\n".join(found)


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for t in sorted(graph.get(n, ())):
            if state.get(t) == 1:
                return stack[stack.index(t):] + [t]
            if t not in state:
                found = visit(t)
                if found:
                    return found
        state[n] = 2
        stack.pop()
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_no_circle_between_modules():
    # A package's __init__ re-exporting its modules is not a circle of logic.
    graph = {m: {t for t in ts if not (m in PACKAGES and t.startswith(m + "."))}
             for m, ts in GRAPH.items()}
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


def test_no_circle_between_units():
    graph = {}
    for m, ts in GRAPH.items():
        if unit_of(m):
            graph.setdefault(unit_of(m), set()).update(
                unit_of(t) for t in ts if unit_of(t) and unit_of(t) != unit_of(m))
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


def test_the_checks_see_a_broken_graph():
    """The checks' teeth: the real graph with one upward import, then with a circle."""
    lazy = {**GRAPH, "marv_mujoco.controllers.chain":
            GRAPH["marv_mujoco.controllers.chain"] | {"marv_mujoco.runner"}}
    assert upward(lazy, floor_of()) == ["marv_mujoco.controllers.chain -> marv_mujoco.runner"]
    assert _cycle(lazy) is not None  # the runner imports the chain
    assert _cycle({"a": {"b"}, "b": set()}) is None
