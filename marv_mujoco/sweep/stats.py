"""Statistics of sweep rows: rates with confidence intervals, groups, paired differences."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from marv_mujoco.metrics import PAIRED_KEYS
from marv_mujoco.status import RunStatus

from .spec import BACKEND_KEY, canonical


def _status(row: dict) -> RunStatus | None:
    try:
        return RunStatus(row.get("status"))
    except ValueError:
        return None


def failed(row: dict) -> bool:
    """The row's run failed (``RunStatus.failed``: any status but completed and interrupted)."""
    status = _status(row)
    return status is not None and status.failed


def no_outcome(row: dict) -> bool:
    """The row's run gave no outcome to judge (``RunStatus.no_outcome``)."""
    status = _status(row)
    return status is not None and status.no_outcome


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default).

    Args:
        successes: count.
        n: trials (> 0).
        z: normal quantile.

    Returns:
        (low, high), within [0, 1].
    """
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class Group:
    """The rows sharing one value (or bin) of a swept key.

    Attributes:
        label: the value, or the bin as [lo, hi).
        position: x position for plots (the value, or the bin centre; index if categorical).
        n: rows.
        success, jackknife, collision, no_lap: counts.
        no_outcome: rows whose run gave no outcome (invalid, error, diverged).
        mean_max_gamma_deg, mean_path_error_rms_m: over rows that have them (nan if none).
    """

    label: str
    position: float
    n: int
    success: int
    jackknife: int
    collision: int
    no_lap: int
    no_outcome: int
    mean_max_gamma_deg: float
    mean_path_error_rms_m: float


def _mean(rows: list[dict], key: str) -> float:
    vals = [r[key] for r in rows if isinstance(r.get(key), (int, float))]
    return float(np.mean(vals)) if vals else math.nan


def _group(label: str, pos: float, rows: list[dict]) -> Group:
    return Group(label, pos, len(rows), sum(bool(r.get("success")) for r in rows),
                 sum(r.get("status") == RunStatus.JACKKNIFE.value or bool(r.get("jackknife"))
                     for r in rows),
                 sum(bool(r.get("collision")) for r in rows),
                 sum(r.get("lap_completed") is False for r in rows),
                 sum(no_outcome(r) for r in rows),
                 _mean(rows, "max_abs_gamma_deg"), _mean(rows, "path_error_rms_m"))


def value_label(v: Any) -> str:
    """How a swept value is printed in tables and figures."""
    return f"{v:.4g}" if isinstance(v, float) else str(v).lower() if isinstance(v, bool) else str(v)


def groups(rows: list[dict], key: str, categorical: bool, bins: int = 5) -> list[Group]:
    """Rows grouped by one swept key: by value, or by quantile bin for continuous draws.

    Args:
        rows: sweep rows.
        key: the swept key.
        categorical: group by exact value (grid keys, choices).
        bins: number of quantile bins otherwise.

    Returns:
        Groups in ascending order of value.
    """
    vals = [r[key] for r in rows]
    if categorical or len(set(map(repr, vals))) <= bins:
        uniq: dict[str, Any] = {}
        for v in vals:
            uniq.setdefault(repr(v), v)
        items = list(uniq.values())
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in items)
        items.sort(key=(lambda v: v) if numeric else str)
        return [_group(value_label(v), float(v) if numeric else i,
                       [r for r in rows if repr(r[key]) == repr(v)])
                for i, v in enumerate(items)]
    x = np.asarray(vals, float)
    edges = np.unique(np.quantile(x, np.linspace(0, 1, bins + 1)))
    out = []
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        last = i == len(edges) - 2
        sel = [r for r, v in zip(rows, x, strict=True) if lo <= v < hi or (last and v == hi)]
        if sel:
            out.append(_group(f"[{lo:.3g}, {hi:.3g}{']' if last else ')'}", 0.5 * (lo + hi), sel))
    return out


@dataclass(frozen=True)
class PairedDifference:
    """A metric's difference between two backends over the runs paired by sample and seed.

    Attributes:
        metric: column name.
        diffs: (P,) values of b minus a, for pairs where both are finite.
    """

    metric: str
    diffs: np.ndarray

    def describe(self) -> dict[str, float]:
        """Mean, standard deviation, median and largest absolute difference."""
        d = self.diffs
        if not len(d):
            return {"n": 0, "mean": math.nan, "std": math.nan, "median": math.nan,
                    "max_abs": math.nan}
        return {"n": len(d), "mean": float(d.mean()), "std": float(d.std(ddof=1))
                if len(d) > 1 else 0.0, "median": float(np.median(d)),
                "max_abs": float(np.abs(d).max())}


def pairs_over(rows: list[dict], swept: tuple[str, ...], key: str, a: Any, b: Any
               ) -> list[tuple[dict, dict]]:
    """Rows that differ only in ``key`` (value a vs b), paired by every other swept value and seed.

    Args:
        rows: sweep rows.
        swept: the swept keys.
        key: the key whose effect is wanted.
        a: its reference value.
        b: the value compared with it.

    Returns:
        (row with a, row with b) pairs.
    """
    others = [k for k in swept if k != key]
    by: dict[tuple, dict[str, dict]] = {}
    for r in rows:
        ident = (tuple(repr(r[k]) for k in others), r["seed"])
        by.setdefault(ident, {})[repr(r[key])] = r
    return [(d[repr(a)], d[repr(b)]) for d in by.values() if repr(a) in d and repr(b) in d]


def backend_pairs(rows: list[dict], swept: tuple[str, ...]) -> tuple[list[tuple[dict, dict]],
                                                                      tuple[str, str]]:
    """Rows that differ only in the backend, as (kinematic, mujoco) pairs.

    Args:
        rows: sweep rows.
        swept: the swept keys (one of them a backend key).

    Returns:
        The pairs and the two backend names (a, b).
    """
    bkey = next(k for k in swept if canonical(k) == BACKEND_KEY)
    names = sorted({r[bkey] for r in rows})
    a, b = tuple(names[:2])  # sorted: kinematic before mujoco
    return pairs_over(rows, swept, bkey, a, b), (a, b)


def paired_differences(pairs: list[tuple[dict, dict]]) -> list[PairedDifference]:
    """Differences b - a of each of metrics.PAIRED_KEYS, over pairs where both are finite."""
    out = []
    for m in PAIRED_KEYS:
        d = [pb[m] - pa[m] for pa, pb in pairs
             if isinstance(pa.get(m), (int, float)) and isinstance(pb.get(m), (int, float))
             and math.isfinite(pa[m]) and math.isfinite(pb[m])]
        out.append(PairedDifference(m, np.asarray(d, float)))
    return out
