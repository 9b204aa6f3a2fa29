"""No source file over 600 lines, no function or method over 80 (the developers' guide)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE_DIRS = ("marv_mujoco", "controllers", "models", "scripts")
MAX_FILE_LINES = 600
MAX_FUNCTION_LINES = 80  # from the ``def`` line to the last line, decorators excluded

# Known offenders, as "path:qualified.name" (functions) or "path" (files).
# Each entry must still be over its limit, so the list cannot go stale.
ALLOWED: frozenset[str] = frozenset()  # known offenders, each to be split


def _sources() -> list[Path]:
    return sorted(p for d in SOURCE_DIRS for p in (ROOT / d).rglob("*.py"))


def _functions(tree: ast.AST, prefix: str = ""):
    """(qualified name, lines) of every function and method, nested ones included."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            name = prefix + node.name
            yield name, node.end_lineno - node.lineno + 1
            yield from _functions(node, name + ".")
        elif isinstance(node, ast.ClassDef):
            yield from _functions(node, prefix + node.name + ".")
        else:
            yield from _functions(node, prefix)


def oversized(paths: list[Path], root: Path = ROOT) -> dict[str, int]:
    """Every file over MAX_FILE_LINES and function over MAX_FUNCTION_LINES, with its length.

    Args:
        paths: the Python files to measure.
        root: folder the reported paths are relative to.

    Returns:
        Line counts by "path" (files) or "path:qualified.name" (functions).
    """
    found = {}
    for path in paths:
        rel = path.relative_to(root).as_posix()
        text = path.read_text(encoding="utf-8")
        n = len(text.splitlines())
        if n > MAX_FILE_LINES:
            found[rel] = n
        for name, lines in _functions(ast.parse(text, filename=rel)):
            if lines > MAX_FUNCTION_LINES:
                found[f"{rel}:{name}"] = lines
    return found


def test_sources_are_found():
    rels = {p.relative_to(ROOT).as_posix() for p in _sources()}
    assert {"marv_mujoco/runner.py", "controllers/stack.py", "models/robots.py",
            "scripts/checksums.py"} <= rels


def test_no_file_or_function_over_the_limit():
    found = oversized(_sources())
    new = {k: v for k, v in sorted(found.items()) if k not in ALLOWED}
    assert not new, (f"over {MAX_FILE_LINES} lines per file or {MAX_FUNCTION_LINES} per "
                     "function (split them): "
                     + ", ".join(f"{k} ({v} lines)" for k, v in new.items()))


def test_allow_list_is_not_stale():
    stale = sorted(ALLOWED - set(oversized(_sources())))
    assert not stale, ("no longer over the limit (or gone): remove from ALLOWED in "
                       "tests/test_sizes.py: " + ", ".join(stale))


def _lines(indent: int, n: int) -> list[str]:
    return [" " * indent + f"x{i} = {i}" for i in range(n)]


def test_measures_decorated_nested_and_long(tmp_path):
    src = ["import functools", "", "", "class A:",
           "    @functools.cache",
           "    @staticmethod",
           "    def long():",  # def + 79 + return: 81 lines, the decorators not counted
           *_lines(8, MAX_FUNCTION_LINES - 1),
           "        return 0",
           "",
           "    def outer():",  # 83 lines, holding a nested function of 81
           "        def inner():",
           *_lines(12, MAX_FUNCTION_LINES - 1),
           "            return 1",
           "        return inner",
           "",
           "def edge():",  # exactly 80 lines: allowed
           *_lines(4, MAX_FUNCTION_LINES - 2),
           "    return 2"]
    assert len(src) < MAX_FILE_LINES
    path = tmp_path / "mod.py"
    path.write_text("\n".join(src + [""] * (MAX_FILE_LINES - len(src))) + "\n")
    assert len(path.read_text().splitlines()) == MAX_FILE_LINES
    assert oversized([path], tmp_path) == {"mod.py:A.long": MAX_FUNCTION_LINES + 1,
                                           "mod.py:A.outer": MAX_FUNCTION_LINES + 3,
                                           "mod.py:A.outer.inner": MAX_FUNCTION_LINES + 1}
    path.write_text(path.read_text() + "\n")
    assert oversized([path], tmp_path)["mod.py"] == MAX_FILE_LINES + 1
