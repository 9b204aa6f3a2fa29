"""The terrain and the trailers' loads in the composed MJCF scene (``composer``'s part).

The ground grid (``terrain.sample_grid``) becomes a MuJoCo heightfield that
takes the floor plane's place (a slope alone: the floor plane, tilted): the
geom keeps the name ``floor``, its friction, priority and condim, so every
rule that names the floor holds on terrain. The samples travel in the MJCF
itself (the hfield's ``elevation``), so a saved or exported scene opens
alone. MuJoCo rescales ``elevation`` to [0, 1] and stores its first row at
the highest y; the grid's data already spans exactly 0..1 (``Grid.data``),
so the rows are given reversed and the compiled ``hfield_data`` equals
``Grid.data`` bit for bit.

Kerbs are boxes, ramps convex prisms (a mesh), standing at
``Surface.kerb_base`` and reaching below the ground under their footprint.
A friction patch on terrain is a second heightfield on the ground grid's own
vertices, PATCH_THICKNESS above the ground, so it follows every bump with
the ground's triangles. A payload is a solid box whose mass, centre of mass
and inertia join the trailer body's own (``payload_inertial``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from marv_mujoco.terrain import Grid, Kerb, Surface

if TYPE_CHECKING:
    from dm_control import mjcf

GROUND_RGBA = (0.52, 0.47, 0.36, 1.0)   # a field's earth, lit and shaded by MuJoCo
KERB_RGBA = (0.62, 0.60, 0.56, 1.0)     # concrete
HFIELD_DEPTH = 0.1          # m, the heightfield's solid base below its lowest sample
KERB_SINK = 0.01            # m, a kerb's bottom below the lowest ground under it
# Half extents of a payload crate, m (x along the trailer, y across, z up): it
# fits the trailer's tray; its inertia is that of a solid box of this size.
PAYLOAD_HALF = (0.15, 0.10, 0.05)
PAYLOAD_RGBA = (0.70, 0.50, 0.25, 1.0)


def elevation(data: np.ndarray) -> np.ndarray:
    """The hfield's ``elevation`` attribute for `data` (rows along +y): its rows reversed."""
    return np.asarray(data, np.float32)[::-1].ravel().astype(float)


def _hfield(arena: mjcf.RootElement, name: str, grid: Grid, depth: float):
    rx, ry = grid.half_size
    nrow, ncol = grid.data.shape
    return arena.asset.add("hfield", name=name, nrow=nrow, ncol=ncol,
                           size=[rx, ry, grid.span, depth], elevation=elevation(grid.data))


def plane_only(surface: Surface) -> bool:
    """Whether the ground is a tilted plane alone (no file, roughness, ruts or bumps)."""
    spec = surface.spec
    return surface.grid is not None and not dataclasses.replace(
        spec, slope=0.0, slope_direction=0.0, slope_origin=(0.0, 0.0)).has_grid


def add_ground(arena: mjcf.RootElement, surface: Surface) -> bool:
    """Replace the floor plane by the ground (same name, friction, priority).

    A slope alone stays a plane, tilted (as exact as the grid, and as cheap as
    the flat floor); any other ground becomes the grid's heightfield.

    Returns:
        Whether the floor is a heightfield.
    """
    grid, spec = surface.grid, surface.spec
    floor = arena.find("geom", "floor")
    arena.asset.add("material", name="terrain", rgba=list(GROUND_RGBA), specular=0.1,
                    shininess=0.1, reflectance=0.0)
    floor.material = "terrain"
    if plane_only(surface):
        t = math.tan(spec.slope)
        floor.pos = [*spec.slope_origin, 0.0]
        floor.zaxis = [-t * math.cos(spec.slope_direction), -t * math.sin(spec.slope_direction),
                       1.0]
        return False
    floor.type = "hfield"
    floor.hfield = _hfield(arena, "terrain", grid, HFIELD_DEPTH)
    floor.size = None
    floor.pos = [*grid.center, grid.base]
    return True


def _footprint(kerb: Kerb, step: float) -> tuple[np.ndarray, np.ndarray]:
    """World (x, y) of points over a kerb's rectangle, `step` m apart (corners included)."""
    lx, ly = kerb.size
    u = np.linspace(-lx / 2, lx / 2, max(2, math.ceil(lx / step) + 1))
    v = np.linspace(-ly / 2, ly / 2, max(2, math.ceil(ly / step) + 1))
    gu, gv = np.meshgrid(u, v)
    c, s = math.cos(kerb.yaw), math.sin(kerb.yaw)
    return kerb.center[0] + c * gu - s * gv, kerb.center[1] + s * gu + c * gv


