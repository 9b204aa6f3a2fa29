"""The built-in scenario files state only what they exist to show.

A key whose removal leaves the resolved scenario unchanged restates a default:
a later change of that default would then silently not reach the file. Such a
key is allowed only where it is one of the paper's values, marked ``(paper)`` on
its line or on its table's header. ``path.kind`` is always allowed: it names
the path the scenario drives, and a ``[path]`` table is required.
"""

from __future__ import annotations

import copy
import re
import tomllib
from importlib import resources
from pathlib import Path

import pytest

from marv_mujoco import scenario as scn

PACKAGE = Path(str(resources.files("marv_mujoco")))
FILES = sorted((PACKAGE / "scenarios").glob("*.toml")) + sorted(
    (PACKAGE / "studies" / "bases").glob("*.toml"))


def _marked_paper(text: str, table: str, key: str) -> bool:
    """Whether the line of `table.key`, or the table's header, says (paper)."""
    current = None
    for line in text.splitlines():
        header = re.match(r"^\[([\w.]+)\]", line)
        if header:
            current = header.group(1)
            if current == table and "(paper)" in line:
                return True
        elif current == table and re.match(rf"^{re.escape(key)}\s*=", line):
            return "(paper)" in line
    return False


def restated_defaults(path: Path) -> list[str]:
    """Keys of a scenario file that restate a default and are not marked (paper)."""
    text = path.read_text()
    doc = tomllib.loads(text)
    resolved = scn.to_dict(scn.parse(copy.deepcopy(doc), str(path)))
    found = []
    for table, body in doc.items():
        if not isinstance(body, dict):
            continue
        for key in body:
            if (table, key) == ("path", "kind"):
                continue
            trimmed = copy.deepcopy(doc)
            del trimmed[table][key]
            try:
                same = scn.to_dict(scn.parse(trimmed, str(path))) == resolved
            except scn.ScenarioError:
                same = False  # required here
            if same and not _marked_paper(text, table, key):
                found.append(f"{table}.{key}")
    return found


def test_every_builtin_is_checked():
    assert {p.stem for p in FILES} >= set(scn.BUILTIN)


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_builtin_file_restates_no_default(path):
    assert restated_defaults(path) == [], (
        f"{path.name}: these keys equal their defaults; drop them, or mark a paper value (paper)")


def test_the_check_sees_a_restated_default(tmp_path):
    """The guard's teeth: a copy of parking.toml with the default sample time added."""
    text = (PACKAGE / "scenarios" / "parking.toml").read_text()
    bad = tmp_path / "parking.toml"
    bad.write_text(text.replace("[control]\n", "[control]\nsample_time = 0.1\n", 1))
    assert restated_defaults(bad) == ["control.sample_time"]
    marked = tmp_path / "marked.toml"
    marked.write_text(text.replace("[control]\n", "[control]\nsample_time = 0.1  # (paper)\n", 1))
    assert restated_defaults(marked) == []


def test_builtin_list_is_the_scenarios_folder():
    assert set(scn.BUILTIN) == {p.stem for p in (PACKAGE / "scenarios").glob("*.toml")}
    assert scn.BUILTIN[0] == "paper-circle"
