"""Obstacles in one RGB frame: colour, connected components, shape, back-projection.

What it uses: the pixels, the camera's intrinsics and the UAV's *measured*
pose, and the MARV's measured pose for masking its own bodies. Never the
simulator's ground truth. Colour is tested in HSV (``matplotlib.colors``),
blobs are scipy.ndimage's 8-connected components.

The camera sees an obstacle's top disc and, off nadir, the wall that faces
it. Back-projected to the plane of the tops (``PerceptionSpec.obstacle_height``),
the disc lands on itself and the wall lands on the nadir side of it. So the
circle is fitted to the blob's rim on the side away from the nadir only: its
far half is the top disc's own edge.

A blob is rejected, with its reason, when it touches the image's border
(cut off), touches the MARV's masked bodies (occluded, or the red chassis
itself), is too small or too large, or is not round (a square floor patch).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from matplotlib.colors import rgb_to_hsv
from scipy import ndimage

from marv_mujoco.controllers import chain
from marv_mujoco.models import robots
from marv_mujoco.scenario.perception import PerceptionSpec

from .camera import CameraPose, Intrinsics, footprint, to_plane, to_surface

_EIGHT = np.ones((3, 3), bool)
_FOUR = ndimage.generate_binary_structure(2, 1)


class Reason(IntEnum):
    """Why a blob was not taken for an obstacle (logged as these numbers)."""

    BORDER = 1  # touches the image's edge: the obstacle is cut off
    SELF = 2  # touches the MARV's masked bodies: occluded, or the chassis itself
    SIZE = 3  # radius outside [min_radius, max_radius], or too few pixels to fit
    SHAPE = 4  # the far rim is not a circle


@dataclass(frozen=True)
class Detection:
    """An obstacle seen in one frame.

    Attributes:
        x: m, world, the top disc's centre.
        y: m, world.
        radius: m.
        sigma: m, one pixel's footprint on the plane of the tops (the measurement's scale).
        pixels: the blob's size, px.
    """

    x: float
    y: float
    radius: float
    sigma: float
    pixels: int


@dataclass(frozen=True)
class Rejection:
    """A blob that is not an obstacle.

    Attributes:
        x: m, world, its centroid back-projected to the plane of the tops.
        y: m, world.
        reason: why.
        pixels: px.
    """

    x: float
    y: float
    reason: Reason
    pixels: int


@dataclass(frozen=True)
class FrameResult:
    """What the detector made of one frame."""

    detections: tuple[Detection, ...]
    rejections: tuple[Rejection, ...]


def colour_mask(rgb: np.ndarray, spec: PerceptionSpec) -> np.ndarray:
    """Pixels of the obstacles' colour.

    Saturation and value are tested on every pixel first; the hue (HSV, by
    ``matplotlib.colors``) only on the few that pass.

    Args:
        rgb: (H, W, 3) uint8.
        spec: hue, hue_tolerance, min_saturation, min_value.

    Returns:
        (H, W) bool.
    """
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    hi = np.maximum(np.maximum(r, g), b).astype(np.int16)
    lo = np.minimum(np.minimum(r, g), b).astype(np.int16)
    keep = (hi >= 255.0 * spec.min_value) & (hi > 0) \
        & (hi - lo >= spec.min_saturation * hi)
    rr, cc = np.nonzero(keep)
    if len(rr):
        hsv = rgb_to_hsv(rgb[rr, cc].astype(np.float64) / 255.0)
        dh = np.abs(np.angle(np.exp(1j * (2.0 * math.pi * hsv[:, 0] - spec.hue))))
        keep[rr, cc] = dh <= spec.hue_tolerance
    return keep


class SelfMask:
    """The MARV's own bodies in the image, from its measured pose.

    A pixel is masked when its ray passes through any part, a box inflated by
    `margin`: it is tested at the part's floor, half its height and its top
    (three planes catch the walls too). Only the pixels asked about are tested.

    Args:
        intr: the image.
        parts: (element, rear, front, half_width, top) boxes (``body_parts``).
        margin: m.
    """

    def __init__(self, intr: Intrinsics, parts, margin: float):
        self.intr = intr
        h = np.array([p[1:] for p in parts], float).reshape(-1, 4)
        self.element = np.array([p[0] for p in parts], int)
        self.rear, self.front = h[:, 0] - margin, h[:, 1] + margin
        self.half = h[:, 2] + margin
        self.tops = h[:, 3] + margin

    def pose(self, x0: float, y0: float, psi, geom) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each hull rectangle's axle point (R, 2) and heading cos, sin (R,)."""
        psi = np.asarray(psi, float)
        axles = chain.axle_positions(x0, y0, psi, geom)[self.element]
        return axles, np.cos(psi[self.element]), np.sin(psi[self.element])

    def masked(self, camera: CameraPose, chain_pose, cols, rows) -> np.ndarray:
        """Whether the rays through pixel coordinates meet the MARV's bodies.

        Args:
            camera: the camera's pose.
            chain_pose: ``pose(...)`` of the chain.
            cols: (K,) px.
            rows: (K,) px.

        Returns:
            (K,) bool.
        """
        axles, c, s = chain_pose
        hit = np.zeros(len(cols), bool)
        ground = to_plane(self.intr, camera, cols, rows, 0.0)
        ray = ground - np.asarray(camera.position[:2], float)  # xy run per height of fall
        for f in (0.0, 0.5, 1.0):
            # The ray at height f * top of each part: (P, R, 2).
            back = (f * self.tops / camera.position[2])[None, :, None]
            p = ground[:, None, :] - back * ray[:, None, :]
            dx = p[..., 0] - axles[None, :, 0]
            dy = p[..., 1] - axles[None, :, 1]
            along, across = dx * c + dy * s, -dx * s + dy * c
            hit |= np.any((along >= self.rear) & (along <= self.front)
                          & (np.abs(across) <= self.half), axis=1)
        return hit


