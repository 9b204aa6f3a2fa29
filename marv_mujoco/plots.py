"""Figure 3 (a)-(d) of the paper as PNGs, drawn from a trajectory dict.

The log follows the schema of `marv_mujoco.log` (SI units, radians). Figures
are written with the non-interactive Agg backend and closed after saving.
"""

from __future__ import annotations

import pathlib
from types import MappingProxyType

import matplotlib
import numpy as np

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402
from matplotlib.transforms import offset_copy  # noqa: E402

from marv_mujoco.atomic import atomic_path  # noqa: E402
from marv_mujoco.controllers import chain, footprints  # noqa: E402
from marv_mujoco.models import robots  # noqa: E402
from marv_mujoco.terrain import Surface, TerrainSpec  # noqa: E402

FIGSIZE = (6.5, 4.0)
DPI = 200
FOOTPRINT_INTERVAL = 8.0  # s, shortest time between drawn MARV footprints
MAX_FOOTPRINTS = 9
TERRAIN_SAMPLES = 200   # per axis, of the ground's contour lines
TERRAIN_LEVELS = 10     # contour lines of the ground
AVOID_COLOR = "tab:red"
ADJUST_COLOR = "tab:purple"
COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:olive")
STYLE = MappingProxyType({"font.size": 9, "axes.labelsize": 9, "legend.fontsize": 7.5,
                          "axes.titlesize": 10, "grid.alpha": 0.3, "grid.linewidth": 0.5,
                          "lines.linewidth": 1.3})


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) indices of each run of True in a boolean series."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]]).astype(int)
    edges = np.flatnonzero(np.diff(m))
    return [(a, b - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _shade(ax, t: np.ndarray, mask: np.ndarray, color: str, label: str) -> list:
    """Shade where `mask` holds (edged, so one-sample runs show); one span labelled."""
    spans = []
    for j, (a, b) in enumerate(_runs(mask)):
        end = t[min(b + 1, len(t) - 1)]
        spans.append(ax.axvspan(t[a], end, color=color, alpha=0.18, lw=0.5,
                                label=label if j == 0 else None))
    return spans


def _time_axis(ax, t: np.ndarray) -> None:
    """Light grid, and x limits on the logged time span."""
    ax.grid(True)
    if len(t) > 1 and t[-1] > t[0]:
        ax.set_xlim(t[0], t[-1])


def _legend(ax, handles=None, gap_pt: float = 6.0) -> None:
    """Legend outside the axes, `gap_pt` points right of their right edge."""
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), borderaxespad=0.0,
              bbox_transform=offset_copy(ax.transAxes, fig=ax.figure, x=gap_pt, units="points"))


def _symmetric(ax) -> None:
    """Y limits symmetric about zero (keeps twin axes' zeros aligned)."""
    lim = max(np.abs(ax.get_ylim()))
    ax.set_ylim(-lim, lim)


def _box(x: float, y: float, psi: float, fp: robots.Footprint, **kw) -> Polygon:
    """A body's footprint (in its frame at the axle midpoint) placed at (x, y) with heading psi."""
    c, s = np.cos(psi), np.sin(psi)
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * [fp.length / 2, fp.half_width]
    local[:, 0] += fp.centre
    world = local @ np.array([[c, s], [-s, c]]) + [x, y]
    return Polygon(world, closed=True, **kw)


def _footprint(ax, pose0: np.ndarray, trailers: np.ndarray, geometry, first: bool) -> None:
    """Draw the tractor, the trailers and the hitch bars of one chain pose."""
    style = {"fc": "0.88", "ec": "0.4", "lw": 0.6, "zorder": 2}
    tractor = {**style, "fc": "#b9dfb9", "ec": "darkgreen"}
    ax.add_patch(_box(*pose0, robots.pioneer().footprint, **tractor,
                      label="tractor body" if first else None))
    poses = np.vstack([pose0[None], trailers])
    for i in range(1, len(poses)):
        ax.add_patch(_box(*poses[i], robots.trailer().footprint, **style,
                          label="trailers" if first and i == 1 else None))
    bar = chain.centre_line(poses[:, :2], poses[:, 2], geometry)
    ax.plot(*bar.T, color="0.3", lw=0.7, zorder=3)


