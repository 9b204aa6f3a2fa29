"""Sweep files: a base scenario, the keys to vary, and how.

A sweep file (TOML)::

    [sweep]
    name = "speed-vs-gain"      # default: the file's stem
    base = "paper-circle"       # built-in scenario or a path relative to this file;
                                # a list of them is swept as the first grid key "sweep.base"
    repetitions = 2             # runs per point, with seeds seed, seed + 1, ...
    seed = 0                    # seed of the random samples and of the first repetition
    samples = 8                 # random draws of [random] (needs [random])
    keep_outputs = false        # write each run's folder under OUT/runs/
    compare_backends = false    # run each job on both backends, one row per pair

    [set]                       # fixed overrides of every run
    "run.duration" = 40.0

    [grid]                      # every combination of these lists
    "control.path_speed" = [-0.1, -0.2]
    "ablation.gain_adjustment" = [true, false]

    [random]                    # one draw of each per sample (uniform, normal, integers, choice)
    "obstacles[0].x" = { uniform = [0.55, 0.80] }
    "marv.n_trailers" = { choice = [2, 3] }

Keys are dotted paths into the scenario file: ``table.key``,
``obstacles[i].key``, ``friction_patches[i].key``, and the derived
``marv.n_trailers`` (resizes the chain, repeating the last trailer's
geometry), ``marv.payload_mass`` (every trailer's ``[[trailers]]``
payload_mass, kg) and ``map.draw`` / ``map.density`` / ``map.method`` (a
generated map on a planned base, ``sweep.mapdraw``). With both [grid] and
[random], every grid point is run with every sample.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from marv_mujoco import scenario as scn

from . import mapdraw

N_TRAILERS_KEY = "marv.n_trailers"
PAYLOAD_KEY = "marv.payload_mass"  # every trailer's [[trailers]] payload_mass, kg
DERIVED_KEYS = (N_TRAILERS_KEY, PAYLOAD_KEY, *mapdraw.MAP_KEYS)
BASE_KEY = "sweep.base"  # the grid key of a list of base scenarios
MAX_JOBS = 100_000  # runs of one sweep: every job is built before the first runs
MAX_TRAILERS = 8
_DISTRIBUTIONS = ("uniform", "normal", "integers", "choice")
ARRAY_TABLES = ("obstacles", "friction_patches")
ARRAY_KEY = scn.ARRAY_KEY
PLAIN_KEY = re.compile(r"^(\w+)\.(\w+)$")
BACKEND_KEY = "run.backend"
# Short spellings of scenario keys, accepted in sweep files.
ALIASES = MappingProxyType({"backend": BACKEND_KEY})


def canonical(key: str) -> str:
    """The scenario key a sweep key stands for (aliases resolved)."""
    return ALIASES.get(key, key)


def identity(key: str) -> str:
    """What two spellings of one key share: the canonical key without its ``_deg`` suffix."""
    k = canonical(key)
    return k[:-4] if k.endswith("_deg") else k


class SweepError(scn.ScenarioError):
    """A sweep file that cannot be run; the message names the key and what is allowed."""


@dataclass(frozen=True)
class Distribution:
    """How one key of [random] is drawn.

    Attributes:
        kind: uniform [lo, hi), normal (mean, std), integers [lo, hi] or choice.
        args: the numbers (or, for choice, the values) after the kind.
    """

    kind: str
    args: tuple


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file.

    Attributes:
        name: the sweep's name (used for the output folder).
        base: path of the (first) base scenario file.
        base_doc: the (first) base scenario as parsed TOML.
        fixed: (key, value) overrides applied to every run.
        grid: (key, values) in file order.
        random: (key, distribution) in file order.
        samples: number of random draws.
        repetitions: runs per point.
        seed: seed of the draws; repetition r runs with run.seed = seed + r.
        keep_outputs: write each run's own folder.
        compare_backends: run each job on both backends (``paired``); then
            ``run.backend`` may not be swept.
        source: the sweep file's path, for messages.
        base_docs: every base by its name in the file (one entry unless
            ``base`` is a list, which is then the grid key ``sweep.base``).
    """

    name: str
    base: Path
    base_doc: dict
    fixed: tuple[tuple[str, Any], ...]
    grid: tuple[tuple[str, tuple], ...]
    random: tuple[tuple[str, Distribution], ...]
    samples: int
    repetitions: int
    seed: int
    keep_outputs: bool
    source: str
    base_docs: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    compare_backends: bool = False

    @property
    def swept_keys(self) -> tuple[str, ...]:
        """The keys that vary between runs, grid first."""
        return tuple(k for k, _ in self.grid) + tuple(k for k, _ in self.random)


