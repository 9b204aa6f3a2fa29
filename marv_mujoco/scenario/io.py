"""Scenario files: reading, loading by name, setting keys, writing back."""

from __future__ import annotations

import copy
import dataclasses
import os
import re
import stat
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w

from marv_mujoco.terrain import TerrainSpec

from .coerce import (
    _coerce,
    _field_types,
)
from .parse import parse
from .rules import (
    _CHOICES,
    _CONTROL_KEYS,
    _PLANNED_TABLE,
    _SETUP_TABLES,
    _TABLES,
)
from .tables import (
    BUILTIN,
    Scenario,
    ScenarioError,
)


def scenario_path(name_or_path: str) -> Path:
    """Resolve a built-in scenario name or a file path."""
    if name_or_path in BUILTIN:
        return Path(str(resources.files("marv_mujoco") / "scenarios" / f"{name_or_path}.toml"))
    return Path(name_or_path)


MAX_FILE_BYTES = 16 * 2 ** 20  # a scenario or sweep file larger than this is not one


def read_toml(path: Path, what: str, error: type[ScenarioError] = ScenarioError) -> dict:
    """Read a TOML file of ours (a scenario, a sweep), with one clear error for each failure.

    Args:
        path: the file.
        what: what it should be, for messages ("scenario", "sweep").
        error: the ScenarioError subclass to raise.

    Returns:
        The parsed document.

    Raises:
        ScenarioError (or `error`): missing, not a regular file (a folder, a FIFO, a
            device), unreadable, too large, not UTF-8, not TOML, or nested too deeply.
    """
    try:
        st = path.stat()
    except FileNotFoundError:
        raise error(f"{path}: no such {what} file") from None
    except OSError as exc:
        raise error(f"{path}: cannot read the {what} file: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{path}: is a folder, not a {what} file")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{path}: is not a regular file (a FIFO, a device or a socket), "
                    f"not a {what} file")
    if st.st_size > MAX_FILE_BYTES:
        raise error(f"{path}: {st.st_size:,} bytes is too large for a {what} file "
                    f"(at most {MAX_FILE_BYTES:,})")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error(f"{path}: cannot read the {what} file: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        return tomllib.loads(text.removeprefix("\ufeff"))  # a byte-order mark is not TOML's
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:  # tomllib recurses once per nesting level
        raise error(f"{path}: not valid TOML: arrays or inline tables nested too "
                    "deeply") from None


def read_scenario(path: Path) -> dict:
    """A scenario file as a document, its relative file paths anchored to the file's folder.

    ``terrain.file`` is relative to the scenario file that names it; made
    absolute here, it still names that file wherever the document goes (a
    sweep's jobs, ``with_settings``, the run's resolved ``scenario.toml``).

    Raises:
        ScenarioError: unreadable file or bad TOML.
    """
    doc = read_toml(path, "scenario")
    anchor_files(doc, path.parent)
    return doc


def anchor_files(doc: dict, folder: Path) -> None:
    """Make a relative ``terrain.file`` of `doc` absolute against `folder`, in place.

    Args:
        doc: a scenario document.
        folder: the folder of the file that wrote the path (a scenario's, a sweep's).
    """
    table = doc.get("terrain")
    name = table.get("file") if isinstance(table, dict) else None
    if isinstance(name, str) and name and not Path(name).is_absolute():
        table["file"] = os.path.abspath(Path(folder) / name)


def load(name_or_path: str = "paper-circle") -> Scenario:
    """Load a built-in scenario by name, or a TOML file by path.

    Args:
        name_or_path: a name of BUILTIN or a path.

    Returns:
        The resolved scenario.

    Raises:
        ScenarioError: unreadable file, bad TOML or invalid content.
    """
    p = scenario_path(name_or_path)
    if not p.exists() and not p.is_symlink() and name_or_path not in BUILTIN:
        raise ScenarioError(f"{name_or_path}: no such scenario file; built-in scenarios: "
                            + ", ".join(BUILTIN))
    return parse(read_scenario(p), str(p))


ARRAY_KEY = re.compile(r"^(obstacles|friction_patches|trailers)\[(\d+)\]\.(\w+)$")


def set_key(doc: dict, key: str, value: Any) -> None:
    """Set one dotted key in a scenario document (parsed TOML), in place.

    ``table.key`` or ``obstacles[i].key`` / ``friction_patches[i].key`` /
    ``trailers[i].key``. A key
    may be written in rad or in degrees (``_deg``); only the form being set is
    kept, so the document never holds both.

    Args:
        doc: the document.
        key: the dotted key.
        value: its new value (a tuple becomes a TOML array).

    Raises:
        ScenarioError: the key is not ``table.key`` or names an array entry the
            document does not have.
    """
    m = ARRAY_KEY.match(key)
    if m:
        entries = doc.get(m.group(1), [])
        i = int(m.group(2))
        if not isinstance(entries, list) or i >= len(entries):
            raise ScenarioError(f"{key}: the scenario has {len(entries)} {m.group(1)}")
        table, name = entries[i], m.group(3)
    else:
        tname, sep, name = key.partition(".")
        if not sep or not tname or not name or "." in name:
            raise ScenarioError(f"{key}: expected table.key")
        table = doc.setdefault(tname, {})
    table.pop(name[:-4] if name.endswith("_deg") else f"{name}_deg", None)
    table[name] = list(value) if isinstance(value, tuple) else value


def with_settings(sc: Scenario, settings: dict[str, Any], origin: str) -> Scenario:
    """The scenario with dotted keys set, validated exactly as its file would be.

    The keys are set on the scenario's document (``sc.raw``), so that what the
    file left to defaults and presets stays so. A scenario that its document no
    longer describes (built in memory, or changed by ``dataclasses.replace``)
    starts from its resolved form instead: a change made that way is kept and
    validated, never silently undone.

    Args:
        sc: the scenario.
        settings: dotted key -> value, e.g. ``{"run.duration": 5.0}``.
        origin: what set them, for messages (e.g. ``--duration``).

    Returns:
        The re-resolved scenario.

    Raises:
        ScenarioError: naming the origin, the key, the value and what is allowed.
    """
    doc = copy.deepcopy(sc.raw)
    try:
        described = parse(copy.deepcopy(doc), sc.source) == sc
    except ScenarioError:
        described = False
    if not described:
        doc = _document(sc)
    for key, value in settings.items():
        set_key(doc, key, value)
    return parse(doc, f"{sc.source} with {origin}")


def with_run(sc: Scenario, origin: str, **fields: Any) -> Scenario:
    """The scenario with fields of its [run] table changed, validated as its file would be.

    The one way to switch a scenario's backend, duration or seed: a changed
    field is checked with every rule that depends on it (``dataclasses.replace``
    on ``sc.run`` would skip them).

    Args:
        sc: a scenario loaded from a document (``sc.raw``).
        origin: what changed them, for messages (e.g. ``--backend``).
        **fields: RunSpec field -> value, in the file's units (angles in rad).

    Returns:
        The re-resolved scenario.

    Raises:
        ScenarioError: naming the origin, the key, the value and what is allowed.
    """
    return with_settings(sc, {f"run.{name}": value for name, value in fields.items()}, origin)


def with_seed(sc: Scenario, seed: int) -> Scenario:
    """The scenario with another seed, for one episode of many (no re-resolution).

    The seed enters no rule but its own range, so it is checked alone, and the
    document is updated with it: the scenario still says what it is.

    Raises:
        ScenarioError: the seed is not an integer in 0..2**63 - 1.
    """
    seed = _coerce(sc.source, "run.seed", seed, "int")
    raw = copy.deepcopy(sc.raw)
    set_key(raw, "run.seed", seed)
    return dataclasses.replace(sc, run=dataclasses.replace(sc.run, seed=seed), raw=raw)


def _document(sc: Scenario) -> dict:
    """The resolved scenario as a document that parses back to it (no None values)."""
    def drop_none(v):
        if isinstance(v, dict):
            return {k: drop_none(c) for k, c in v.items() if c is not None}
        if isinstance(v, list):
            return [drop_none(c) for c in v]
        return v
    return drop_none(to_dict(sc))


def dumps(sc: Scenario) -> str:
    """The resolved scenario as TOML text, loadable again (angles in rad)."""
    return (f"# Resolved scenario (from {sc.source!r}); angles in rad.\n"
            + tomli_w.dumps(_document(sc)))


def to_dict(sc: Scenario) -> dict:
    """The resolved scenario as plain data (for the run's copy of it)."""
    def conv(v):
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v) if f.init}
        if isinstance(v, tuple):
            return [conv(c) for c in v]
        return v
    return {"run": conv(sc.run), "control": {"path_speed": sc.controller.path_speed,
                                             "sample_time": sc.controller.sample_time},
            **{t: conv(getattr(sc.controller, a)) for t, (_c, a) in _TABLES.items() if a},
            "path": conv(sc.path), "initial": conv(sc.initial),
            **{t: conv(getattr(sc, t)) for t in _SETUP_TABLES},
            "obstacles": [conv(o) for o in sc.obstacles],
            "friction_patches": [conv(p) for p in sc.friction_patches],
            "decoys": [conv(d) for d in sc.decoys], "controller": conv(sc.controller_spec),
            # Written only when set, so a flat, unloaded scenario's copy reads as before.
            **({"terrain": conv(sc.terrain)} if sc.terrain != TerrainSpec() else {}),
            **({"trailers": [conv(t) for t in sc.trailers]} if sc.trailers else {}),
            **({_PLANNED_TABLE: conv(sc.planner)} if sc.path.planned else {})}



