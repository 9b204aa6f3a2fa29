"""Sweep statistics and report: Wilson intervals, grouping, outcome rules, paired differences."""

import math
import textwrap

import numpy as np
import pytest

from marv_mujoco.metrics import scalars
from marv_mujoco.sweep import load
from marv_mujoco.sweep.execute import outcome
from marv_mujoco.sweep.report import write_report
from marv_mujoco.sweep.stats import backend_pairs, groups, paired_differences, wilson


@pytest.mark.parametrize(("k", "n", "lo", "hi"), [
    (0, 10, 0.0, 0.27753), (10, 10, 0.72247, 1.0), (5, 10, 0.23659, 0.76341),
    (1, 20, 0.00889, 0.23611)])
def test_wilson_interval_matches_the_closed_form(k, n, lo, hi):
    a, b = wilson(k, n)
    assert a == pytest.approx(lo, abs=1e-4) and b == pytest.approx(hi, abs=1e-4)


def test_wilson_interval_covers_the_true_rate_about_95_percent():
    rng = np.random.default_rng(1)
    p, n = 0.3, 40
    hits = 0
    for _ in range(2000):
        lo, hi = wilson(int(rng.binomial(n, p)), n)
        hits += lo <= p <= hi
    assert 0.93 < hits / 2000 < 0.97


def row(i, **kw):
    base = {"index": i, "key": f"k{i}", "seed": 0, "status": "completed", "success": True,
            "collision": False, "lap_completed": True, "max_abs_gamma_deg": 50.0,
            "path_error_rms_m": 0.01}
    return {**base, **kw}


def test_groups_by_value_and_by_quantile_bin():
    rows = [row(i, a=v, success=v > 1) for i, v in enumerate([1, 1, 2, 2, 2, 3])]
    gs = groups(rows, "a", categorical=True)
    assert [(g.label, g.n, g.success) for g in gs] == [("1", 2, 0), ("2", 3, 3), ("3", 1, 1)]
    rows = [row(i, x=float(i)) for i in range(20)]
    gs = groups(rows, "x", categorical=False, bins=4)
    assert [g.n for g in gs] == [5, 5, 5, 5] and sum(g.n for g in gs) == 20


SUMMARY = {"status": "completed", "reason": "", "max_abs_gamma_deg": [40.0, 70.0],
           "jackknife": False, "formation_shape_error_rms": {"rho_m": 0.1, "alpha_deg": 1.0,
                                                             "beta_deg": 0.2},
           "min_poi_obstacle_center_distance_m": [0.5, 0.6], "laps": 1.02,
           "min_chain_obstacle_distance_m": 0.25, "path_error_rms_m": 0.02}


def test_flatten_spreads_lists_into_columns():
    f = scalars(SUMMARY)
    assert f["max_abs_gamma_deg"] == 70.0 and f["max_abs_gamma_2_deg"] == 70.0
    assert f["shape_rms_rho_m"] == 0.1 and f["min_poi_obstacle_2_center_distance_m"] == 0.6
    assert "reason" not in f and "status" not in f


@pytest.mark.parametrize(("status", "change", "success", "collision", "lap"), [
    ("completed", {}, True, False, True),
    ("completed", {"laps": 0.98}, True, False, False),  # success is the status alone
    ("collision", {}, False, True, True),
    ("stalled", {"collisions": 2, "reason": "stalled: ...; earlier, collision: ..."},
     False, True, True),
    ("jackknife", {"reason": "jackknife: ...; earlier, collision: a touched 0"},
     False, True, True),
    ("jackknife", {}, False, False, True),
])
def test_success_rules(status, change, success, collision, lap):
    o = outcome({**SUMMARY, **change}, status, closed_path=True)
    assert o == {"success": success, "collision": collision, "lap_completed": lap}


def test_backend_pairs_match_sample_and_seed():
    rows = []
    for i, (b, x, seed) in enumerate([("kinematic", 1.0, 0), ("mujoco", 1.0, 0),
                                      ("kinematic", 2.0, 0), ("mujoco", 2.0, 1)]):
        rows.append(row(i, **{"run.backend": b, "x": x, "seed": seed,
                              "max_abs_gamma_deg": 50.0 + i}))
    pairs, names = backend_pairs(rows, ("run.backend", "x"))
    assert names == ("kinematic", "mujoco") and len(pairs) == 1
    d = {p.metric: p for p in paired_differences(pairs)}["max_abs_gamma_deg"]
    assert d.diffs.tolist() == [1.0] and d.describe()["max_abs"] == 1.0


def grid_spec(tmp_path, grid: str):
    """A sweep of paper-circle over the given [grid] lines."""
    sweep = tmp_path / "grid.toml"
    sweep.write_text('[sweep]\nbase = "paper-circle"\n[grid]\n' + textwrap.dedent(grid))
    return load(sweep)