def _err(src: str, key: str, value: Any, allowed: str) -> SweepError:
    return SweepError(f"{src}: {key} = {value!r}: {allowed}")


def key_type(src: str, where: str, key: str, base_doc: dict) -> str:
    """Validate a dotted key against the scenario schema; return its type string."""
    if key == N_TRAILERS_KEY:
        return "int"
    if key == PAYLOAD_KEY:
        return "float"
    if key in mapdraw.KEY_TYPES:
        return mapdraw.KEY_TYPES[key]
    key = canonical(key)
    m = ARRAY_KEY.match(key)
    if m:
        table, i, name = m.group(1), int(m.group(2)), m.group(3)
        n = len(base_doc.get(table, []))
        if i >= n:
            have = f"{table}[0] .. {table}[{n - 1}]" if n else "none"
            hint = (f"; give the base one [[trailers]] entry per trailer, or sweep {PAYLOAD_KEY}"
                    if table == "trailers" else "")
            raise _err(src, f"{where}.{key}", None,
                       f"unknown dotted path: the base scenario has {n} {table} ({have}){hint}")
    else:
        m = PLAIN_KEY.match(key)
        if not m or m.group(1) in ARRAY_TABLES:
            raise _err(src, f"{where}.{key}", None,
                       "unknown dotted path: expected table.key, obstacles[i].key, "
                       f"friction_patches[i].key, trailers[i].key, {N_TRAILERS_KEY} or "
                       f"{PAYLOAD_KEY}")
        table, name = m.group(1), m.group(2)
    try:
        return scn.key_type(table, name)
    except KeyError as exc:
        raise _err(src, f"{where}.{key}", None, f"unknown dotted path: {exc.args[0]}") from None


def check_value(src: str, where: str, key: str, value: Any, type_str: str) -> Any:
    """One swept value against its key's type (and n_trailers' range)."""
    try:
        v = scn.coerce_value(src, f"{where}.{key}", value, type_str)
    except scn.ScenarioError as exc:
        raise SweepError(str(exc)) from None
    m = PLAIN_KEY.match(canonical(key))
    choices = scn.key_choices(m.group(1), m.group(2)) if m and key not in DERIVED_KEYS else None
    # A list key (run.stop_on) takes any of its choices, each at most once.
    if choices and not (set(v) <= set(choices) if isinstance(v, tuple) else v in choices):
        raise _err(src, f"{where}.{key}", value, "allowed: " + ", ".join(choices))
    if key == N_TRAILERS_KEY and not 1 <= v <= MAX_TRAILERS:
        raise _err(src, f"{where}.{key}", value, f"must be an integer in 1..{MAX_TRAILERS}")
    if key == PAYLOAD_KEY and not 0.0 <= v <= scn.MAX_MAGNITUDE:
        raise _err(src, f"{where}.{key}", value, "must be a mass in kg, >= 0")
    if key in mapdraw.MAP_KEYS and mapdraw.allowed(key, v):
        raise _err(src, f"{where}.{key}", value, mapdraw.allowed(key, v))
    return v


def _distribution(src: str, key: str, raw: Any, type_str: str) -> Distribution:
    where = f"random.{key}"
    if not isinstance(raw, dict) or len(raw) != 1 or next(iter(raw)) not in _DISTRIBUTIONS:
        raise _err(src, where, raw, "expected one of { uniform = [lo, hi] }, "
                   "{ normal = [mean, std] }, { integers = [lo, hi] }, { choice = [v, ...] }")
    kind, args = next(iter(raw.items()))
    if not isinstance(args, list) or not args:
        raise _err(src, where, raw, f"{kind} needs a non-empty list")
    if kind == "choice":
        return Distribution(kind, tuple(check_value(src, "random", key, a, type_str)
                                        for a in args))
    nums_ok = all(isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a)
                  for a in args)
    if len(args) != 2 or not nums_ok:
        raise _err(src, where, raw, f"{kind} needs exactly two finite numbers")
    lo, hi = args
    if kind == "integers":
        if not all(isinstance(a, int) for a in args) or lo > hi:
            raise _err(src, where, raw, "integers needs [lo, hi] with integers lo <= hi")
        check_value(src, "random", key, lo, type_str)
        check_value(src, "random", key, hi, type_str)
    elif type_str != "float" and type_str != "float|None":
        raise _err(src, where, raw, f"{kind} draws real numbers, but {key} is {type_str}: "
                   "use integers or choice")
    elif kind == "uniform" and not lo < hi:
        raise _err(src, where, raw, "uniform needs [lo, hi] with lo < hi")
    elif kind == "normal" and not hi > 0:
        raise _err(src, where, raw, "normal needs [mean, std] with std > 0")
    return Distribution(kind, (lo, hi))


