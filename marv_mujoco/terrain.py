"""The ground's shape: a slope, a heightfield (from a file or procedural) and kerbs.

One surface serves both backends. The continuous field of the ``[terrain]``
table (slope + file + noise + ruts + bumps) is sampled once onto a regular
grid; MuJoCo collides with that grid as a heightfield, and
``Surface.height`` interpolates the same grid with MuJoCo's own
triangulation (each cell split along its (x0, y0)-(x1, y1) diagonal, the
samples rounded to float32 as MuJoCo stores them). So the ideal backend
drives on exactly the surface the physics touches, not on a smoother field.
Kerbs are boxes or ramps standing on the ground; the surface's height is the
higher of the ground and a kerb's top.

Frames: world x, y in m; z up, m. A slope's ``direction`` is the heading of
steepest ascent, rad from +x counter-clockwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from marv_mujoco import streams

NOISE_MODES = 24    # random plane waves summed into the procedural roughness


@dataclass(frozen=True)
class Kerb:
    """One ``[[terrain.kerbs]]`` entry: a box step or a ramp the wheels must climb.

    Attributes:
        center: (x, y), m, world.
        size: (length along its local x, width along its local y), m.
        yaw: rad, the local x axis's heading, world.
        height: m, above the ground at its centre.
        shape: "box" (a step of `height`) or "ramp" (rising linearly along local
            x from 0 at its rear edge to `height` at its front edge).
    """

    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0
    height: float = 0.05
    shape: str = "box"


@dataclass(frozen=True)
class TerrainSpec:
    """The ``[terrain]`` table; every field at its default is the flat floor.

    Attributes:
        slope: rad, the plane's inclination (0 .. 30 deg).
        slope_direction: rad, world heading of steepest ascent.
        slope_origin: (x, y), m: where the plane's height is 0.
        file: a PNG (grey levels) or .npy height map; its rows run along +y
            from the grid's lowest y (row 0), its columns along +x.
        file_height_range: (low, high), m: the file's lowest and highest sample.
        noise_amplitude: m, RMS height of the seeded roughness (0: none).
        noise_wavelength: m, wavelength of its plane waves.
        noise_seed: the roughness's seed (its own stream).
        rut_depth: m, depth of parallel ruts (0: none).
        rut_spacing: m, between rut centre lines.
        rut_width: m, of one rut (a cosine trough).
        rut_direction: rad, world heading of the ruts' centre lines.
        bumps: ((x, y, radius, height), ...), m: cosine bumps (negative height: dips).
        kerbs: the kerbs.
        center: (x, y), m: centre of the sampled grid.
        size: (lx, ly), m: the grid's extent (the arena the chain may drive on).
        resolution: m, the grid's sample spacing.
    """

    slope: float = 0.0
    slope_direction: float = 0.0
    slope_origin: tuple[float, float] = (0.0, 0.0)
    file: str = ""
    file_height_range: tuple[float, float] = (0.0, 0.0)
    noise_amplitude: float = 0.0
    noise_wavelength: float = 1.0
    noise_seed: int = 0
    rut_depth: float = 0.0
    rut_spacing: float = 1.5
    rut_width: float = 0.2
    rut_direction: float = 0.0
    bumps: tuple[tuple[float, float, float, float], ...] = ()
    kerbs: tuple[Kerb, ...] = ()
    center: tuple[float, float] = (0.0, 0.0)
    size: tuple[float, float] = (20.0, 20.0)
    resolution: float = 0.05

    @property
    def flat(self) -> bool:
        """No slope, no heightfield and no kerbs: today's plane floor."""
        return (self.slope == 0.0 and not self.file and self.noise_amplitude == 0.0
                and self.rut_depth == 0.0 and not self.bumps and not self.kerbs)

    @property
    def has_grid(self) -> bool:
        """Any ground other than the plane z = 0 (kerbs alone stand on that plane)."""
        return TerrainSpec(kerbs=self.kerbs, center=self.center, size=self.size,
                           resolution=self.resolution) != self


@dataclass(frozen=True)
class Grid:
    """The sampled ground as MuJoCo's heightfield stores it.

    Attributes:
        x0: m, x of column 0; y0: m, y of row 0.
        dx: m, column spacing; dy: m, row spacing.
        base: m, height of the lowest sample.
        span: m, highest minus lowest sample (MuJoCo's ``size[2]``; >= 1e-6).
        data: (nrow, ncol) float32 in [0, 1]: (height - base) / span.
    """

    x0: float
    y0: float
    dx: float
    dy: float
    base: float
    span: float
    data: np.ndarray

    @property
    def half_size(self) -> tuple[float, float]:
        """(radius_x, radius_y), m: MuJoCo's ``size[0:2]``."""
        nrow, ncol = self.data.shape
        return 0.5 * self.dx * (ncol - 1), 0.5 * self.dy * (nrow - 1)

    @property
    def center(self) -> tuple[float, float]:
        """(x, y), m: where the heightfield geom sits."""
        rx, ry = self.half_size
        return self.x0 + rx, self.y0 + ry


