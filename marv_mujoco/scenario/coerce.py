"""One field at a time: TOML values coerced to the dataclasses' types, and the one-line error."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import reprlib
from typing import Any

from marv_mujoco.controllers.params import (
    DEG,
)

from .rules import (
    _BELOW_ONE,
    _CHOICES,
    _DEG_ENTRIES,
    _INT_RANGES,
    _LENGTHS,
    _NON_NEGATIVE,
    _POSITIVE,
    _RESERVED_CHARS,
    _RESERVED_NAMES,
    _WHY_BELOW_ONE,
)
from .tables import (
    MAX_MAGNITUDE,
    MAX_NAME_BYTES,
    MIN_POSITIVE,
    PathSpec,
    ScenarioError,
    SegmentSpec,
)


def _show(value: Any) -> str:
    """A short repr for messages: deep or huge junk must not flood (or overflow) them."""
    r = reprlib.Repr()
    r.maxlevel, r.maxlist, r.maxdict, r.maxstring, r.maxlong, r.maxother = 3, 8, 6, 60, 40, 60
    return r.repr(value)


def _key(name: Any) -> str:
    """A key as TOML would write it: bare if it can be, else quoted."""
    return name if isinstance(name, str) and re.fullmatch(r"[A-Za-z0-9_-]+", name) \
        else json.dumps(str(name))


def _err(src: str, key: str, value: Any, allowed: str) -> ScenarioError:
    return ScenarioError(f"{src}: {key} = {_show(value)}: {allowed}")


def _field_types(cls) -> dict[str, Any]:
    hints = {f.name: f.type for f in dataclasses.fields(cls) if f.init}
    return hints


def _number(c: Any) -> bool:
    """Whether `c` is a real number, finite and within +-MAX_MAGNITUDE.

    The comparison is exact, so a 400-digit integer is refused instead of
    overflowing float().
    """
    return isinstance(c, (int, float)) and not isinstance(c, bool) and -MAX_MAGNITUDE <= c \
        <= MAX_MAGNITUDE


def _coerce(src: str, key: str, value: Any, type_str: str):
    """Check `value` against the annotation string of a dataclass field."""
    t = type_str.replace(" ", "")
    is_num = _number(value)
    if t == "bool":
        if not isinstance(value, bool):
            raise _err(src, key, value, "expected true or false")
        return value
    if t == "str":
        if not isinstance(value, str):
            raise _err(src, key, value, "expected a string")
        return value
    if t == "int":
        if not (isinstance(value, int) and not isinstance(value, bool)):
            raise _err(src, key, value, "expected an integer")
        allowed = _INT_RANGES.get(key, range(-int(MAX_MAGNITUDE), int(MAX_MAGNITUDE) + 1))
        if value not in allowed:
            kind = "an integer" if allowed.step == 1 else \
                ("an odd" if allowed.start % 2 else "an even") + " integer"
            raise _err(src, key, value, f"must be {kind} in {allowed[0]}..{allowed[-1]}")
        return value
    if t in ("float", "float|None"):
        if not is_num:
            raise _err(src, key, value, f"expected a finite number within +-{MAX_MAGNITUDE:g}")
        return float(value)
    if t == "tuple[int,int]":
        if not isinstance(value, list) or len(value) != 2 or not all(
                isinstance(c, int) and not isinstance(c, bool) for c in value):
            raise _err(src, key, value, "expected exactly 2 integers")
        return tuple(value)
    if t == "tuple[str,...]":
        if not isinstance(value, list) or not all(isinstance(c, str) for c in value):
            raise _err(src, key, value, "expected a list of strings")
        return tuple(value)
    if t.startswith("tuple[tuple[float,float]"):
        if not isinstance(value, list) or not all(
                isinstance(p, list) and len(p) == 2 and all(
                    _number(c) for c in p) for p in value):
            raise _err(src, key, value, "expected a list of [x, y] pairs of finite numbers "
                       f"within +-{MAX_MAGNITUDE:g}")
        return tuple((float(p[0]), float(p[1])) for p in value)
    if t.startswith("tuple["):
        inner = t[len("tuple["):-1].split(",")
        if not isinstance(value, list) or not all(_number(c) for c in value):
            raise _err(src, key, value,
                       f"expected a list of finite numbers within +-{MAX_MAGNITUDE:g}")
        if "..." not in inner and len(value) != len(inner):
            raise _err(src, key, value, f"expected exactly {len(inner)} numbers")
        return tuple(float(c) for c in value)
    raise _err(src, key, value, f"unsupported field type {type_str}")  # pragma: no cover


def _check_sign(src: str, table: str, key: str, name: str, value: Any,
                shown: Any = None) -> None:
    """Signs and ranges of one field; messages show `shown` (the value as written) if given."""
    vals = value if isinstance(value, tuple) else (value,)
    if shown is not None:   # a `_deg` key: judge the radians, name the degrees written
        value = shown
    flat = [c for v in vals for c in (v if isinstance(v, tuple) else (v,))]
    if name in _POSITIVE.get(table, ()) and any(c is not None and c <= 0 for c in flat):
        raise _err(src, key, value, "must be > 0")
    if name in _POSITIVE.get(table, ()) and any(c is not None and c < MIN_POSITIVE for c in flat):
        raise _err(src, key, value, f"must be >= {MIN_POSITIVE:g} (lengths, gains and steps "
                   "are divided by or raised to powers)")
    if name in _NON_NEGATIVE.get(table, ()) and any(c is not None and c < 0 for c in flat):
        raise _err(src, key, value, "must be >= 0")
    if name in _BELOW_ONE.get(table, ()) and any(c is not None and c >= 1 for c in flat):
        raise _err(src, key, value, "must be < 1 (" + _WHY_BELOW_ONE.get(name, "a fraction") + ")")


def _build(src: str, table: str, cls, data: Any, prefix: str):
    if not isinstance(data, dict):
        raise _err(src, prefix, data, "expected a table")
    types = _field_types(cls)
    kwargs = {}
    for key, value in data.items():
        full = f"{prefix}.{_key(key)}"
        name, scale = key, 1.0
        if key not in types and isinstance(key, str) and key.endswith("_deg") \
                and key[:-4] in types:
            name, scale = key[:-4], DEG
        if name not in types:
            raise _err(src, full, value, f"unknown key; allowed keys of [{table}]: "
                       + ", ".join(sorted(types)) + " (numbers also as <key>_deg)")
        if name in kwargs:  # `hue` and `hue_deg`: one key given twice
            raise _err(src, full, value, f"{prefix}.{name} is given twice, as {name} and "
                       f"{name}_deg; give one")
        v = _coerce(src, full, value, str(types[name]))
        if scale != 1.0:
            entry = _DEG_ENTRIES.get((table, name))
            if entry is not None:  # one entry in degrees, the others in their own units
                if len(v) <= entry:
                    raise _err(src, full, value, f"expected at least {entry + 1} numbers")
                v = (*v[:entry], v[entry] * scale, *v[entry + 1:])
            elif isinstance(v, tuple):
                v = tuple(c * scale for c in v)
            elif isinstance(v, float):
                v = v * scale
            else:
                raise _err(src, full, value, "only numbers can be given in degrees")
        want = _LENGTHS.get((table, name))
        if want is not None and len(v) != want:
            raise _err(src, full, value, f"expected exactly {want} numbers")
        choices = _CHOICES.get((table, name))
        if choices and any(c not in choices for c in (v if isinstance(v, tuple) else (v,))):
            raise _err(src, full, value, "allowed: " + ", ".join(choices))
        _check_sign(src, table, full, name, v, value if scale != 1.0 else None)
        kwargs[name] = v
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{src}: [{prefix}]: {exc}") from None


# The geometry each segment kind is drawn from: all required, no other kind's.
_SEGMENT_GEOMETRY = {"line": ("start", "end"), "arc": ("center", "radius", "start_angle", "sweep"),
                     "polyline": ("waypoints",)}


def _check_segment_keys(src: str, key: str, raw: dict, seg: SegmentSpec) -> None:
    """Refuse a segment missing its kind's geometry, or setting another kind's.

    A key of another kind at its default passes: a resolved scenario writes
    every field of every segment.
    """
    own = _SEGMENT_GEOMETRY[seg.kind]
    given = {k.removesuffix("_deg") for k in raw}
    article = "an" if seg.kind == "arc" else "a"
    takes = f"{article} {seg.kind} segment takes {', '.join(own)}"
    for name in own:
        if name not in given:
            raise _err(src, f"{key}.{name}", None, f"missing: {takes}")
    default = SegmentSpec()
    for name in sorted(given - set(own) - {"kind", "direction"}):
        if getattr(seg, name) != getattr(default, name):
            value = raw.get(name, raw.get(f"{name}_deg"))
            raise _err(src, f"{key}.{name}", value, f"not a key of this segment: {takes}")


def _build_path(src: str, data: Any) -> PathSpec:
    """[path], with its [[path.segments]] built one by one."""
    if not isinstance(data, dict):
        raise _err(src, "path", data, "expected a table")
    raw = data.get("segments")
    spec = _build(src, "path", PathSpec, {k: v for k, v in data.items() if k != "segments"},
                  "path")
    if spec.kind != "segments":
        if raw:  # an empty list is what a resolved scenario of another kind writes
            raise _err(src, "path.segments", raw, 'only with path.kind = "segments"')
        return spec
    if not isinstance(raw, list) or not raw:
        raise _err(src, "path.segments", raw, 'path.kind = "segments" needs an array of '
                   "tables [[path.segments]], at least one")
    segs = []
    for i, d in enumerate(raw):
        key = f"path.segments[{i}]"
        seg = _build(src, "segments", SegmentSpec, d, key)
        _check_segment_keys(src, key, d, seg)
        if seg.kind == "polyline" and len(seg.waypoints) < 2:
            raise _err(src, f"{key}.waypoints", [list(w) for w in seg.waypoints],
                       "a polyline needs at least 2 waypoints")
        if seg.kind == "line" and math.dist(seg.start, seg.end) < 1e-6:
            raise _err(src, f"{key}.end", list(seg.end), "must differ from start")
        if seg.kind == "arc" and abs(seg.sweep) * seg.radius < 1e-6:
            raise _err(src, f"{key}.sweep", seg.sweep, "must be non-zero")
        segs.append(seg)
    return dataclasses.replace(spec, segments=tuple(segs))


def _is_folder_name(name: str) -> bool:
    """Whether `name` can be one path component on any platform (runs/NAME)."""
    try:
        size = len(name.encode("utf-8"))
    except UnicodeEncodeError:  # a lone surrogate
        return False
    return (0 < size <= MAX_NAME_BYTES and name not in (".", "..")
            and name.split(".")[0].upper() not in _RESERVED_NAMES
            and not name.endswith((".", " "))
            and not any(c in _RESERVED_CHARS or ord(c) < 0x20 or ord(c) == 0x7f for c in name))



def _build_array(src: str, data: dict, name: str, cls) -> tuple:
    raw = data.get(name, [])
    if not isinstance(raw, list):
        raise _err(src, name, raw, f"expected an array of tables [[{name}]]")
    return tuple(_build(src, name, cls, o, f"{name}[{i}]") for i, o in enumerate(raw))