def _table(src: str, doc: dict, name: str) -> dict:
    t = doc.get(name, {})
    if not isinstance(t, dict):
        raise _err(src, name, t, "expected a table")
    return t


def _int(src: str, key: str, value: Any, minimum: int) -> int:
    if not isinstance(value, int) or isinstance(value, bool):
        raise _err(src, key, value, "expected an integer")
    if value < minimum:
        raise _err(src, key, value, f"must be >= {minimum}")
    return value


def _head(doc: dict, source: str) -> dict:
    """The [sweep] table, after refusing unknown tables and unknown keys in it."""
    allowed_tables = ("sweep", "set", "grid", "random")
    for k, v in doc.items():
        if k not in allowed_tables:
            raise _err(source, k, v, "unknown table; allowed: " + ", ".join(allowed_tables))
    head = _table(source, doc, "sweep")
    known = {"name", "base", "repetitions", "seed", "samples", "keep_outputs", "compare_backends"}
    for k, v in head.items():
        if k not in known:
            raise _err(source, f"sweep.{k}", v, "unknown key; allowed: " + ", ".join(sorted(known)))
    return head


def _bases(head: dict, source: str, base_dir: Path) -> tuple[dict, bool]:
    """Read and validate ``sweep.base``: one scenario or a list of them.

    Returns:
        (path, parsed TOML) of every base by its name in the file, in file
        order, and whether ``base`` was a list (then swept as ``sweep.base``).
    """
    names = head.get("base", "paper-circle")
    listed = isinstance(names, list)
    if listed and (not names or len(set(map(str, names))) != len(names)):
        raise _err(source, "sweep.base", names, "expected a non-empty list of distinct scenarios")
    bases = {}
    for base_name in names if listed else [names]:
        if not isinstance(base_name, str):
            raise _err(source, "sweep.base", base_name, "expected a scenario name or path")
        base = scn.scenario_path(base_name)
        if base_name not in scn.BUILTIN and not base.is_absolute():
            base = base_dir / base
        if not base.exists() and not base.is_symlink():
            raise _err(source, "sweep.base", base_name,
                       "no such scenario file; built-in: " + ", ".join(scn.BUILTIN))
        try:
            base_doc = scn.read_scenario(base)
        except scn.ScenarioError as exc:
            raise _err(source, "sweep.base", base_name, str(exc)) from None
        scn.parse(base_doc, str(base))  # the base itself must be valid
        bases[base_name] = (base, base_doc)
    return bases, listed


def _axes(doc: dict, source: str, bases: dict, listed: bool) -> tuple[list, list, list]:
    """Validate [set], [grid] and [random] against every base.

    Returns:
        (key, value) of [set], (key, values) of the grid (``sweep.base``
        first when the bases are a list) and (key, distribution) of [random].
    """

    def typed(where: str, k: str) -> str:  # a key must exist in every base
        types = [key_type(source, where, k, d) for _b, d in bases.values()]
        return types[0]

    fixed = []
    for k, v in _table(source, doc, "set").items():
        fixed.append((k, check_value(source, "set", k, v, typed("set", k))))
    grid = [(BASE_KEY, tuple(bases))] if listed else []
    for k, vals in _table(source, doc, "grid").items():
        t = typed("grid", k)
        if not isinstance(vals, list):
            raise _err(source, f"grid.{k}", vals, "expected a list of values")
        if not vals:
            raise _err(source, f"grid.{k}", vals, "empty grid: give at least one value")
        grid.append((k, tuple(check_value(source, "grid", k, v, t) for v in vals)))
    rand = []
    for k, raw in _table(source, doc, "random").items():
        rand.append((k, _distribution(source, k, raw, typed("random", k))))
    return fixed, grid, rand


