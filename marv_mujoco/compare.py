"""Run one scenario on both backends and compare them (``marv-sim compare``).

Writes, into the output folder: each run's outputs (``kinematic/``, ``mujoco/``),
the overlay figures ``compare_xy.png`` and ``compare_gamma.png``, and the
comparison as ``comparison.md`` and ``comparison.json`` (SI units; angles in
the figures and tables in degrees).
"""

from __future__ import annotations

import math
from pathlib import Path
from types import MappingProxyType

import numpy as np

from marv_mujoco import atomic, scenario
from marv_mujoco.controllers.paths import path_polyline
from marv_mujoco.jsonio import json_text
from marv_mujoco.metrics import as_run, chain_obstacle_clearance
from marv_mujoco.outputs import write_run
from marv_mujoco.plots import (
    COLORS,
    FIGSIZE,
    STYLE,
    _legend,
    _save,
    _time_axis,
    draw_obstacles,
    plt,
)
from marv_mujoco.runner import simulate
from marv_mujoco.status import RunStatus, exit_code

# The pair compared, the ideal (kinematic) first: the scenario's backends in order.
BACKENDS = tuple(sorted(scenario.BACKENDS))
MEASURES = MappingProxyType({
    "kinematic": "chain centre line (axles, hitches, PoI) to obstacle surface; no body width",
    "mujoco": "signed distance, any MARV collision geom to obstacle geom (mj_geomDistance)",
})


def _line_style(backend: str) -> dict:
    """Kinematic: a wide translucent band; MuJoCo: a thin dashed line drawn over it."""
    if backend == "kinematic":
        return {"ls": "-", "lw": 2.4, "alpha": 0.4}
    return {"ls": "--", "lw": 1.0, "alpha": 1.0}


def _min_or_inf(values) -> float:
    """Smallest finite-or-inf entry of an array (inf when empty or all NaN)."""
    v = np.asarray(values, float)
    v = v[~np.isnan(v)]
    return float(v.min()) if v.size else math.inf


