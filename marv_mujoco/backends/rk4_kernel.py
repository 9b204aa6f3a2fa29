"""The kinematic backend's RK4 (``kinematic._rk4``) in C, where a C compiler is at hand.

``rk4.c`` beside this file is ``kinematic._rk4`` operation for operation. It
is compiled once per source and machine with the system's ``cc`` (no FMA
contraction, no fast-math: IEEE doubles operation by operation) into a cache
folder, loaded with ctypes, and used only after it has reproduced the Python
kernel bit for bit on a probe integration (:func:`load`). Where there is no
compiler, the build or the probe fails, ``MARV_RK4_KERNEL=python`` is set, or
the chain is longer than the C arrays, the backend integrates in Python: the
numbers are the same either way, only the speed differs (the plant is about
8x faster in C; ``scripts/bench_kinematic.py``).

``rk4_terrain.c`` is likewise ``kinematic_terrain.rk4`` (the chain on a
terrain surface) with the surface's gradient, built, probed and loaded the
same way (:func:`load_terrain`).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

SOURCE = Path(__file__).with_name("rk4.c")
TERRAIN_SOURCE = Path(__file__).with_name("rk4_terrain.c")
FLAGS = ("-O2", "-ffp-contract=off", "-fno-fast-math", "-fPIC", "-shared")
MAX_ELEMENTS = 16  # MAXN of rk4.c: the tractor and up to 15 trailers
_D = ctypes.c_double


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "marv-mujoco"


def _build(cc: str, source: Path = SOURCE) -> Path:
    """The compiled library for this source and these flags (built once, atomically)."""
    text = source.read_bytes()
    tag = hashlib.sha256(text + " ".join((cc, *FLAGS)).encode()).hexdigest()[:16]
    lib = _cache_dir() / f"{source.stem}-{tag}.so"
    if lib.is_file():
        return lib
    lib.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        out = Path(tmp) / lib.name
        subprocess.run([cc, *FLAGS, "-o", str(out), str(source), "-lm"], check=True,
                       capture_output=True, timeout=60)
        os.replace(out, lib)  # another process may have won the race: same bytes
    return lib


def _wrap(lib: ctypes.CDLL) -> Callable:
    fn = lib.rk4
    fn.restype = None
    fn.argtypes = [ctypes.POINTER(_D), ctypes.c_int, ctypes.POINTER(_D), ctypes.POINTER(_D),
                   ctypes.POINTER(_D), ctypes.c_int, _D]

    def rk4(x: list, n: int, k: tuple, steps: int, h: float) -> list:
        """``kinematic._rk4(x, n, k, steps, h)`` in C (n + 1 <= MAX_ELEMENTS)."""
        buf = (_D * len(x))(*x)
        fn(buf, n, *_link_arrays(k[0]), (_D * 16)(*k[1:]), steps, h)
        return buf[:]
    return rk4


@functools.lru_cache(maxsize=16)
def _link_arrays(links: tuple) -> tuple:
    """The chain's (L_{i-1,0}) and (L_i) as C arrays (one run's links: built once; read only)."""
    n = len(links)
    return (_D * n)(*[a for a, _ in links]), (_D * n)(*[b for _, b in links])


def _probe(c_rk4: Callable, py_rk4: Callable) -> bool:
    """Whether the C kernel gives the Python kernel's doubles on a few integrations."""
    links = ((0.2, 0.45), (0.15, 0.5), (0.1, 0.3))
    k = (links, 1.2, 0.9, 0.05, 1.1, -0.02, 1.3, 0.4, -0.3, 0.8, -0.6, 0.2, 0.5, 0.7, 0.9,
         1.1, 1.3)
    for n, scale in ((1, 0.3), (2, 1.0), (3, 2.5)):
        x = [0.1 * scale * (i + 1) * (-1) ** i for i in range(n + 13)]
        kn = (links[:n], *k[1:])
        if c_rk4(list(x), n, kn, 10, 0.01) != py_rk4(list(x), n, kn, 10, 0.01):
            return False
    return True