def _check_once(source: str, spelled: list[str]) -> None:
    """Refuse a key given twice; two spellings (an alias, or rad and _deg) are one key."""
    seen: dict[str, str] = {}
    for k in spelled:
        if identity(k) in seen:
            first = seen[identity(k)]
            also = f" (as {first!r})" if first != k else ""
            raise _err(source, k, None, f"set more than once{also}: give each key once, in one "
                       "of [set], [grid], [random]")
        seen[identity(k)] = k


def parse(doc: dict, source: str, base_dir: Path) -> SweepSpec:
    """Validate a parsed sweep file.

    Args:
        doc: the TOML document.
        source: file name for messages.
        base_dir: folder that relative base paths are resolved against.

    Returns:
        The sweep.

    Raises:
        SweepError: naming the key, the value and what is allowed.
    """
    head = _head(doc, source)
    bases, listed = _bases(head, source, base_dir)
    base, base_doc = next(iter(bases.values()))
    reps = _int(source, "sweep.repetitions", head.get("repetitions", 1), 1)
    seed = _int(source, "sweep.seed", head.get("seed", 0), 0)
    samples = _int(source, "sweep.samples", head.get("samples", 0), 0)
    keep, paired = (head.get(k, False) for k in ("keep_outputs", "compare_backends"))
    for k, v in (("keep_outputs", keep), ("compare_backends", paired)):
        if not isinstance(v, bool):
            raise _err(source, f"sweep.{k}", v, "expected true or false")
    name = head.get("name", Path(source).stem)
    if not isinstance(name, str) or not re.fullmatch(r"[\w.-]+", name):
        raise _err(source, "sweep.name", name, "expected letters, digits, '.', '_' or '-'")
    fixed, grid, rand = _axes(doc, source, bases, listed)
    _check_once(source, [k for k, _ in fixed] + [k for k, _ in grid] + [k for k, _ in rand])
    if "grid" in doc and len(grid) == listed:
        raise _err(source, "grid", {}, "empty grid: name at least one key")
    given = [k for k, _ in fixed] + [k for k, _ in grid] + [k for k, _ in rand]
    if any(k in mapdraw.MAP_KEYS for k in given) and mapdraw.DRAW_KEY not in given:
        raise _err(source, mapdraw.DRAW_KEY, None, "the map.* keys need map.draw (the draw's "
                   "seed) in [set], [grid] or [random]")
    if rand and samples < 1:
        raise _err(source, "sweep.samples", samples, "must be >= 1 when [random] is given")
    if samples and not rand:
        raise _err(source, "sweep.samples", samples, "needs a [random] table to draw from")
    spec = SweepSpec(name, base, base_doc, tuple(fixed), tuple(grid), tuple(rand), samples,
                     reps, seed, keep, source,
                     MappingProxyType({k: d for k, (_b, d) in bases.items()}), paired)
    swept_backend = [k for k in spec.swept_keys if canonical(k) == BACKEND_KEY]
    if paired and swept_backend:
        raise _err(source, swept_backend[0], dict(spec.grid).get(swept_backend[0], "[random]"),
                   "compare_backends runs both backends: do not sweep the backend")
    _check_size(spec, "sweep")
    return spec


def _check_size(spec: SweepSpec, key: str) -> None:
    points = math.prod(len(v) for _, v in spec.grid)
    count = points * max(spec.samples, 1) * spec.repetitions
    if count > MAX_JOBS:
        raise _err(spec.source, key, {"grid points": points, "samples": spec.samples,
                                      "repetitions": spec.repetitions},
                   f"{count:,} runs; at most {MAX_JOBS:,} in one sweep (split it into several)")


def with_samples(spec: SweepSpec, samples: int) -> SweepSpec:
    """The sweep with another number of random samples (``--samples``), validated.

    Raises:
        SweepError: the sweep has no [random] table, or would be too large.
    """
    if not spec.random:
        raise SweepError(f"--samples = {samples}: {spec.source} has no [random] table to draw "
                         "from")
    new = dataclasses.replace(spec, samples=samples)
    _check_size(new, "--samples")
    return new


def load(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file.

    Raises:
        SweepError: unreadable file, bad TOML or invalid content.
    """
    p = Path(path)
    return parse(scn.read_toml(p, "sweep", SweepError), str(p), p.parent)
