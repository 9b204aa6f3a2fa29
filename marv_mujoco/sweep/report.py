"""report.md of a sweep: success rates per swept key, heat maps, backend differences."""

from __future__ import annotations

import itertools
import math
from collections import Counter
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

from marv_mujoco import atomic  # noqa: E402

from . import divergence, planning_report  # noqa: E402
from .mapdraw import DRAW_KEY  # noqa: E402
from .spec import BACKEND_KEY, SweepSpec, canonical  # noqa: E402
from .stats import (  # noqa: E402
    backend_pairs,
    failed,
    groups,
    paired_differences,
    pairs_over,
    value_label,
    wilson,
)

DPI = 130


def _slug(key: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in key).strip("_")


def _categorical(spec: SweepSpec, key: str) -> bool:
    dist = dict(spec.random).get(key)
    return dist is None or dist.kind in ("choice", "integers")


def _rate_figure(key: str, gs, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    x = np.arange(len(gs))
    for name, attr, color in (("success", "success", "tab:green"),
                              ("jackknife", "jackknife", "tab:red"),
                              ("collision", "collision", "tab:orange"),
                              ("lap not completed", "no_lap", "tab:gray")):
        p = np.array([getattr(g, attr) / g.n for g in gs])
        lo_hi = np.array([wilson(getattr(g, attr), g.n) for g in gs])
        err = np.maximum(0.0, [p - lo_hi[:, 0], lo_hi[:, 1] - p])  # rounding at p = 0, 1
        ax.errorbar(x, p, yerr=err, marker="o", capsize=3, label=name, color=color, lw=1.2)
    ax.set_xticks(x, [f"{g.label}\n(n={g.n})" for g in gs], fontsize=7)
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel(key)
    ax.set_ylabel("fraction of runs (95 % Wilson CI)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _heatmap(rows, k1, k2, path: Path) -> list[list[float]]:
    g1 = groups(rows, k1, True)
    g2 = groups(rows, k2, True)
    grid = np.full((len(g2), len(g1)), np.nan)
    for i, a in enumerate(g2):
        for j, b in enumerate(g1):
            sel = [r for r in rows
                   if value_label(r[k2]) == a.label and value_label(r[k1]) == b.label]
            if sel:
                grid[i, j] = np.mean([bool(r.get("success")) for r in sel])
    fig, ax = plt.subplots(figsize=(5.2, 4.0))
    im = ax.imshow(grid, origin="lower", vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
    ax.set_xticks(range(len(g1)), [g.label for g in g1], fontsize=7)
    ax.set_yticks(range(len(g2)), [g.label for g in g2], fontsize=7)
    for i, j in itertools.product(range(len(g2)), range(len(g1))):
        if np.isfinite(grid[i, j]):
            ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center", fontsize=7)
    ax.set_xlabel(k1)
    ax.set_ylabel(k2)
    fig.colorbar(im, ax=ax, label="success rate")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return grid.tolist()


def _table(header: list[str], lines: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(c for c in line) + " |" for line in lines]
    return "\n".join(out)


def _pct(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{100 * k / n:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


def _paired_section(title: str, pairs, a: str, b: str, fig_path: Path) -> list[str]:
    if not pairs:
        return []
    diffs = paired_differences(pairs)
    agree = sum(bool(pa.get("success")) == bool(pb.get("success")) for pa, pb in pairs)
    md = [f"## {title}", "",
          f"{len(pairs)} pairs of runs that differ only here (same sample and seed); they "
          f"agree on success in {agree} of {len(pairs)} ({100 * agree / len(pairs):.0f} %). "
          f"Differences are {b} minus {a}.", ""]
    lines = []
    for d in diffs:
        s = d.describe()
        lines.append([d.metric, str(s["n"])] + [f"{s[k]:.4g}" for k in
                                                 ("mean", "std", "median", "max_abs")])
    md += [_table(["metric", "pairs", "mean", "std", "median", "max abs"], lines), ""]
    show = [d for d in diffs if len(d.diffs)]
    if show:
        cols = min(4, len(show))
        nrows = -(-len(show) // cols)
        fig, axes = plt.subplots(nrows, cols, figsize=(2.6 * cols, 2.3 * nrows), squeeze=False)
        for ax in axes.flat[len(show):]:
            ax.axis("off")
        for ax, d in zip(axes.flat, show, strict=False):
            # Equal differences (to rounding) get one bin: a range of a few ulp
            # cannot be cut into five.
            lo, hi = float(d.diffs.min()), float(d.diffs.max())
            pad = 0.0 if hi - lo > 1e-9 * max(1.0, abs(hi)) else 0.5 * max(1e-9, abs(hi))
            ax.hist(d.diffs, bins=min(20, max(5, len(d.diffs) // 2)) if pad == 0.0 else 1,
                    range=(lo - pad, hi + pad), color="tab:blue")
            ax.axvline(0.0, color="k", lw=0.8)
            ax.set_title(d.metric, fontsize=7)
            ax.set_xlabel(f"{b} - {a}", fontsize=7)
            ax.tick_params(labelsize=6)
        fig.tight_layout()
        fig.savefig(fig_path, dpi=DPI)
        plt.close(fig)
        md += [f"![{title}]({fig_path.name})", ""]
    return md


def _paired_sections(rows, spec: SweepSpec, out: Path) -> list[str]:
    """One section per two-valued grid key: the backend, an on/off switch, or two named choices."""
    md = []
    for key, vals in spec.grid:
        if len(vals) != 2:
            continue
        if canonical(key) == BACKEND_KEY:
            pairs, (a, b) = backend_pairs(rows, spec.swept_keys)
            title, fig = f"{b} against {a}", "backend_differences.png"
            md += _paired_section(title, pairs, a, b, out / fig)
        elif all(isinstance(v, bool) for v in vals):
            pairs = pairs_over(rows, spec.swept_keys, key, False, True)
            md += _paired_section(f"`{key}` on against off", pairs, "off", "on",
                                  out / f"paired_{_slug(key)}.png")
        elif all(isinstance(v, str) for v in vals):
            a, b = vals
            pairs = pairs_over(rows, spec.swept_keys, key, a, b)
            md += _paired_section(f"`{key}` = {b!r} against {a!r}", pairs, repr(a), repr(b),
                                  out / f"paired_{_slug(key)}.png")
    return md


FIGURE_PATTERNS = ("rates_*.png", "heatmap_*.png", "paired_*.png", "backend_differences.png",
                   "divergence_*.png")


def report_figures(out: Path) -> list[Path]:
    """The figures a report wrote into a sweep's folder."""
    return [p for pattern in FIGURE_PATTERNS for p in Path(out).glob(pattern)]


def write_report(spec: SweepSpec, rows: list[dict], out: Path) -> Path:
    """Write report.md and its PNGs into ``out``.

    Args:
        spec: the sweep.
        rows: its rows (at least one).
        out: the sweep's folder.

    Returns:
        The path of report.md.
    """
    out = Path(out)
    for old in report_figures(out):  # an earlier report's figures may not all be redrawn
        old.unlink(missing_ok=True)
    n = len(rows)
    ok = sum(bool(r.get("success")) for r in rows)
    statuses = Counter(r["status"] for r in rows)
    md = [f"# Sweep `{spec.name}`", "",
          (f"Base scenarios {', '.join(f'`{b}`' for b in spec.base_docs)}; "
           if len(spec.base_docs) > 1 else f"Base scenario `{spec.base.name}`; ") + f"{n} runs; "
          f"{spec.repetitions} repetition(s) per point, seeds {spec.seed}.."
          f"{spec.seed + spec.repetitions - 1}.", "",
          f"**Success** (status completed: no jackknife, divergence, collision, stall or missed "
          "goal): "
          f"{_pct(ok, n)} (95 % Wilson interval).", "",
          "Status: " + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())), ""]
    if spec.fixed:
        md += ["Fixed: " + ", ".join(f"`{k}` = {v}" for k, v in spec.fixed), ""]
    md += planning_report.section(spec, rows, _table)
    for key in spec.swept_keys:
        if key == DRAW_KEY:
            continue  # a draw's seed names a map: no factor to rate
        gs = groups(rows, key, _categorical(spec, key))
        fig = f"rates_{_slug(key)}.png"
        _rate_figure(key, gs, out / fig)
        lines = [[g.label, str(g.n), _pct(g.success, g.n), str(g.jackknife), str(g.collision),
                  str(g.no_lap), str(g.no_outcome),
                  "" if math.isnan(g.mean_max_gamma_deg) else f"{g.mean_max_gamma_deg:.1f}",
                  "" if math.isnan(g.mean_path_error_rms_m)
                  else f"{1000 * g.mean_path_error_rms_m:.1f}"] for g in gs]
        md += [f"## `{key}`", "",
               _table([key, "runs", "success", "jackknife", "collision", "no lap", "no outcome",
                       "mean max abs gamma, deg", "mean path error RMS, mm"], lines), "",
               f"![{key}]({fig})", ""]
    grid_keys = [k for k, _ in spec.grid if canonical(k) != BACKEND_KEY]
    for k1, k2 in itertools.combinations(grid_keys, 2):
        fig = f"heatmap_{_slug(k1)}__{_slug(k2)}.png"
        _heatmap(rows, k1, k2, out / fig)
        md += [f"## Success rate over `{k1}` x `{k2}`", "", f"![heat map]({fig})", ""]
    md += _paired_sections(rows, spec, out)
    if spec.compare_backends:
        md += divergence.sections(spec, rows, out, _table)
    failed_rows = [r for r in rows if failed(r)]
    if failed_rows:
        md += ["## Failed runs", "", _table(["index", "key", "status", "reason"],
                                            [[str(r["index"]), r["key"], r["status"],
                                              str(r["reason"]).replace("|", "/")]
                                             for r in failed_rows[:50]]), ""]
    path = out / "report.md"
    atomic.write_text(path, "\n".join(md))
    return path