@functools.cache
def load(py_rk4: Callable) -> Callable | None:
    """The C kernel, checked against `py_rk4`; None where Python must integrate.

    Built and checked once per process (cached); every failure (no ``cc``, a
    build or load error, a probe that differs) falls back to Python silently,
    since the results do not depend on it.
    """
    cc = shutil.which(os.environ.get("CC", "cc"))
    if os.environ.get("MARV_RK4_KERNEL", "c") == "python" or cc is None:
        return None
    try:
        kernel = _wrap(ctypes.CDLL(str(_build(cc))))
    except (OSError, subprocess.SubprocessError, AttributeError):
        return None
    return kernel if _probe(kernel, py_rk4) else None


def _wrap_terrain(lib: ctypes.CDLL) -> Callable:
    fn = lib.rk4_terrain
    fn.restype = None
    p = ctypes.POINTER(_D)
    fn.argtypes = [p, ctypes.c_int, p, p, p, ctypes.c_int, _D, p, ctypes.c_int, ctypes.c_int, p]

    def rk4(x: list, n: int, k: tuple, steps: int, h: float, surface) -> list:
        """``kinematic_terrain.rk4(x, n, k, steps, h, surface)`` in C (n + 1 <= MAX_ELEMENTS)."""
        buf = (_D * len(x))(*x)
        g = surface.grid
        if g is None:
            z, shape, geo = (_D * 1)(0.0), (0, 0), (0.0, 0.0, 1.0, 1.0)
        else:
            z, shape, geo = surface.heights.ctypes.data_as(p), g.data.shape, (g.x0, g.y0, g.dx,
                                                                               g.dy)
        fn(buf, n, *_link_arrays(k[0]), (_D * 16)(*k[1:]), steps, h, z, shape[0], shape[1],
           (_D * 4)(*geo))
        return buf[:]
    return rk4


def _probe_terrain(c_rk4: Callable, py_rk4: Callable) -> bool:
    """Whether the C terrain kernel gives the Python one's doubles, on and off a rough grid."""
    from marv_mujoco.terrain import Kerb, Surface, TerrainSpec

    rough = Surface(TerrainSpec(slope=0.2, slope_direction=0.4, noise_amplitude=0.05,
                                noise_wavelength=0.7, size=(1.6, 1.2), resolution=0.1))
    links = ((0.2, 0.45), (0.15, 0.5))
    k = (links, 1.2, 0.9, 0.05, 1.1, -0.02, 1.3, 0.4, -0.3, 0.8, -0.6, 0.2, 0.5, 0.7, 0.9,
         1.1, 1.3)
    for surface in (rough, Surface(TerrainSpec(kerbs=(Kerb((0.0, 0.0), (1.0, 1.0)),)))):
        for n, start in ((1, (-0.7, -0.5)), (2, (0.3, 0.1)), (2, (1.2, 0.9))):
            x = [*start, *(0.1 * (i + 1) * (-1) ** i for i in range(n + 11))]
            kn = (links[:n], *k[1:])
            if c_rk4(list(x), n, kn, 40, 0.01, surface) != py_rk4(list(x), n, kn, 40, 0.01,
                                                                   surface):
                return False
    return True


@functools.cache
def load_terrain(py_rk4: Callable) -> Callable | None:
    """The C terrain kernel, checked against `py_rk4`; None where Python must integrate.

    As :func:`load`: once per process, every failure falls back to Python silently.
    """
    cc = shutil.which(os.environ.get("CC", "cc"))
    if os.environ.get("MARV_RK4_KERNEL", "c") == "python" or cc is None:
        return None
    try:
        kernel = _wrap_terrain(ctypes.CDLL(str(_build(cc, TERRAIN_SOURCE))))
    except (OSError, subprocess.SubprocessError, AttributeError):
        return None
    return kernel if _probe_terrain(kernel, py_rk4) else None