def common_span(a: dict, b: dict, key: str, columns) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Both runs' `key` columns at a's instants within their common time span.

    Args:
        a: trajectory arrays of one run (both logs non-empty).
        b: trajectory arrays of the other; interpolated onto a's instants,
            which is exact when both log at the same instants.
        key: the log key.
        columns: which of its columns.

    Returns:
        (t, a's values, b's values), the values (len t, len columns).
    """
    keep = a["t"] <= min(a["t"][-1], b["t"][-1]) + 1e-9
    t = a["t"][keep]
    other = np.stack([np.interp(t, b["t"], b[key][:, i]) for i in columns], axis=1)
    return t, a[key][keep][:, list(columns)], other


def poi_difference(a: dict, b: dict) -> dict:
    """Distance between the two runs' PoI over their common time span.

    Rows are matched by time (b is interpolated onto a's instants, which is
    exact when both log at the same instants).

    Args:
        a: trajectory arrays of one run.
        b: trajectory arrays of the other run.

    Returns:
        rms_m, max_m, common_span_s and samples (NaN metrics when no overlap).
    """
    if not (len(a["t"]) and len(b["t"])):
        return {"rms_m": math.nan, "max_m": math.nan, "common_span_s": 0.0, "samples": 0}
    t, mine, other = common_span(a, b, "poi", (0, 1))
    d = np.linalg.norm(mine - other, axis=1)
    return {"rms_m": float(np.sqrt(np.mean(d ** 2))), "max_m": float(d.max()),
            "common_span_s": float(t[-1] - t[0]), "samples": int(len(t))}


def _slip(log: dict, n_axles: int) -> dict:
    """RMS and max |lateral slip| per axle, tractor first (0 without the key)."""
    s = np.asarray(log.get("axle_lateral_slip", np.zeros((0, n_axles))), float)
    if not len(s):
        return {"rms_m_s": [0.0] * n_axles, "max_abs_m_s": [0.0] * n_axles}
    return {"rms_m_s": np.sqrt(np.mean(s ** 2, axis=0)).tolist(),
            "max_abs_m_s": np.abs(s).max(axis=0).tolist()}


def _body(log: dict, backend: str, geometry) -> dict:
    """Minimum body-obstacle distance, what it measures, and any intrusion."""
    if backend == "mujoco":
        # A run that logged no instant has none of the backend's own keys.
        dist = _min_or_inf(log.get("marv_obstacle_distance", ()))
        contact = bool(np.any(log.get("obstacle_contact", ())))
        uav = _min_or_inf(log.get("uav_obstacle_distance", ()))
        inside = dist < 0.0 or contact
    else:
        dist = chain_obstacle_clearance(log, geometry)
        contact, uav, inside = None, None, dist < 0.0
    return {"min_body_obstacle_distance_m": dist, "body_distance_measures": MEASURES[backend],
            "min_uav_obstacle_distance_m": uav, "obstacle_contact": contact,
            "element_inside_obstacle": bool(inside)}


def backend_report(result, summary: dict, backend: str, sc) -> dict:
    """The per-backend part of comparison.json."""
    log = result.log.arrays()
    n_axles = sc.controller.geometry.n_trailers + 1
    return {"status": result.status.value, "reason": result.reason,
            "max_abs_gamma_deg": summary["max_abs_gamma_deg"],
            "path_error_rms_m": summary["path_error_rms_m"],
            "min_poi_obstacle_distance_m": summary["min_poi_obstacle_distance_m"],
            "axle_slip": _slip(log, n_axles),
            **_body(log, backend, sc.controller.geometry)}


def _fmt(v, unit_digits: int = 4) -> str:
    """A number (or list of numbers, or None/bool) as table text."""
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (list, tuple)):
        return " / ".join(_fmt(x, unit_digits) for x in v)
    return f"{v:.{unit_digits}g}" if isinstance(v, float) else str(v)


def _rows(rep: dict) -> list[tuple[str, str, str]]:
    """(quantity, kinematic, mujoco) rows of the Markdown table."""
    k, m = (rep["backends"][b] for b in BACKENDS)
    rows = [("status", k["status"], m["status"])]
    for key, label in (("max_abs_gamma_deg", "max abs gamma per hitch (deg)"),
                       ("path_error_rms_m", "path error RMS (m)"),
                       ("min_poi_obstacle_distance_m", "min PoI-obstacle distance (m)")):
        rows.append((label, _fmt(k[key]), _fmt(m[key])))
    for key, label in (("rms_m_s", "RMS"), ("max_abs_m_s", "max abs")):
        rows.append((f"axle lateral slip {label}, tractor / trailers (m/s)",
                     _fmt(k["axle_slip"][key], 2), _fmt(m["axle_slip"][key], 2)))
    rows += [("min body-obstacle distance (m) [1]", _fmt(k["min_body_obstacle_distance_m"]),
              _fmt(m["min_body_obstacle_distance_m"])),
             ("min UAV-obstacle distance (m)", _fmt(k["min_uav_obstacle_distance_m"]),
              _fmt(m["min_uav_obstacle_distance_m"])),
             ("obstacle contact", _fmt(k["obstacle_contact"]), _fmt(m["obstacle_contact"])),
             ("element other than PoI inside an obstacle radius",
              _fmt(k["element_inside_obstacle"]), _fmt(m["element_inside_obstacle"]))]
    return rows


def markdown(rep: dict) -> str:
    """The comparison as Markdown: PoI difference line, table and footnote."""
    d = rep["poi_difference"]
    lines = [f"# Backend comparison: {rep['scenario']}", "",
             f"PoI difference kinematic vs MuJoCo over the common {d['common_span_s']:.1f} s "
             f"({d['samples']} samples): RMS {_fmt(d['rms_m'])} m, max {_fmt(d['max_m'])} m.",
             "", "| quantity | kinematic | mujoco |", "|---|---|---|"]
    lines += [f"| {q} | {a} | {b} |" for q, a, b in _rows(rep)]
    lines += ["", "[1] " + "; ".join(f"{b}: {MEASURES[b]}" for b in BACKENDS) + ".", ""]
    return "\n".join(lines)


def _plot_xy(logs: dict, sc, path: Path) -> Path:
    """Overlay of PoI, tractor and UAV xy paths of both backends."""
    fig, ax = plt.subplots(figsize=FIGSIZE)
    xy = path_polyline(sc.path_geometry)
    ax.plot(xy[:, 0], xy[:, 1], color="0.75", lw=2.5, label="desired path", zorder=1)
    draw_obstacles(ax, logs[BACKENDS[0]], zorder=2, label="obstacle (physical footprint)")
    elements = (("PoI", "poi", COLORS[0]), ("tractor axle", "tractor_pose", COLORS[2]),
                ("UAV (xy)", "uav_pos", COLORS[1]))
    for backend in BACKENDS:
        for name, key, color in elements:
            p = logs[backend][key]
            ax.plot(p[:, 0], p[:, 1], color=color, zorder=3, label=f"{name}, {backend}",
                    **_line_style(backend))
    start = logs[BACKENDS[0]]["poi"][:1]
    ax.plot(start[:, 0], start[:, 1], "o", color="k", ms=4, zorder=4, label="PoI start")
    ax.set(xlabel="x (m)", ylabel="y (m)", title=f"{sc.run.name}: kinematic vs MuJoCo")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True)
    _legend(ax)
    return _save(fig, path)


def _plot_gamma(logs: dict, sc, path: Path) -> Path:
    """Hitch angles of both backends vs time, with the jackknife limit."""
    fig, ax = plt.subplots(figsize=FIGSIZE)
    limit = math.degrees(sc.run.jackknife_limit)
    for backend in BACKENDS:
        t, g = logs[backend]["t"], np.degrees(logs[backend]["gamma"])
        for i in range(g.shape[1]):
            ax.plot(t, g[:, i], color=COLORS[i % len(COLORS)],
                    label=rf"$\gamma_{{{i + 1}}}$, {backend}", **_line_style(backend))
    for sign in (1, -1):
        ax.axhline(sign * limit, ls="-.", color="k", lw=0.9,
                   label=f"\u00b1{limit:g}\u00b0 jackknife limit" if sign > 0 else None)
    ax.set_ylim(-1.15 * limit, 1.15 * limit)
    ax.set(xlabel="t (s)", ylabel="hitch angle (deg)",
           title=f"{sc.run.name}: kinematic vs MuJoCo")
    longest = max((logs[b]["t"] for b in BACKENDS), key=len)
    _time_axis(ax, longest)
    _legend(ax)
    return _save(fig, path)


def run_compare(sc, out_dir: Path) -> int:
    """Run `sc` on both backends, write the comparison and print its table.

    Args:
        sc: the scenario (its run.backend is ignored).
        out_dir: output folder (created if needed).

    Returns:
        The exit status of the worse run (``status.exit_code``): 0 if both
        completed, 3 if one stopped on an error, 1 if one failed otherwise.

    Raises:
        KeyboardInterrupt: a run was interrupted (its outputs are written; the
            comparison files are not).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    logs, reports, plans = {}, {}, {}
    for backend in BACKENDS:
        sb = scenario.with_run(sc, "marv-sim compare", backend=backend)
        result = simulate(sb)
        summary = write_run(result, sb, out_dir / backend, plots=True)
        if summary["status"] == RunStatus.INTERRUPTED.value:
            # Ctrl-C: keep this run's outputs, but a comparison needs both runs, so
            # stop here (no comparison.json marks it incomplete).
            raise KeyboardInterrupt
        logs[backend], plans[backend] = result.log.arrays(), result.plans
        reports[backend] = backend_report(result, summary, backend, sb)
    ok = all(reports[b]["status"] == RunStatus.COMPLETED.value for b in BACKENDS)
    rep = {"scenario": sc.run.name, "duration_s": sc.run.duration, "both_completed": ok,
           "poi_difference": poi_difference(logs["kinematic"], logs["mujoco"]),
           "backends": reports}
    with plt.rc_context(dict(STYLE)):
        # A planned run's path: the first backend's last plan.
        figs = [_plot_xy(logs, as_run(sc, plans[BACKENDS[0]]), out_dir / "compare_xy.png"),
                _plot_gamma(logs, sc, out_dir / "compare_gamma.png")]
    rep["figures"] = [f.name for f in figs]
    text = markdown(rep)
    atomic.write_text(out_dir / "comparison.md", text)
    # Last, so that its presence marks a complete comparison.
    atomic.write_text(out_dir / "comparison.json", json_text(rep))
    print(text)
    # Error (3) outranks a failed run (1), as each backend's own `marv-sim run` exits.
    return max(int(exit_code(RunStatus(r["status"]))) for r in reports.values())