def _footprint_rows(t: np.ndarray) -> np.ndarray:
    """Rows at least FOOTPRINT_INTERVAL s apart, at most MAX_FOOTPRINTS, last included."""
    step = max(FOOTPRINT_INTERVAL, (t[-1] - t[0]) / (MAX_FOOTPRINTS - 1))
    marks = np.arange(t[0], t[-1] - 0.5 * step, step)
    return np.unique(np.concatenate([np.searchsorted(t, marks), [len(t) - 1]]))


def _save(fig, path: pathlib.Path) -> pathlib.Path:
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=DPI, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


def _terrain(ax, terrain: TerrainSpec) -> None:
    """The ground's contour lines (labelled, m) and the kerbs' outlines over the axes' extent."""
    surface = Surface(terrain)
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    if surface.grid is not None:
        gx, gy = np.meshgrid(np.linspace(x0, x1, TERRAIN_SAMPLES),
                             np.linspace(y0, y1, TERRAIN_SAMPLES))
        z = surface.ground_height(gx, gy)
        if np.ptp(z) > 0.0:
            lines = ax.contour(gx, gy, z, levels=TERRAIN_LEVELS, colors="0.55",
                               linewidths=0.5, zorder=1)
            ax.clabel(lines, fontsize=5.5, fmt="%.2f m")
    for j, k in enumerate(terrain.kerbs):
        c, s = np.cos(k.yaw), np.sin(k.yaw)
        local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * [k.size[0] / 2, k.size[1] / 2]
        world = local @ np.array([[c, s], [-s, c]]) + k.center
        ax.add_patch(Polygon(world, closed=True, fc="none", ec="0.35", hatch="////", lw=0.6,
                             zorder=1, label=None if j else "kerb"))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)


def draw_obstacles(ax, log, influence_radius: float | None = None, zorder: int = 4,
                   label: str = "obstacle") -> None:
    """Each obstacle's footprint (a disc or a box) and, if given, its U = U_d outline.

    A cylinder's outline is the disc of ``avoidance.influence_radius`` about its
    centre (eq. (20)); a box's is the box grown by it (exact for n = 2, a = b).
    """
    for j, o in enumerate(footprints.log_obstacles(log)):
        if o.is_box:
            ax.add_patch(Polygon(footprints.box_corners(o), closed=True, fc="tab:red",
                                 ec="darkred", alpha=0.6, zorder=zorder,
                                 label=None if j else label))
        else:
            ax.add_patch(Circle((o.x, o.y), o.radius, fc="tab:red", ec="darkred", alpha=0.6,
                                zorder=zorder, label=None if j else label))
        if influence_radius is None:
            continue
        if o.is_box:
            ax.add_patch(Polygon(footprints.grown_outline(o, influence_radius), closed=True,
                                 fill=False, ec="tab:red", ls="--", lw=0.8, zorder=zorder,
                                 label=None if j else "$U = U_d$"))
        else:
            ax.add_patch(Circle((o.x, o.y), influence_radius, fill=False, ec="tab:red",
                                ls="--", lw=0.8, zorder=zorder,
                                label=None if j else "$U = U_d$"))


def _plans(ax, plans) -> None:
    """Every plan's reference path: the last one as the desired path, earlier ones faded.

    Each segment is drawn on its own: a forward leg's reference point is the
    tractor's axle, a backward leg's the PoI, so legs do not join at a cusp.
    """
    for v, plan in enumerate(plans):
        last = v == len(plans) - 1
        for j, seg in enumerate(plan.segments):
            xy = seg.points
            if last:
                label = (f"plan v{v} (followed last)" if v else "plan") if j == 0 else None
                ax.plot(xy[:, 0], xy[:, 1], "--", color="0.35", lw=1.0, label=label, zorder=3)
            else:
                ax.plot(xy[:, 0], xy[:, 1], "--", color="tab:purple", lw=0.8, alpha=0.35,
                        label="earlier plans" if v == j == 0 else None, zorder=3)