def key_type(table: str, key: str) -> str:
    """The annotation of one scenario key, for tools that set keys by name (sweeps).

    Args:
        table: a table of the scenario file (``obstacles`` for an obstacle's keys).
        key: a key of that table (``_deg`` suffixes allowed for numbers).

    Returns:
        The field's type as written in its dataclass, e.g. ``float`` or ``tuple[float, ...]``.

    Raises:
        KeyError: no such table or key; the message lists what is allowed.
    """
    if table not in _TABLES:
        raise KeyError(f"unknown table {table!r}; allowed: " + ", ".join(_TABLES))
    if table == "control":
        types = {k: "float" for k in _CONTROL_KEYS}
    else:
        types = {k: str(v) for k, v in _field_types(_TABLES[table][0]).items()}
    if key not in types and key.endswith("_deg") and key[:-4] in types:
        key = key[:-4]
    if key not in types:
        raise KeyError(f"unknown key {key!r} of [{table}]; allowed: " + ", ".join(sorted(types)))
    return types[key]


def coerce_value(source: str, key: str, value: Any, type_str: str) -> Any:
    """Check one value against a key's type (see ``key_type``), as the loader would.

    Args:
        source: file name for the message.
        key: the key as the user wrote it.
        value: the value to check.
        type_str: from ``key_type``.

    Returns:
        The value as the loader would store it.

    Raises:
        ScenarioError: naming ``source``, ``key`` and what is allowed.
    """
    return _coerce(source, key, value, type_str)


def key_choices(table: str, key: str) -> tuple[str, ...] | None:
    """The allowed values of a string key (e.g. run.backend), or None if any value goes."""
    return _CHOICES.get((table, key))