def test_report_rates_agree_with_rows_and_heat_map_is_written(tmp_path):
    spec = grid_spec(tmp_path, """
        "control.path_speed" = [-0.1, -0.2]
        "ablation.avoidance" = [true, false]
    """)
    rows = []
    for i, (v, a) in enumerate([(-0.1, True), (-0.1, False), (-0.2, True), (-0.2, False)] * 3):
        rows.append(row(i, **{"control.path_speed": v, "ablation.avoidance": a, "success": a}))
    md = write_report(spec, rows, tmp_path).read_text()
    assert "| true | 6 | 100 % [61, 100]" in md and "| false | 6 | 0 % [0, 39]" in md
    assert (tmp_path / "heatmap_control_path_speed__ablation_avoidance.png").stat().st_size > 5000
    assert (tmp_path / "rates_control_path_speed.png").is_file()
    assert math.isclose(sum(r["success"] for r in rows) / len(rows), 0.5)
    assert ("**Success** (status completed: no jackknife, divergence, collision, stall or "
            "missed goal): 50 %") in md


def _row(key, index, **more):
    return {"index": index, "key": key, "seed": 0, "status": "completed", "reason": "ran",
            "wall_time_s": 0.5, "lap_completed": True, "collision": False, "success": True,
            **more}


def test_journal_skips_a_torn_line_and_keeps_later_rows(tmp_path):
    from marv_mujoco.sweep.results import Journal

    j = Journal(tmp_path / "j.jsonl")
    j.append(_row("a", 0))
    with open(j.path, "a") as f:
        f.write('{"key": "b", "ind')  # killed mid-write
    assert set(j.load()) == {"a"}
    j.append(_row("c", 2))
    assert set(j.load()) == {"a", "c"}


@pytest.mark.parametrize("line", [
    b'{"key": "x"}', b'{"key": "x", "index": 1, "seed": 0, "status": "completed"}',
    b'{"key": "x", "index": 1, "seed": 0, "status": "warp", "reason": "", "wall_time_s": 1}',
    b'{"key": "x", "index": 1, "seed": 0, "status": "interrupted", "reason": "",'
    b' "wall_time_s": 1}',
    b'\xff\xfe{"key": "x"}', b"[" * 5000 + b"]" * 5000, b"not json at all", b"[1, 2]"])
def test_resume_trusts_only_complete_rows(tmp_path, line):
    """A journal line that is not a whole finished row does not count as done."""
    from marv_mujoco.sweep.results import Journal

    j = Journal(tmp_path / "j.jsonl")
    j.append(_row("a", 0))
    with open(j.path, "ab") as f:
        f.write(line + b"\n")
    assert set(j.load()) == {"a"}


def test_journal_keeps_infinite_metrics_as_json_and_back(tmp_path):
    from marv_mujoco.sweep.results import Journal

    j = Journal(tmp_path / "j.jsonl")
    j.append(_row("a", 0, min_poi_obstacle_distance_m=float("inf")))
    assert b"Infinity" not in j.path.read_bytes()
    assert j.load()["a"]["min_poi_obstacle_distance_m"] == float("inf")


def test_a_journal_that_is_a_folder_is_a_clear_error(tmp_path):
    from marv_mujoco.sweep import SweepError
    from marv_mujoco.sweep.results import Journal

    (tmp_path / "j.jsonl").mkdir()
    with pytest.raises(SweepError, match="not a regular file"):
        Journal(tmp_path / "j.jsonl").load()


def test_a_two_choice_grid_key_gets_a_paired_section(tmp_path):
    """Two string values ("poi", "all") are paired by sample and seed like an on/off switch."""
    spec = grid_spec(tmp_path, """
        "marv.n_trailers" = [1, 2]
        "avoidance.elements" = ["poi", "all"]
    """)
    rows = [row(i, **{"marv.n_trailers": n, "avoidance.elements": e,
                      "min_hull_obstacle_distance_m": 0.1 * n + (0.05 if e == "all" else 0.0)})
            for i, (n, e) in enumerate([(1, "poi"), (1, "all"), (2, "poi"), (2, "all")])]
    md = write_report(spec, rows, tmp_path).read_text()
    assert "## `avoidance.elements` = 'all' against 'poi'" in md
    assert "2 pairs of runs that differ only here" in md
    line = next(s for s in md.splitlines() if s.startswith("| min_hull_obstacle_distance_m"))
    assert line.split("|")[2:4] == [" 2 ", " 0.05 "]  # pairs, mean of all - poi
    assert (tmp_path / "paired_avoidance_elements.png").is_file()