def _fig_xy(log, path, path_xy, geometry, influence_radius, title,
            terrain: TerrainSpec | None = None, plans=()) -> pathlib.Path:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    if plans:
        _plans(ax, plans)
    else:
        path_xy = np.asarray(path_xy, float).reshape(-1, 2)
        ax.plot(path_xy[:, 0], path_xy[:, 1], "--", color="0.55", lw=1.0, label="desired path")
    draw_obstacles(ax, log, influence_radius)
    for j, k in enumerate(_footprint_rows(log["t"])):
        _footprint(ax, log["tractor_pose"][k], log["trailer_poses"][k], geometry, j == 0)
    poi, trac, uav = log["poi"], log["tractor_pose"], log["uav_pos"]
    ax.plot(poi[:, 0], poi[:, 1], color="tab:blue", label="PoI", zorder=5)
    ax.plot(trac[:, 0], trac[:, 1], color="tab:green", lw=1.0, label="tractor axle", zorder=5)
    ax.plot(uav[:, 0], uav[:, 1], ":", color="tab:orange", lw=1.4, label="UAV (xy)", zorder=5)
    ax.plot(*poi[0, :2], "o", color="k", ms=5, label="start", zorder=6)
    ax.plot(*uav[0, :2], "o", mfc="none", color="tab:orange", ms=5, label="UAV start", zorder=6)
    ax.set(xlabel="x (m)", ylabel="y (m)", title=title or None)
    ax.set_aspect("equal", adjustable="box")
    ax.autoscale_view()
    if terrain is not None and not terrain.flat:
        _terrain(ax, terrain)
    ax.grid(True)
    _legend(ax)
    return _save(fig, path)


def _not_reported(log, path, title, what: str) -> pathlib.Path:
    """A figure that says which signals the run's controller does not report."""
    fig, ax = plt.subplots(figsize=FIGSIZE)
    ax.plot(log["t"], log["path_error"], color="0.3", lw=1.0, label="path error")
    ax.set(xlabel="t (s)", ylabel="path error (m)", title=title or None)
    ax.text(0.5, 0.5, f"this controller reports no {what}", transform=ax.transAxes,
            ha="center", va="center", color="0.4")
    _time_axis(ax, log["t"])
    _legend(ax)
    return _save(fig, path)


def _avoidance(log) -> np.ndarray:
    """avoidance_active, or all False for a controller that does not report it."""
    return log["avoidance_active"] if "avoidance_active" in log else np.zeros(len(log["t"]), bool)


def _fig_errors(log, path, title) -> pathlib.Path:
    if "q_tilde" not in log:
        return _not_reported(log, path, title, "formation errors")
    fig, (top, bot) = plt.subplots(2, 1, figsize=FIGSIZE, sharex=True)
    t, q, avoid = log["t"], log["q_tilde"], _avoidance(log)
    spans = _shade(top, t, avoid, AVOID_COLOR, "avoidance")
    _shade(bot, t, avoid, AVOID_COLOR, "avoidance")
    for i, name in enumerate("xyz"):
        top.plot(t, q[:, i], color=COLORS[i], label=rf"$\tilde{{{name}}}_f$")
    top.plot(t, log["path_error"], "--", color="0.3", lw=1.0, label="path error")
    top.set(ylabel="position error (m)", title=title or None)
    lines = bot.plot(t, q[:, 3], color=COLORS[0], label=r"$\tilde{\rho}_f$ (m)")
    bot.set(xlabel="t (s)", ylabel=r"$\tilde{\rho}_f$ (m)")
    twin = bot.twinx()
    for i, name in ((4, "alpha"), (5, "beta")):
        lines += twin.plot(t, np.degrees(q[:, i]), color=COLORS[i - 3],
                           label=rf"$\tilde{{\{name}}}_f$ (deg)")
    twin.set_ylabel("angle error (deg)")
    for ax in (top, bot):
        _time_axis(ax, t)
        ax.axhline(0.0, color="0.5", lw=0.5)
    _symmetric(bot)
    _symmetric(twin)
    fig.tight_layout()
    renderer = fig.canvas.get_renderer()
    gap = (twin.get_tightbbox(renderer).x1 - bot.get_window_extent(renderer).x1) * 72 / fig.dpi
    _legend(top, gap_pt=gap + 6.0)
    _legend(bot, lines + spans[:1], gap_pt=gap + 6.0)
    return _save(fig, path)