def add_kerbs(arena: mjcf.RootElement, surface: Surface, friction, priority: int) -> tuple:
    """[[terrain.kerbs]] as world geoms: boxes, or ramps as convex prisms.

    Returns:
        The kerb geoms' names.
    """
    step = surface.spec.resolution
    names = []
    for i, k in enumerate(surface.spec.kerbs):
        base = surface.kerb_base(k)
        bottom = float(np.min(surface.ground_height(*_footprint(k, step)))) - KERB_SINK
        top = base + k.height
        lx, ly = k.size
        common = dict(name=f"kerb{i}", condim=3, friction=list(friction), priority=priority,
                      rgba=list(KERB_RGBA))
        if k.shape == "box":
            arena.worldbody.add("geom", type="box", size=[lx / 2, ly / 2, (top - bottom) / 2],
                                pos=[*k.center, (top + bottom) / 2], euler=[0, 0, k.yaw],
                                **common)
        else:
            # The ramp's top rises from `base` at its rear edge to `top` at its front.
            # Vertices in the geom's frame, its origin on the bottom face's centre.
            rise = ((-1, 0.0), (1, 0.0), (-1, base - bottom), (1, top - bottom))
            arena.asset.add("mesh", name=f"kerb{i}",
                            vertex=[c for sx, z in rise for sy in (-1, 1)
                                    for c in (sx * lx / 2, sy * ly / 2, z)])
            arena.worldbody.add("geom", type="mesh", mesh=f"kerb{i}",
                                pos=[*k.center, bottom], euler=[0, 0, k.yaw], **common)
        names.append(f"kerb{i}")
    return tuple(names)


def patch_grid(grid: Grid, center, size, lift: float) -> Grid:
    """The ground grid's vertices under a patch's rectangle, raised by `lift` m.

    The rectangle snaps to the nearest grid lines (at least one cell), so the
    patch's triangles are the ground's own, `lift` above them.
    """
    nrow, ncol = grid.data.shape
    z = grid.base + grid.span * grid.data.astype(float)

    def span(c, half, origin, d, n):
        lo = int(np.clip(round((c - half - origin) / d), 0, n - 2))
        hi = int(np.clip(round((c + half - origin) / d), lo + 1, n - 1))
        return lo, hi

    j0, j1 = span(center[0], size[0] / 2, grid.x0, grid.dx, ncol)
    i0, i1 = span(center[1], size[1] / 2, grid.y0, grid.dy, nrow)
    sub = z[i0:i1 + 1, j0:j1 + 1] + lift
    base = float(sub.min())
    rise = max(float(sub.max()) - base, 1e-6)
    data = ((sub - base) / rise).astype(np.float32)
    return Grid(grid.x0 + j0 * grid.dx, grid.y0 + i0 * grid.dy, grid.dx, grid.dy, base, rise, data)


def add_patch(arena: mjcf.RootElement, name: str, grid: Grid, thickness: float, **geom) -> None:
    """One friction patch on terrain: a heightfield `thickness` above the ground under it."""
    hf = _hfield(arena, name, grid, thickness)
    arena.worldbody.add("geom", name=name, type="hfield", hfield=hf,
                        pos=[*grid.center, grid.base], **geom)


def ground_pose(surface: Surface, x: float, y: float, yaw: float,
                lift: float) -> tuple[list[float], list[float]]:
    """Position and quaternion of a flat marker lying on the ground at (x, y), `lift` above it.

    Its z axis is the ground's normal there; its x axis the heading `yaw`
    tilted into the tangent plane.
    """
    gx, gy = (float(g) for g in surface.gradient(x, y))
    n = np.array([-gx, -gy, 1.0]) / math.sqrt(1.0 + gx * gx + gy * gy)
    f = np.array([math.cos(yaw), math.sin(yaw), gx * math.cos(yaw) + gy * math.sin(yaw)])
    f /= np.linalg.norm(f)
    f = f - n * (f @ n)
    f /= np.linalg.norm(f)
    left = np.cross(n, f)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([f, left, n]).ravel())
    z = float(surface.height(x, y)) + lift
    return [x, y, z], quat.tolist()


def payload_inertial(mass: float, com, inertia, load_mass: float,
                     load_pos) -> tuple[float, list[float], list[float]]:
    """A body's inertial joined with a solid payload box's (parallel-axis theorem).

    Args:
        mass: kg, the body's own.
        com: (3,) m, its centre of mass, body frame.
        inertia: (3,) kg m^2, its principal moments about `com` (axes = body axes).
        load_mass: kg.
        load_pos: (3,) m, the payload's centre, body frame.

    Returns:
        (mass, pos (3,), fullinertia (ixx, iyy, izz, ixy, ixz, iyz)) of the whole.
    """
    hx, hy, hz = PAYLOAD_HALF
    load_i = load_mass / 3.0 * np.array([hy * hy + hz * hz, hx * hx + hz * hz, hx * hx + hy * hy])
    total = mass + load_mass
    c1, c2 = np.asarray(com, float), np.asarray(load_pos, float)
    c = (mass * c1 + load_mass * c2) / total
    full = np.zeros((3, 3))
    for m, ci, moments in ((mass, c1, np.asarray(inertia, float)), (load_mass, c2, load_i)):
        d = ci - c
        full += np.diag(moments) + m * ((d @ d) * np.eye(3) - np.outer(d, d))
    return total, c.tolist(), [full[0, 0], full[1, 1], full[2, 2], full[0, 1], full[0, 2],
                               full[1, 2]]