def _field(spec: TerrainSpec, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The continuous ground height at (x, y), m, before sampling (kerbs excluded)."""
    z = math.tan(spec.slope) * ((x - spec.slope_origin[0]) * math.cos(spec.slope_direction)
                                + (y - spec.slope_origin[1]) * math.sin(spec.slope_direction))
    if spec.noise_amplitude > 0.0:
        rng = streams.stream(spec.noise_seed, streams.TERRAIN)
        k = 2.0 * math.pi / spec.noise_wavelength
        angles = rng.uniform(0.0, 2.0 * math.pi, NOISE_MODES)
        phases = rng.uniform(0.0, 2.0 * math.pi, NOISE_MODES)
        waves = sum(np.cos(k * (x * math.cos(a) + y * math.sin(a)) + p)
                    for a, p in zip(angles, phases, strict=True))
        # Each cosine has variance 1/2: the sum's RMS is the amplitude.
        z = z + spec.noise_amplitude * math.sqrt(2.0 / NOISE_MODES) * waves
    if spec.rut_depth > 0.0:
        across = -x * math.sin(spec.rut_direction) + y * math.cos(spec.rut_direction)
        off = np.abs(np.remainder(across + 0.5 * spec.rut_spacing, spec.rut_spacing)
                     - 0.5 * spec.rut_spacing)
        u = np.minimum(off / (0.5 * spec.rut_width), 1.0)
        z = z - spec.rut_depth * 0.5 * (1.0 + np.cos(math.pi * u))
    for bx, by, radius, height in spec.bumps:
        u = np.minimum(np.hypot(x - bx, y - by) / radius, 1.0)
        z = z + height * 0.5 * (1.0 + np.cos(math.pi * u))
    return z


def _file_samples(spec: TerrainSpec, nrow: int, ncol: int) -> np.ndarray:
    """The file's heights, m, resampled (nearest sample) onto the (nrow, ncol) grid."""
    path = Path(spec.file)
    if path.suffix.lower() == ".npy":
        raw = np.load(path, allow_pickle=False).astype(float)
    else:
        import imageio.v3 as iio
        raw = np.asarray(iio.imread(path), float)
        if raw.ndim == 3:      # colour: the mean of the colour channels is the grey level;
            # grey + alpha: the grey channel (the alpha channel is no height).
            raw = raw[..., :3].mean(axis=2) if raw.shape[2] >= 3 else raw[..., 0]
    lo, hi = float(raw.min()), float(raw.max())
    unit = (raw - lo) / (hi - lo) if hi > lo else np.zeros_like(raw)
    rows = np.rint(np.linspace(0, raw.shape[0] - 1, nrow)).astype(int)
    cols = np.rint(np.linspace(0, raw.shape[1] - 1, ncol)).astype(int)
    low, high = spec.file_height_range
    return low + (high - low) * unit[np.ix_(rows, cols)]


def sample_grid(spec: TerrainSpec) -> Grid:
    """Sample the ground of `spec` onto its grid (MuJoCo's heightfield layout)."""
    lx, ly = spec.size
    ncol = int(math.ceil(lx / spec.resolution)) + 1
    nrow = int(math.ceil(ly / spec.resolution)) + 1
    dx, dy = lx / (ncol - 1), ly / (nrow - 1)
    x0, y0 = spec.center[0] - 0.5 * lx, spec.center[1] - 0.5 * ly
    xs = x0 + dx * np.arange(ncol)
    ys = y0 + dy * np.arange(nrow)
    gx, gy = np.meshgrid(xs, ys)      # (nrow, ncol): rows along y
    z = _field(spec, gx, gy)
    if spec.file:
        z = z + _file_samples(spec, nrow, ncol)
    base = float(z.min())
    span = max(float(z.max()) - base, 1e-6)
    data = ((z - base) / span).astype(np.float32)
    return Grid(x0, y0, dx, dy, base, span, data)


class Surface:
    """Height and slope of the ground the vehicles drive on.

    Args:
        spec: the terrain table.

    Outside the grid the edge samples continue outward (MuJoCo has no ground there).
    """

    def __init__(self, spec: TerrainSpec):
        self.spec = spec
        self.grid = sample_grid(spec) if spec.has_grid else None
        if self.grid is not None:
            self._z = self.grid.base + self.grid.span * self.grid.data.astype(float)

    def _cells(self, x, y):
        g = self.grid
        nrow, ncol = g.data.shape
        fx = np.clip((np.asarray(x, float) - g.x0) / g.dx, 0.0, ncol - 1.0)
        fy = np.clip((np.asarray(y, float) - g.y0) / g.dy, 0.0, nrow - 1.0)
        j = np.minimum(np.floor(fx).astype(int), ncol - 2)
        i = np.minimum(np.floor(fy).astype(int), nrow - 2)
        u, v = fx - j, fy - i
        z = self._z
        a, b, c, e = z[i, j], z[i, j + 1], z[i + 1, j], z[i + 1, j + 1]
        return u, v, a, b, c, e

    def ground_height(self, x, y) -> np.ndarray:
        """Ground height at (x, y), m, kerbs excluded; arrays broadcast."""
        if self.grid is None:
            return np.zeros(np.broadcast(np.asarray(x), np.asarray(y)).shape)
        u, v, a, b, c, e = self._cells(x, y)
        lower = u >= v     # the triangle (0,0), (1,0), (1,1) of the cell
        return np.where(lower, a + u * (b - a) + v * (e - b), a + v * (c - a) + u * (e - c))

    def gradient(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """(dz/dx, dz/dy) of the ground at (x, y), dimensionless, kerbs excluded."""
        if self.grid is None:
            zero = np.zeros(np.broadcast(np.asarray(x), np.asarray(y)).shape)
            return zero, zero.copy()
        u, v, a, b, c, e = self._cells(x, y)
        g = self.grid
        lower = u >= v
        return (np.where(lower, b - a, e - c) / g.dx, np.where(lower, e - b, c - a) / g.dy)

    def kerb_top(self, x, y) -> np.ndarray:
        """Height of the kerbs' top surface at (x, y), m (-inf where there is no kerb)."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        top = np.full(np.broadcast(x, y).shape, -np.inf)
        for k in self.spec.kerbs:
            cx, cy = k.center
            lx = (x - cx) * math.cos(k.yaw) + (y - cy) * math.sin(k.yaw)
            ly = -(x - cx) * math.sin(k.yaw) + (y - cy) * math.cos(k.yaw)
            inside = (np.abs(lx) <= 0.5 * k.size[0]) & (np.abs(ly) <= 0.5 * k.size[1])
            rise = k.height if k.shape == "box" else k.height * (lx / k.size[0] + 0.5)
            top = np.where(inside, np.maximum(top, self.kerb_base(k) + rise), top)
        return top

    def kerb_base(self, kerb: Kerb) -> float:
        """Height of a kerb's bottom, m: the ground at its centre."""
        return float(self.ground_height(*kerb.center))

    def height(self, x, y) -> np.ndarray:
        """Height of what a wheel stands on at (x, y), m: the ground or a kerb's top."""
        return np.maximum(self.ground_height(x, y), self.kerb_top(x, y))

    @property
    def heights(self) -> np.ndarray:
        """The grid's sample heights, m: (nrow, ncol) float64, as the interpolation reads them.

        C-contiguous, read only; only with a grid.
        """
        return self._z

    def gradient_at(self, x: float, y: float) -> tuple[float, float]:
        """``gradient`` at one point, as plain floats: the same values, cheaper.

        The kinematic backend reads it four times an RK4 step.
        """
        g = self.grid
        if g is None:
            return 0.0, 0.0
        nrow, ncol = g.data.shape
        fx = min(max((float(x) - g.x0) / g.dx, 0.0), ncol - 1.0)
        fy = min(max((float(y) - g.y0) / g.dy, 0.0), nrow - 1.0)
        j, i = min(int(fx), ncol - 2), min(int(fy), nrow - 2)
        item = self._z.item
        if fx - j >= fy - i:   # the triangle (0,0), (1,0), (1,1) of the cell
            b = item(i, j + 1)
            return (b - item(i, j)) / g.dx, (item(i + 1, j + 1) - b) / g.dy
        c = item(i + 1, j)
        return (item(i + 1, j + 1) - c) / g.dx, (c - item(i, j)) / g.dy

    def height_at(self, x: float, y: float) -> float:
        """``height`` at one point, as a plain float: the same value, cheaper.

        The kinematic backend's pose reads it at every wheel, every instant.
        """
        x, y = float(x), float(y)
        z = 0.0
        g = self.grid
        if g is not None:
            nrow, ncol = g.data.shape
            fx = min(max((x - g.x0) / g.dx, 0.0), ncol - 1.0)
            fy = min(max((y - g.y0) / g.dy, 0.0), nrow - 1.0)
            j, i = min(int(fx), ncol - 2), min(int(fy), nrow - 2)
            u, v = fx - j, fy - i
            item = self._z.item
            a, e = item(i, j), item(i + 1, j + 1)
            if u >= v:
                b = item(i, j + 1)
                z = a + u * (b - a) + v * (e - b)
            else:
                c = item(i + 1, j)
                z = a + v * (c - a) + u * (e - c)
        for k in self.spec.kerbs:
            cx, cy = k.center
            lx = (x - cx) * math.cos(k.yaw) + (y - cy) * math.sin(k.yaw)
            ly = -(x - cx) * math.sin(k.yaw) + (y - cy) * math.cos(k.yaw)
            if abs(lx) <= 0.5 * k.size[0] and abs(ly) <= 0.5 * k.size[1]:
                rise = k.height if k.shape == "box" else k.height * (lx / k.size[0] + 0.5)
                z = max(z, self.kerb_base(k) + rise)
        return z


def obstacle_top(surface: Surface | None, x: float, y: float, height: float) -> float:
    """Height of the top of an obstacle `height` tall standing at (x, y), m.

    Obstacles stand on what is under their centre (the ground or a kerb), as
    the composer builds them; on the flat floor (None) the top is `height`.
    """
    return height if surface is None else float(surface.height(x, y)) + height