def body_parts(geom) -> tuple[tuple[int, float, float, float, float], ...]:
    """What the camera can see of the MARV: (element, rear, front, half_width, top), m.

    The collision hull (``models.robots.chain_hull``) and each trailer's bars,
    from its rear hitch (or the PoI) to its front hitch, as rectangles about
    each axle midpoint, each as high as its element's top (from the MJCF).

    Args:
        geom: the chain's lengths.
    """
    pio, tr = robots.pioneer(), robots.trailer()
    n = geom.n_trailers
    tops = (pio.top, *(tr.top,) * n)
    rears = (*geom.hitch_offsets[1:], geom.poi_offset)
    bars = [(0, -geom.hitch_offsets[0], 0.0, tr.bar_radius)]
    bars += [(i + 1, -rears[i], geom.trailer_lengths[i], tr.bar_radius) for i in range(n)]
    return tuple((*p, tops[p[0]]) for p in (*robots.chain_hull(n), *bars))


def _fit_circle(p: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Least-squares circle through points (Kasa): centre, radius, RMS residual."""
    a = np.column_stack([2.0 * p, np.ones(len(p))])
    b = np.sum(p * p, axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    centre = sol[:2]
    r = math.sqrt(max(sol[2] + centre @ centre, 0.0))
    rms = float(np.sqrt(np.mean((np.linalg.norm(p - centre, axis=1) - r) ** 2)))
    return centre, r, rms


def _fit_top(pts: np.ndarray, edge: np.ndarray, nadir: np.ndarray, fp: float):
    """A blob's top disc: (centre, radius, RMS residual) from its far rim, or None.

    Args:
        pts: (K, 2) the blob's pixels on the plane of the tops, m.
        edge: (E, 2) its rim pixels there, m.
        nadir: (2,) the camera's nadir, m.
        fp: m, one pixel's footprint there.
    """
    away = pts.mean(axis=0) - nadir
    dist = math.hypot(*away)
    u = away / dist if dist > fp else np.array([1.0, 0.0])  # beneath: no wall in view
    v = np.array([-u[1], u[0]])
    # A first guess from the extent across u and the far end along it, which the
    # wall does not reach; the fit then uses the rim beyond the guess's middle.
    across = (pts - nadir) @ v
    r0 = 0.5 * (across.max() - across.min() + fp)
    c0 = nadir + ((pts - nadir) @ u).max() * u + 0.5 * (across.max() + across.min()) * v \
        - r0 * u + 0.5 * fp * u
    far = edge[(edge - c0) @ u >= -0.25 * r0]
    if len(far) < 6:
        return None
    centre, r, rms = _fit_circle(far)
    return centre, r + 0.5 * fp, rms  # rim pixels' centres lie half a pixel inside the edge


def _top_plane(intr: Intrinsics, pose: CameraPose, cc, rr, h: float, ground):
    """A blob's top plane on a terrain: (height, m; one pixel's footprint there, m).

    The obstacle's top is level, `h` above the ground under it: the plane's height
    is where the ray through the blob's mean pixel (the mean of its rays, which
    are affine in the pixel) meets ground + h (``camera.to_surface``).
    """
    z = float(to_surface(intr, pose, [cc.mean() + 0.5], [rr.mean() + 0.5], ground, h)[0, 2])
    return z, footprint(intr, pose, z)


def detect(rgb: np.ndarray, intr: Intrinsics, pose: CameraPose, spec: PerceptionSpec,
           self_mask: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
           ground: Callable | None = None) -> FrameResult:
    """The obstacles in one frame.

    Args:
        rgb: (H, W, 3) uint8, top row first.
        intr: the image.
        pose: the camera's pose as measured (its errors reach the estimates).
        spec: the detector's thresholds.
        self_mask: (cols, rows) -> bool, whether those pixel centres show the
            MARV's own bodies (``SelfMask.masked`` with its pose), or None.
        ground: (x, y) -> z, m: the terrain's height (``terrain.Surface.height``, a
            map the detector knows), None on the flat floor. Each blob is then
            back-projected to the plane of its top, `obstacle_height` above the
            ground under it, instead of the one plane z = obstacle_height.

    Returns:
        Detections and rejections, in the order of the blobs' first pixel.
    """
    h = spec.obstacle_height
    fp = footprint(intr, pose, h)
    if spec.smoothing > 1:
        # A box filter per channel (scipy.ndimage) averages the sensor noise down
        # by the filter's width before any threshold sees it.
        rgb = ndimage.uniform_filter(rgb, (spec.smoothing, spec.smoothing, 1), mode="nearest")
    colour = colour_mask(rgb, spec)
    near_self = np.zeros_like(colour)
    if self_mask is not None and colour.any():
        # Only the colour pixels and their neighbours can matter.
        ring = ndimage.binary_dilation(colour, _EIGHT)
        rr, cc = np.nonzero(ring)
        mask = np.zeros_like(colour)
        mask[rr, cc] = self_mask(cc + 0.5, rr + 0.5)
        colour &= ~mask
        near_self = ndimage.binary_dilation(mask, _EIGHT)
    labels, _ = ndimage.label(colour, _EIGHT)
    nadir = np.asarray(pose.position[:2], float)  # where the camera looks straight down
    min_px = max(6, int(0.25 * math.pi * (spec.min_radius / fp) ** 2))
    dets: list[Detection] = []
    rejs: list[Rejection] = []
    b = spec.border
    for lab, sl in enumerate(ndimage.find_objects(labels), start=1):
        blob = labels[sl] == lab
        rr, cc = np.nonzero(blob)
        rr, cc = rr + sl[0].start, cc + sl[1].start
        top, fp_top, min_top = h, fp, min_px
        if ground is not None:
            top, fp_top = _top_plane(intr, pose, cc, rr, h, ground)
            min_top = max(6, int(0.25 * math.pi * (spec.min_radius / fp_top) ** 2))
        pts = to_plane(intr, pose, cc + 0.5, rr + 0.5, top)
        centroid = pts.mean(axis=0)
        size = len(rr)

        def reject(reason: Reason, c=centroid, k=size) -> None:
            rejs.append(Rejection(float(c[0]), float(c[1]), reason, k))

        if sl[0].start < b or sl[1].start < b or sl[0].stop > intr.height - b \
                or sl[1].stop > intr.width - b:
            reject(Reason.BORDER)
            continue
        if near_self[sl][blob].any():
            reject(Reason.SELF)
            continue
        if len(rr) < min_top:
            reject(Reason.SIZE)
            continue
        rim = blob & ~ndimage.binary_erosion(blob, _FOUR, border_value=0)
        er, ec = np.nonzero(rim)
        edge = to_plane(intr, pose, ec + sl[1].start + 0.5, er + sl[0].start + 0.5, top)
        fit = _fit_top(pts, edge, nadir, fp_top)
        if fit is None:
            reject(Reason.SIZE)
            continue
        centre, r, rms = fit
        if not spec.min_radius <= r <= spec.max_radius:
            reject(Reason.SIZE)
            continue
        if rms > spec.roundness * r:
            reject(Reason.SHAPE)
            continue
        dets.append(Detection(float(centre[0]), float(centre[1]), float(r), float(fp_top),
                              len(rr)))
    return FrameResult(tuple(dets), tuple(rejs))
