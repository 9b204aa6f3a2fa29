"""The ``[terrain]``, ``[[terrain.kerbs]]`` and ``[[trailers]]`` tables, read and checked.

Scalars go through the common field builder (``coerce._build``: types, signs,
``_deg`` keys); what one field cannot say is checked here, each problem one
line naming the file, the key, the value and what is allowed. A height-map
file is read once here, so that a missing, unreadable, badly shaped or
non-finite file is refused at load time, not half-way into a run.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from marv_mujoco.controllers import chain, paths
from marv_mujoco.controllers.params import DEG
from marv_mujoco.models import robots
from marv_mujoco.terrain import Kerb, TerrainSpec

from .coerce import _build, _err, _number
from .tables import TrailerLoad

MAX_SLOPE = 30.0 * DEG            # rad: steeper is no field a MARV drives
RESOLUTION_RANGE = (0.01, 1.0)    # m, the grid's sample spacing
MAX_GRID_SAMPLES = 4_000_000      # heightfield samples (16 MB of float32, MuJoCo's copy too)
GRID_MARGIN = 1.0                 # m beyond the path's box plus the chain's reach
FILE_SUFFIXES = (".png", ".npy")
MAX_HEIGHT = 100.0                # m, largest |height| of any terrain feature
_TERRAIN_KEYS = ("kerbs", "bumps")  # built here, not by the common builder


def build_terrain(src: str, data: Any) -> tuple[TerrainSpec, set[str]]:
    """[terrain] as a TerrainSpec (file resolved against the scenario's folder).

    Args:
        src: the scenario file's name (messages; its folder anchors `file`).
        data: the table as parsed TOML.

    Returns:
        The spec and the set of keys given (without ``_deg``), for the defaults
        that depend on the rest of the scenario (``with_default_grid``).

    Raises:
        ScenarioError: naming the key, the value and what is allowed.
    """
    if not isinstance(data, dict):
        raise _err(src, "terrain", data, "expected a table")
    scalars = {k: v for k, v in data.items() if k not in _TERRAIN_KEYS}
    spec = _build(src, "terrain", TerrainSpec, scalars, "terrain")
    given = {k.removesuffix("_deg") if k.endswith("_deg") else k for k in data}
    bumps = _bumps(src, data.get("bumps", []))
    kerbs = _kerbs(src, data.get("kerbs", []))
    spec = dataclasses.replace(spec, bumps=bumps, kerbs=kerbs)
    if spec.file:
        spec = dataclasses.replace(spec, file=str(_resolve_file(src, spec.file)))
    _check_ranges(src, spec)
    if spec.file:
        _check_file(src, spec.file)
    return spec, given


def _bumps(src: str, raw: Any) -> tuple[tuple[float, float, float, float], ...]:
    if not isinstance(raw, list) or not all(
            isinstance(b, list) and len(b) == 4 and all(_number(c) for c in b) for b in raw):
        raise _err(src, "terrain.bumps", raw,
                   "expected a list of [x, y, radius, height] (m), finite numbers")
    for i, b in enumerate(raw):
        if b[2] <= 0:
            raise _err(src, f"terrain.bumps[{i}]", b, "the radius (3rd entry) must be > 0 m")
        if abs(b[3]) > MAX_HEIGHT:
            raise _err(src, f"terrain.bumps[{i}]", b,
                       f"the height (4th entry) must be within +-{MAX_HEIGHT:g} m")
    return tuple(tuple(float(c) for c in b) for b in raw)


def _kerbs(src: str, raw: Any) -> tuple[Kerb, ...]:
    if not isinstance(raw, list):
        raise _err(src, "terrain.kerbs", raw, "expected an array of tables [[terrain.kerbs]]")
    out = []
    for i, k in enumerate(raw):
        key = f"terrain.kerbs[{i}]"
        if isinstance(k, dict) and not {"center", "size"} <= k.keys():
            raise _err(src, key, k, "needs center = [x, y] and size = [lx, ly] (m)")
        kerb = _build(src, "terrain.kerbs", Kerb, k, key)
        if kerb.height > MAX_HEIGHT:
            raise _err(src, f"{key}.height", kerb.height, f"must be <= {MAX_HEIGHT:g} m")
        out.append(kerb)
    return tuple(out)


def _resolve_file(src: str, name: str) -> Path:
    """`name` relative to the scenario file's folder (the working folder for a document).

    Absolute, so that the resolved scenario names the same file from anywhere
    (its copy in a run's folder loads again). A file read by ``io.read_scenario``
    arrives absolute already.
    """
    p = Path(name)
    if not p.is_absolute() and not src.startswith("<"):
        # "<file> with --flag": a set key; the file is still the first word.
        p = Path(src.split(" with ")[0]).parent / p
    return Path(os.path.abspath(p))


def _check_ranges(src: str, spec: TerrainSpec) -> None:
    """Ranges of [terrain] that a sign cannot say."""
    if not spec.slope < MAX_SLOPE:
        raise _err(src, "terrain.slope_deg", round(spec.slope / DEG, 9),
                   f"must be within 0..{MAX_SLOPE / DEG:g} deg (exclusive)")
    lo, hi = RESOLUTION_RANGE
    if not lo <= spec.resolution <= hi:
        raise _err(src, "terrain.resolution", spec.resolution, f"must be within {lo:g}..{hi:g} m")
    if spec.noise_amplitude > 0 and spec.noise_wavelength < 2 * spec.resolution:
        raise _err(src, "terrain.noise_wavelength", spec.noise_wavelength,
                   f"must be >= 2 terrain.resolution = {2 * spec.resolution:g} m: the grid "
                   "cannot hold a shorter wave")
    if spec.rut_depth > 0:
        if spec.rut_width < 2 * spec.resolution:
            raise _err(src, "terrain.rut_width", spec.rut_width,
                       f"must be >= 2 terrain.resolution = {2 * spec.resolution:g} m")
        if spec.rut_width > spec.rut_spacing:
            raise _err(src, "terrain.rut_width", spec.rut_width,
                       f"must be <= terrain.rut_spacing = {spec.rut_spacing:g} m")
    for name in ("noise_amplitude", "rut_depth"):
        if getattr(spec, name) > MAX_HEIGHT:
            raise _err(src, f"terrain.{name}", getattr(spec, name), f"must be <= {MAX_HEIGHT:g} m")
    low, high = spec.file_height_range
    if spec.file and not (low <= high and max(abs(low), abs(high)) <= MAX_HEIGHT):
        raise _err(src, "terrain.file_height_range", [low, high],
                   f"expected [low, high] (m) with low <= high, each within +-{MAX_HEIGHT:g} m")
    if not spec.file and (low, high) != (0.0, 0.0):
        raise _err(src, "terrain.file_height_range", [low, high], "only with terrain.file")
    _check_grid_size(src, spec)


def _check_grid_size(src: str, spec: TerrainSpec) -> None:
    nx = math.ceil(spec.size[0] / spec.resolution) + 1
    ny = math.ceil(spec.size[1] / spec.resolution) + 1
    if nx * ny > MAX_GRID_SAMPLES:
        raise _err(src, "terrain.size", list(spec.size),
                   f"{nx} x {ny} samples at terrain.resolution = {spec.resolution:g} m; at most "
                   f"{MAX_GRID_SAMPLES:,} (give a smaller terrain.size or a coarser resolution)")


def _check_file(src: str, path: str) -> None:
    """The height map exists, is a .png or .npy, and holds a finite 2-D grid (>= 2 x 2)."""
    p = Path(path)
    if p.suffix.lower() not in FILE_SUFFIXES:
        raise _err(src, "terrain.file", path, "must be a .png or .npy height map")
    if p.is_dir():
        raise _err(src, "terrain.file", path, "is a folder, not a height-map file")
    if p.exists() and not p.is_file():
        raise _err(src, "terrain.file", path,
                   "is not a regular file (a FIFO, a device or a socket), not a height map")
    if not p.is_file():
        raise _err(src, "terrain.file", path,
                   "no such file (a path relative to the scenario file's folder)")
    try:
        if p.suffix.lower() == ".npy":
            raw = np.load(p, allow_pickle=False)
        else:
            import imageio.v3 as iio
            raw = iio.imread(p, plugin="pillow")
    except Exception as exc:  # any reader's failure is the same fault: not a height map
        raise _err(src, "terrain.file", path,
                   f"cannot be read as a {p.suffix.lower()} height map ({type(exc).__name__})") \
            from None
    real = np.issubdtype(raw.dtype, np.integer) or np.issubdtype(raw.dtype, np.floating)
    if not real or not (
            raw.ndim == 2 or (p.suffix.lower() == ".png" and raw.ndim == 3)):
        raise _err(src, "terrain.file", path,
                   f"must hold a 2-D grid of real numbers (rows along +y), not shape {raw.shape} "
                   f"of {raw.dtype}")
    if min(raw.shape[:2]) < 2:
        raise _err(src, "terrain.file", path, f"needs at least 2 x 2 samples, not {raw.shape}")
    if not np.all(np.isfinite(raw)):
        raise _err(src, "terrain.file", path, "holds non-finite heights (nan or inf)")


def with_default_grid(spec: TerrainSpec, given: set[str], path, ctrl, init,
                      duration: float) -> TerrainSpec:
    """The grid's centre and size, where not given: the path's box, the chain's reach, a margin.

    The box covers the path (an endless line: the distance the run can drive,
    |V_e| duration, from the start, both ways, and 20 m at least), widened on every side by the
    chain's reach (the tractor's front to the PoI) plus GRID_MARGIN, so the
    chain never leaves the grid while it follows the path.

    Args:
        spec: the table as given.
        given: keys given in the file.
        path: the built path.
        ctrl: the ControllerParams (the chain's lengths).
        init: the InitialSpec (its start and lateral offset).
        duration: s, the run's length (how far along an endless line it drives).
    """
    if not spec.has_grid or {"center", "size"} <= given:
        return spec
    drive = max(abs(ctrl.path_speed) * duration, 20.0)
    pts = paths.path_polyline(path, samples=721, span=2 * (abs(init.path_s) + drive))
    geom = ctrl.geometry
    reach = (sum(geom.hitch_offsets) + sum(geom.trailer_lengths) + geom.poi_offset
             + robots.pioneer().footprint.front + abs(init.lateral_offset) + GRID_MARGIN)
    lo, hi = pts.min(axis=0) - reach, pts.max(axis=0) + reach
    center = tuple(float(c) for c in 0.5 * (lo + hi)) if "center" not in given else spec.center
    size = tuple(float(c) for c in hi - lo) if "size" not in given else spec.size
    return dataclasses.replace(spec, center=center, size=size)


def check_grid(src: str, spec: TerrainSpec) -> None:
    """The (possibly defaulted) grid's sample count."""
    _check_grid_size(src, spec)


def path_on_grid(spec: TerrainSpec, path, ctrl, init, duration: float) -> tuple | None:
    """A problem (key, value, allowed) if the path leaves the grid.

    A path point off the grid is ground MuJoCo does not have (the chain would
    drive off the heightfield) and the kinematic backend only extends from the
    grid's edge, so a given ``size`` / ``center`` must cover the path within
    |V_e| duration of the start, either way (the default grid always does).
    """
    if not spec.has_grid:
        return None
    # The path within the distance the run can drive from its start, either way.
    drive = abs(ctrl.path_speed) * duration
    s = init.path_s + np.linspace(-drive, drive, 2 * min(2000, math.ceil(drive / 0.05)) + 1)
    if not path.closed and math.isfinite(path.length):
        s = np.clip(s, 0.0, path.length)
    pts = np.array([(p.x, p.y) for p in (path.at(float(v)) for v in s)])
    off = np.flatnonzero((np.abs(pts[:, 0] - spec.center[0]) > spec.size[0] / 2)
                         | (np.abs(pts[:, 1] - spec.center[1]) > spec.size[1] / 2))
    if not len(off):
        return None
    x, y = pts[off[0]]
    return ("terrain.size", list(spec.size),
            f"the path leaves the grid centred at {list(spec.center)} at ({x:.3f}, {y:.3f}): "
            "the chain would drive off the ground; widen terrain.size, move terrain.center, "
            "or leave both out (the default grid covers the path and the chain's reach)")


def start_on_terrain(spec: TerrainSpec, tractor, gamma, geometry) -> tuple | None:
    """A problem (key, value, allowed) if the chain starts off the grid or on a kerb.

    Every wheel's contact point (axle midpoint +- half its track) must lie on
    the grid, and no part of the chain's collision hull (``robots.chain_hull``,
    tyres included) over a kerb: the settled start needs flat-enough ground.
    """
    psi = chain.headings(tractor[2], gamma)
    axles = chain.axle_positions(tractor[0], tractor[1], psi, geometry)
    names = ["the tractor", *(f"trailer {i}" for i in range(1, len(gamma) + 1))]
    if spec.has_grid:
        halves = [0.5 * robots.pioneer().track] + [robots.trailer().wheel_offset] * len(gamma)
        for e, ((x, y), p, h) in enumerate(zip(axles, psi, halves, strict=True)):
            for side, sign in (("left", 1.0), ("right", -1.0)):
                wx, wy = x - sign * h * math.sin(p), y + sign * h * math.cos(p)
                if abs(wx - spec.center[0]) > spec.size[0] / 2 \
                        or abs(wy - spec.center[1]) > spec.size[1] / 2:
                    return ("terrain.size", list(spec.size),
                            f"the start is off the terrain: {names[e]}'s {side} wheel at "
                            f"({wx:.3f}, {wy:.3f}) lies outside the grid centred at "
                            f"{list(spec.center)}; widen terrain.size or move terrain.center")
    return _start_on_kerb(spec, axles, psi, names)


def _start_on_kerb(spec: TerrainSpec, axles, psi, names) -> tuple | None:
    """The first kerb under the chain's hull at the start (points 2 cm apart over it)."""
    if not spec.kerbs:
        return None
    for e, rear, front, half in robots.chain_hull(len(psi) - 1):
        u = np.linspace(rear, front, max(2, math.ceil((front - rear) / 0.02) + 1))
        v = np.linspace(-half, half, max(2, math.ceil(2 * half / 0.02) + 1))
        gu, gv = np.meshgrid(u, v)
        c, s = math.cos(psi[e]), math.sin(psi[e])
        x, y = axles[e][0] + c * gu - s * gv, axles[e][1] + s * gu + c * gv
        for i, kb in enumerate(spec.kerbs):
            lx = (x - kb.center[0]) * math.cos(kb.yaw) + (y - kb.center[1]) * math.sin(kb.yaw)
            ly = -(x - kb.center[0]) * math.sin(kb.yaw) + (y - kb.center[1]) * math.cos(kb.yaw)
            if np.any((np.abs(lx) <= kb.size[0] / 2) & (np.abs(ly) <= kb.size[1] / 2)):
                return (f"terrain.kerbs[{i}].center", list(kb.center),
                        f"the start is on this kerb: {names[e]} (its collision hull, tyres "
                        "included) stands over it; move the kerb or the start "
                        "(initial.path_s)")
    return None


def build_trailers(src: str, raw: Any, n_trailers: int) -> tuple[TrailerLoad, ...]:
    """[[trailers]]: none, or exactly one entry per trailer, in chain order."""
    if not isinstance(raw, list):
        raise _err(src, "trailers", raw, "expected an array of tables [[trailers]]")
    if raw and len(raw) != n_trailers:
        raise _err(src, "trailers", f"{len(raw)} entries",
                   f"needs one [[trailers]] entry per trailer ({n_trailers}), in chain order, "
                   "or none")
    out = tuple(_build(src, "trailers", TrailerLoad, t, f"trailers[{i}]")
                for i, t in enumerate(raw))
    for i, t in enumerate(out):
        if t.payload_mass > 1000.0:
            raise _err(src, f"trailers[{i}].payload_mass", t.payload_mass, "must be <= 1000 kg")
        if any(abs(c) > 5.0 for c in t.payload_com):
            raise _err(src, f"trailers[{i}].payload_com", list(t.payload_com),
                       "expected [offset, height] (m), each within +-5 m of the axle midpoint")
    return out
