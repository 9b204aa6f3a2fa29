"""The sweep's records: an append-only journal (for resume) and results.csv.

The journal holds one JSON line per finished run, flushed and fsynced before
the next is written, so a killed sweep loses at most the runs in flight. A
torn last line is ignored on reading.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any

from marv_mujoco import jsonio
from marv_mujoco.jsonio import json_text
from marv_mujoco.status import RunStatus

from .spec import SweepError

HEAD = ("index", "key")
TAIL = ("lap_completed", "collision", "success", "status", "reason", "wall_time_s")


# What every row has; a run that produced an outcome has OUTCOME too.
REQUIRED = {"index": int, "key": str, "seed": int, "status": str, "reason": str,
            "wall_time_s": (int, float)}
OUTCOME = ("lap_completed", "collision", "success")


def is_complete(row: Any) -> bool:
    """Whether a journal line is a whole row of a finished run (resume trusts only these)."""
    if not isinstance(row, dict):
        return False
    for k, kind in REQUIRED.items():
        if not isinstance(row.get(k), kind) or isinstance(row.get(k), bool):
            return False
    try:
        status = RunStatus(row["status"])
    except ValueError:
        return False
    if status is RunStatus.INTERRUPTED:
        return False
    return status.no_outcome or all(isinstance(row.get(k), bool) for k in OUTCOME)


class Journal:
    """Finished rows, one JSON line each, keyed by the job's key."""

    def __init__(self, path: Path):
        self.path = Path(path)

    def load(self) -> dict[str, dict]:
        """Rows already finished, by key.

        A torn, undecodable, foreign or incomplete line is skipped: its run is
        done again.

        Raises:
            SweepError: the journal is not a regular file, or cannot be read.
        """
        rows: dict[str, dict] = {}
        if not self.path.exists() and not self.path.is_symlink():
            return rows
        if not self.path.is_file():
            raise SweepError(f"{self.path}: the sweep's journal is not a regular file; "
                             "move it away to start the sweep afresh")
        try:
            data = self.path.read_bytes()
        except OSError as exc:
            raise SweepError(f"{self.path}: cannot read the sweep's journal: "
                             f"{exc.strerror}") from None
        if data and not data.endswith(b"\n"):
            # A torn last line: end it, so the next row starts a line of its own.
            with open(self.path, "ab") as f:
                f.write(b"\n")
        for line in data.splitlines():
            try:
                row = jsonio.loads(line.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
                continue
            if is_complete(row):
                rows[row["key"]] = row
        return rows

    def append(self, row: dict) -> None:
        """Add one finished row durably."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "a") as f:
            f.write(json_text(row, indent=None) + "\n")
            f.flush()
            os.fsync(f.fileno())


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)  # inf, -inf and nan print as such
    if isinstance(v, (list, tuple)):
        return json.dumps(list(v))
    return str(v)


def _metric_order(name: str) -> tuple:
    # max_abs_gamma_10_deg after max_abs_gamma_9_deg: split the digits out.
    parts = name.replace("_deg", "").split("_")
    return tuple((0, int(p)) if p.isdigit() else (1, p) for p in parts), name


def columns(rows: list[dict], swept: tuple[str, ...]) -> list[str]:
    """The CSV header: index, key, swept keys, seed, backend, metrics (sorted), outcome."""
    fixed = set(HEAD) | set(TAIL) | set(swept) | {"seed", "backend"}
    metrics = sorted({k for r in rows for k in r if k not in fixed}, key=_metric_order)
    return [*HEAD, *swept, "seed", "backend", *metrics, *TAIL]


def to_csv(rows: list[dict], swept: tuple[str, ...]) -> str:
    """results.csv text: one row per run, sorted by index; floats exact (repr)."""
    cols = columns(rows, swept)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in sorted(rows, key=lambda r: r["index"]):
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()
