"""Sweep statistics on hand-made rows: every count, mean, bin and pair of a group, by value."""

import math
import warnings

import numpy as np
import pytest

from marv_mujoco.sweep.stats import (
    PairedDifference,
    backend_pairs,
    failed,
    groups,
    no_outcome,
    paired_differences,
    pairs_over,
    value_label,
    wilson,
)


def row(i, **kw):
    base = {"index": i, "key": f"k{i}", "seed": 0, "status": "completed", "success": True,
            "collision": False, "lap_completed": True, "max_abs_gamma_deg": 50.0,
            "path_error_rms_m": 0.01, "jackknife": False}
    return {**base, **kw}


ROWS = [
    row(0, a=1),
    row(1, a=1, status="jackknife", success=False, max_abs_gamma_deg=96.0, jackknife=True),
    # A collision that ended the run, and a jackknife seen in the metrics of a run stopped
    # for something else.
    row(2, a=1, status="collision", success=False, collision=True, path_error_rms_m=0.03),
    row(3, a=1, status="stalled", success=False, jackknife=True, lap_completed=False),
    row(4, a=1, status="diverged", success=False, max_abs_gamma_deg=None,
        path_error_rms_m=math.nan, lap_completed=None),
    row(5, a=2, max_abs_gamma_deg=30.0),
]


def test_a_groups_counts_and_means():
    g1, g2 = groups(ROWS, "a", categorical=True)
    assert (g1.label, g1.position, g1.n) == ("1", 1.0, 5)
    assert (g1.success, g1.jackknife, g1.collision, g1.no_lap, g1.no_outcome) == (1, 2, 1, 1, 1)
    # Means over the rows that have a number (None is skipped; NaN is a number and spreads).
    assert g1.mean_max_gamma_deg == pytest.approx((50 + 96 + 50 + 50) / 4)
    assert math.isnan(g1.mean_path_error_rms_m)
    assert (g2.label, g2.position, g2.n, g2.success, g2.no_outcome) == ("2", 2.0, 1, 1, 0)
    assert g2.mean_max_gamma_deg == 30.0 and g2.mean_path_error_rms_m == 0.01


def test_a_group_without_a_metric_has_a_nan_mean_and_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's "mean of empty slice" is not for the user
        (g,) = groups([row(0, a=1, max_abs_gamma_deg=None)], "a", categorical=True)
    assert math.isnan(g.mean_max_gamma_deg)


def test_a_jackknife_counts_from_the_status_or_from_the_metric():
    rows = [row(0, a=1, status="jackknife", success=False), row(1, a=1, status="jackknife")]
    for r in rows:
        del r["jackknife"]
    rows.append(row(2, a=1, jackknife=True))
    (g,) = groups(rows, "a", categorical=True)
    assert g.jackknife == 3


def test_failed_is_the_statuses_verdict_and_unknown_statuses_are_not_failures():
    assert [failed(r) for r in ROWS] == [False, True, True, True, True, False]
    assert [no_outcome(r) for r in ROWS] == [False, False, False, False, True, False]
    for check in (failed, no_outcome):
        assert check({"status": "no such status"}) is False
        assert check({}) is False


def test_categorical_groups_order_numbers_by_value_and_labels_as_text():
    rows = [row(i, a=v) for i, v in enumerate([10, 9, 2.5, 9])]
    assert [(g.label, g.position, g.n) for g in groups(rows, "a", categorical=True)] == \
        [("2.5", 2.5, 1), ("9", 9.0, 2), ("10", 10.0, 1)]
    rows = [row(i, a=v) for i, v in enumerate(["rk4", "euler", "rk4", "Zeta"])]
    assert [(g.label, g.position) for g in groups(rows, "a", categorical=True)] == \
        [("Zeta", 0), ("euler", 1), ("rk4", 2)]  # by text, positions are indices
    rows = [row(i, a=v) for i, v in enumerate([True, False, True])]
    assert [(g.label, g.position, g.n) for g in groups(rows, "a", categorical=True)] == \
        [("false", 0, 1), ("true", 1, 2)]  # booleans are labels, not numbers
    rows = [row(i, a=v) for i, v in enumerate(["b", 10, 9, "a"])]
    assert [g.label for g in groups(rows, "a", categorical=True)] == \
        ["10", "9", "a", "b"]  # mixed kinds: all by text


