"""results.csv and the journal, byte for byte."""

import json
import math

import pytest

from marv_mujoco.sweep import results
from marv_mujoco.sweep.results import Journal, to_csv
from marv_mujoco.sweep.spec import SweepError

ROWS = [
    {"index": 1, "key": "b", "seed": 7, "backend": "mujoco", "x": 0.25, "status": "jackknife",
     "reason": "gamma_2 = 96 deg", "wall_time_s": 2.5, "lap_completed": False,
     "collision": False, "success": False, "max_abs_gamma_10_deg": math.inf,
     "max_abs_gamma_9_deg": -math.inf, "max_abs_gamma_deg": math.nan, "laps": None,
     "events": [1, 2]},
    {"index": 0, "key": "a", "seed": 7, "backend": "kinematic", "x": 0.1, "status": "completed",
     "reason": "ran, to the end", "wall_time_s": 1, "lap_completed": True, "collision": False,
     "success": True, "max_abs_gamma_10_deg": 1.0, "max_abs_gamma_9_deg": 0.1 + 0.2,
     "max_abs_gamma_deg": 2.0, "laps": 1.5, "events": []},
]

CSV = (
    "index,key,x,seed,backend,events,laps,max_abs_gamma_deg,max_abs_gamma_9_deg,"
    "max_abs_gamma_10_deg,lap_completed,collision,success,status,reason,wall_time_s\n"
    '0,a,0.1,7,kinematic,[],1.5,2.0,0.30000000000000004,1.0,true,false,true,completed,'
    '"ran, to the end",1\n'
    "1,b,0.25,7,mujoco,\"[1, 2]\",,nan,-inf,inf,false,false,false,jackknife,"
    "gamma_2 = 96 deg,2.5\n")


def test_results_csv_is_exact():
    """Sorted by index; swept keys first; metrics in natural order (9 before 10); floats
    exact (repr); booleans lower case; None empty; non-finite spelled out; LF lines."""
    assert to_csv(ROWS, ("x",)) == CSV


def test_columns_put_the_fixed_ones_in_place_once():
    cols = results.columns(ROWS, ("x",))
    assert len(cols) == len(set(cols))
    assert cols[:5] == ["index", "key", "x", "seed", "backend"]
    assert cols[-6:] == list(results.TAIL)


def test_metric_columns_put_numbered_ones_before_words_at_the_same_place():
    names = ["min_poi_obstacle_distance_m", "min_poi_obstacle_10_center_distance_m",
             "min_poi_obstacle_2_center_distance_m", "min_poi"]
    cols = results.columns([dict.fromkeys(names, 0.0)], ())
    assert cols[len(results.HEAD) + 2:-len(results.TAIL)] == [
        "min_poi", "min_poi_obstacle_2_center_distance_m",
        "min_poi_obstacle_10_center_distance_m", "min_poi_obstacle_distance_m"]


def test_append_creates_the_folders_and_load_leaves_a_whole_journal_as_it_is(tmp_path):
    j = Journal(tmp_path / "a" / "b" / "journal.jsonl")
    row = dict(ROWS[1])
    j.append(row)
    before = j.path.read_bytes()
    assert before.endswith(b"\n") and before.count(b"\n") == 1
    assert json.loads(before) == row
    assert j.load() == {"a": row}
    assert j.path.read_bytes() == before


def test_load_of_an_empty_journal_writes_nothing(tmp_path):
    j = Journal(tmp_path / "journal.jsonl")
    j.path.write_bytes(b"")
    assert j.load() == {}
    assert j.path.read_bytes() == b""


def test_an_unreadable_journal_is_a_clear_error(tmp_path, monkeypatch):
    j = Journal(tmp_path / "journal.jsonl")
    j.path.write_bytes(b"")

    def eio(_self):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(type(j.path), "read_bytes", eio)
    with pytest.raises(SweepError, match=r"journal\.jsonl: cannot read the sweep's journal: "
                                         r"Input/output error"):
        j.load()
