"""Expand a sweep into jobs: one resolved scenario document and seed each.

A job is keyed by a hash of its resolved scenario (which includes its seed),
so a rerun recognises the runs it has already finished even when the sweep
file was reordered or extended.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from marv_mujoco import scenario as scn
from marv_mujoco.controllers.params import MarvGeometry

from . import mapdraw
from .spec import BASE_KEY, N_TRAILERS_KEY, PAYLOAD_KEY, Distribution, SweepSpec, canonical


@dataclass(frozen=True)
class Job:
    """One run of a sweep.

    Attributes:
        index: position in the sweep (rows of results.csv are sorted by it).
        key: 16 hex digits of the SHA-256 of the resolved scenario and seed.
        values: (dotted key, value) of each swept key, in the sweep's order.
        seed: run.seed of this run.
        doc: the scenario document to run (None when it is invalid).
        invalid: why the scenario cannot run (empty when valid).
    """

    index: int
    key: str
    values: tuple[tuple[str, Any], ...]
    seed: int
    doc: dict | None
    invalid: str = ""


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _resize(doc: dict, n: int) -> None:
    marv = doc.setdefault("marv", {})
    default = MarvGeometry()
    for k in ("hitch_offsets", "trailer_lengths"):
        vals = list(marv.get(k, getattr(default, k)))
        marv[k] = (vals + [vals[-1]] * n)[:n]
    # One [[trailers]] load per trailer, the last one repeated, as the geometry.
    loads = doc.get("trailers")
    if isinstance(loads, list) and loads:
        doc["trailers"] = [copy.deepcopy(t) for t in (loads + [loads[-1]] * n)[:n]]
    init = doc.get("initial", {})
    for k in ("gamma", "gamma_deg"):
        if init.get(k):
            init[k] = (list(init[k]) + [0.0] * n)[:n]


def apply(doc: dict, key: str, value: Any) -> None:
    """Set one dotted key in a scenario document, in place.

    Args:
        doc: parsed scenario TOML.
        key: a dotted path validated by ``spec.key_type``.
        value: its new value.
    """
    if key == N_TRAILERS_KEY:
        _resize(doc, int(value))
        return
    if key == PAYLOAD_KEY:
        n = len(doc.get("marv", {}).get("hitch_offsets", MarvGeometry().hitch_offsets))
        loads = list(doc.get("trailers", []))
        loads = (loads + [{}] * n)[:n]
        doc["trailers"] = [{**t, "payload_mass": float(value)} for t in loads]
        return
    scn.set_key(doc, canonical(key), value)


def draw(dist: Distribution, rng: np.random.Generator) -> Any:
    """One value of a [random] distribution (plain Python types, for TOML and CSV)."""
    if dist.kind == "uniform":
        return float(rng.uniform(*dist.args))
    if dist.kind == "normal":
        return float(rng.normal(*dist.args))
    if dist.kind == "integers":
        return int(rng.integers(dist.args[0], dist.args[1] + 1))
    return dist.args[int(rng.integers(len(dist.args)))]


def scenario_key(doc_resolved: dict, seed: int) -> str:
    """16 hex digits identifying a resolved scenario and seed."""
    text = json.dumps({"scenario": doc_resolved, "seed": seed}, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def expand(spec: SweepSpec) -> list[Job]:
    """All jobs of a sweep, in a deterministic order.

    Order: grid points (last key fastest), then random samples, then repetitions.
    Random samples are drawn once, from ``seed``, so every grid point sees the
    same samples (paired comparisons).

    Args:
        spec: the sweep.

    Returns:
        The jobs; invalid combinations (e.g. an obstacle drawn onto the start
        pose) are kept as jobs with ``invalid`` set, so they appear as rows.
    """
    rng = np.random.default_rng(spec.seed)
    samples = [tuple((k, draw(d, rng)) for k, d in spec.random) for _ in range(spec.samples)]
    grid_points = list(itertools.product(*[[(k, v) for v in vals] for k, vals in spec.grid]))
    jobs, cache = [], mapdraw.Cache()
    for point, sample, rep in itertools.product(grid_points, samples or [()],
                                                range(spec.repetitions)):
        values = tuple(point) + tuple(sample)
        seed = spec.seed + rep
        base = dict(values).get(BASE_KEY)
        doc = copy.deepcopy(spec.base_doc if base is None else spec.base_docs[base])
        ordered = sorted([kv for kv in (*spec.fixed, *values) if kv[0] != BASE_KEY],
                         key=lambda kv: kv[0] != N_TRAILERS_KEY)
        for k, v in ordered:
            if k not in mapdraw.MAP_KEYS:
                apply(doc, k, v)
        # A height map named in the sweep file is relative to it (a base's, to the base).
        scn.anchor_files(doc, Path(spec.source).parent)
        doc.setdefault("run", {})["seed"] = seed
        index = len(jobs)
        drawn = {k: v for k, v in ordered if k in mapdraw.MAP_KEYS}
        try:
            if drawn:  # last: the draw depends on the chain and the planner as set
                mapdraw.apply_map(doc, drawn, cache, f"{spec.source} (run {index})")
            sc = scn.parse(doc, f"{spec.source} (run {index})")
        except scn.ScenarioError as exc:
            jobs.append(Job(index, scenario_key(doc, seed), values, seed, None, str(exc)))
            continue
        jobs.append(Job(index, scenario_key(scn.to_dict(sc), seed), values, seed, doc))
    return jobs