def _fig_gains(log, path, title) -> pathlib.Path:
    if "gains" not in log or "gain_adjust_active" not in log:
        return _not_reported(log, path, title, "gains")
    fig, (top, bot) = plt.subplots(2, 1, figsize=FIGSIZE, sharex=True)
    t, g = log["t"], log["gains"]
    for ax in (top, bot):
        _shade(ax, t, log["gain_adjust_active"], ADJUST_COLOR, "gain adjustment")
    same = [np.allclose(g[:, 0], g[:, i], equal_nan=True) for i in (1, 2)]
    names = ["x"] + [a for a, eq in zip("yz", same, strict=True) if eq]
    top.plot(t, g[:, 0], color=COLORS[0], label=" = ".join(rf"$K_{{1f,{a}}}$" for a in names))
    for i, (a, eq) in enumerate(zip("yz", same, strict=True), start=1):
        if not eq:
            top.plot(t, g[:, i], ("--", ":")[i - 1], color=COLORS[i], label=rf"$K_{{1f,{a}}}$")
    bot.plot(t, g[:, 3], color=COLORS[0], label=r"$k_u$")
    bot.plot(t, g[:, 4], "--", color=COLORS[1], label=r"$k_w$")
    top.set(ylabel=r"$K_{1f}$ (m/s)", title=title or None)
    bot.set(xlabel="t (s)", ylabel=r"$k_u$, $k_w$ (1/s)")
    for ax in (top, bot):
        _time_axis(ax, t)
        ax.margins(y=0.15)
        _legend(ax)
    return _save(fig, path)


def _fig_gamma(log, path, limit_deg, title) -> pathlib.Path:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    t, gamma = log["t"], np.degrees(np.asarray(log["gamma"], float))
    spans = _shade(ax, t, _avoidance(log), AVOID_COLOR, "avoidance")
    lines = [ax.plot(t, gamma[:, i], color=COLORS[i % len(COLORS)],
                     label=rf"$\gamma_{{{i + 1}}}$")[0] for i in range(gamma.shape[1])]
    for sign in (1, -1):
        lim = ax.axhline(sign * limit_deg, ls="--", color="k", lw=0.9,
                         label=f"\u00b1{limit_deg:g}\u00b0 jackknife limit")
    ax.set(xlabel="t (s)", ylabel="hitch angle (deg)", title=title or None)
    finite = np.abs(gamma[np.isfinite(gamma)])
    top = max(1.15 * limit_deg, 1.05 * finite.max(initial=0.0))
    ax.set_ylim(-top, top)
    _time_axis(ax, t)
    _legend(ax, lines + [lim] + spans[:1])
    return _save(fig, path)


def write_figures(log: dict, out_dir: pathlib.Path, *, path_xy: np.ndarray, geometry,
                  influence_radius: float, jackknife_limit_deg: float = 95.0,
                  title: str = "", written: list | None = None,
                  terrain: TerrainSpec | None = None, plans=()) -> list[pathlib.Path]:
    """Write the paper's Figure 3 (a)-(d) as PNGs, each atomically.

    Args:
        log: trajectory arrays, schema of `marv_mujoco.log` (SI units, rad).
        out_dir: folder for the PNGs; created if missing.
        path_xy: (K, 2) polyline of the desired path, m, drawn dashed grey.
        geometry: a `MarvGeometry` (hitch_offsets, trailer_lengths, poi_offset, m)
            used for the MARV footprints.
        influence_radius: radius of the U = U_d circle around each obstacle, m.
        jackknife_limit_deg: hitch-angle bound drawn on Figure 3(d), deg.
        title: optional title on every figure.
        written: if given, each figure's path is appended as soon as it is on
            disk, so a caller still knows which were done when interrupted.
        terrain: the ground; other than flat, Figure 3(a) draws its contour
            lines and kerbs.
        plans: a planned run's plans (``planning.Plan``), in version order: Figure
            3(a) draws each one's reference path, the last one as the desired
            path and earlier ones faded, instead of `path_xy`.

    Returns:
        Paths of fig3a_xy.png, fig3b_formation_errors.png, fig3c_gains.png and
        fig3d_gamma.png, in that order.
    """
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    log = {k: np.asarray(v) for k, v in log.items()}
    figures = (
        lambda: _fig_xy(log, out_dir / "fig3a_xy.png", path_xy, geometry, influence_radius,
                        title, terrain, plans),
        lambda: _fig_errors(log, out_dir / "fig3b_formation_errors.png", title),
        lambda: _fig_gains(log, out_dir / "fig3c_gains.png", title),
        lambda: _fig_gamma(log, out_dir / "fig3d_gamma.png", jackknife_limit_deg, title),
    )
    paths = []
    with plt.rc_context(dict(STYLE)):
        for draw in figures:
            paths.append(draw())
            if written is not None:
                written.append(paths[-1])
    return paths