def test_few_distinct_draws_are_grouped_by_value_many_by_quantile_bin():
    five = [row(i, x=float(i % 5)) for i in range(20)]
    assert [g.label for g in groups(five, "x", categorical=False, bins=5)] == \
        ["0", "1", "2", "3", "4"]
    six = [row(i, x=float(i % 6)) for i in range(24)]
    assert len(groups(six, "x", categorical=False, bins=5)) == 5  # binned
    assert [g.label for g in groups(six, "x", categorical=False)] == \
        [g.label for g in groups(six, "x", categorical=False, bins=5)]  # 5 bins by default


def test_quantile_bins_are_half_open_but_the_last_is_closed():
    rows = [row(i, x=float(i)) for i in range(8)]
    gs = groups(rows, "x", categorical=False, bins=2)
    assert [(g.label, g.position, g.n) for g in gs] == [("[0, 3.5)", 1.75, 4),
                                                        ("[3.5, 7]", 5.25, 4)]
    rows = [row(i, x=v) for i, v in enumerate([0.0, 1.0, 1.0, 1.0, 2.0, 3.0, 4.0])]
    gs = groups(rows, "x", categorical=False, bins=3)
    assert sum(g.n for g in gs) == 7  # a value on an inner edge lands in one bin only
    assert gs[0].n == 1 and gs[0].label.endswith(")")


def test_value_labels():
    assert [value_label(v) for v in (0.123456, 2.0, 3, True, "rk4")] == \
        ["0.1235", "2", "3", "true", "rk4"]


def test_describe_of_paired_differences():
    assert PairedDifference("m", np.array([])).describe()["n"] == 0
    assert all(math.isnan(v) for k, v in PairedDifference("m", np.array([])).describe().items()
               if k != "n")
    one = PairedDifference("m", np.array([-2.0])).describe()
    assert one == {"n": 1, "mean": -2.0, "std": 0.0, "median": -2.0, "max_abs": 2.0}
    two = PairedDifference("m", np.array([1.0, -3.0])).describe()
    assert two == {"n": 2, "mean": -1.0, "std": pytest.approx(math.sqrt(8.0)), "median": -1.0,
                   "max_abs": 3.0}
    three = PairedDifference("m", np.array([1.0, 2.0, 6.0])).describe()
    assert three["std"] == pytest.approx(math.sqrt(((1 - 3) ** 2 + 1 + 9) / 2))


def test_pairs_match_every_other_swept_value_and_the_seed():
    rows = [row(0, k=1, o="p", seed=0), row(1, k=2, o="p", seed=0),
            row(2, k=1, o="q", seed=0), row(3, k=2, o="q", seed=1),
            row(4, k=1, o="p", seed=1), row(5, k=2, o="p", seed=1)]
    pairs = pairs_over(rows, ("k", "o"), "k", 1, 2)
    assert [(a["index"], b["index"]) for a, b in pairs] == [(0, 1), (4, 5)]


def test_backend_pairs_order_and_fallback():
    rows = [row(0, **{"run.backend": "mujoco"}), row(1, **{"run.backend": "kinematic"})]
    pairs, names = backend_pairs(rows, ("run.backend",))
    assert names == ("kinematic", "mujoco") and pairs[0][0]["index"] == 1
    rows = [row(i, **{"run.backend": b}) for i, b in enumerate(["c", "a", "b"])]
    pairs, names = backend_pairs(rows, ("run.backend",))
    assert names == ("a", "b") and [(p[0]["index"], p[1]["index"]) for p in pairs] == [(1, 2)]


def test_paired_differences_skip_pairs_without_two_finite_numbers():
    pairs = [(row(0, path_error_rms_m=0.01), row(1, path_error_rms_m=0.04)),
             (row(2, path_error_rms_m=None), row(3, path_error_rms_m=0.02)),
             (row(4, path_error_rms_m=0.02), row(5, path_error_rms_m=math.inf)),
             (row(6, path_error_rms_m=1), row(7, path_error_rms_m=3))]
    d = {p.metric: p for p in paired_differences(pairs)}["path_error_rms_m"]
    assert d.diffs.dtype == np.float64
    np.testing.assert_allclose(d.diffs, [0.03, 2.0])


def test_wilson_interval_stays_in_the_unit_interval():
    assert wilson(10, 10)[1] == 1.0 and wilson(0, 10)[0] == 0.0
    assert wilson(5, 5)[1] == 1.0  # the closed form rounds to 1 + 2e-16 here
    lo, hi = wilson(1, 1, z=3.0)
    assert 0.0 <= lo < hi <= 1.0
