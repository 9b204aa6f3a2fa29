"""A manoeuvre that stops before its segments' ends keeps its outputs and its status."""

import json

import numpy as np
import pytest

from marv_mujoco import metrics, runner
from marv_mujoco import scenario as scn
from marv_mujoco.cli import main


def one_backward_line(duration):
    doc = {"run": {"name": "short-back", "backend": "kinematic", "duration": duration},
           "control": {"path_speed": 0.15},
           "path": {"kind": "segments",
                    "segments": [{"kind": "line", "direction": "backward",
                                  "start": [3.0, 0.0], "end": [0.0, 0.0]}]}}
    return scn.parse(doc, "test")


def test_a_segment_not_yet_reached_gives_an_empty_segment_summary():
    sc = one_backward_line(5.0)
    res = runner.simulate(sc)
    s = metrics.run_summary(res, sc)
    assert s["segments_reached"] == 0
    assert s["segment_end_times_s"] == [] and s["segment_durations_s"] == []


@pytest.mark.parametrize("args", [["parking", "--duration", "5"],
                                  ["parking", "--duration", "30"]])
def test_cli_writes_a_manoeuvre_stopped_short_of_its_segments(args, tmp_path, capsys):
    out = tmp_path / "o"
    rc = main(["run", *args, "--backend", "kinematic", "--quiet", "--no-plots",
               "--out", str(out)])
    s = json.loads((out / "summary.json").read_text())
    # parking has a goal: ending before the path does misses it (exit 1, files written).
    assert rc == 1 and s["status"] == "missed_goal", s["reason"]
    assert (out / "trajectory.npz").exists()
    reached = s["segments_reached"]
    assert reached == len(s["segment_end_times_s"]) == len(s["segment_durations_s"])
    assert reached == (0 if args[-1] == "5" else 1)
    assert "Traceback" not in capsys.readouterr().err


def test_ctrl_c_before_the_first_segment_ends_exits_130_with_files(tmp_path, monkeypatch,
                                                                   capsys):
    real = runner.Judge.check
    calls = []

    def interrupted(self, *a, **k):  # Ctrl-C lands at the 21st control instant (t = 2 s)
        calls.append(1)
        if len(calls) > 20:
            raise KeyboardInterrupt
        return real(self, *a, **k)

    monkeypatch.setattr(runner.Judge, "check", interrupted)
    out = tmp_path / "o"
    rc = main(["run", "parking", "--backend", "kinematic", "--quiet", "--no-plots",
               "--out", str(out)])
    assert rc == 130
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["segments_reached"] == 0
    assert "Traceback" not in capsys.readouterr().err


def three_legs(middle_end_x, duration=60.0):
    """Forward to x = 3, backward to `middle_end_x`, forward to x = 6."""
    line = [("forward", 0.0, 3.0), ("backward", 3.0, middle_end_x),
            ("forward", middle_end_x, 6.0)]
    doc = {"run": {"name": "three-legs", "backend": "kinematic", "duration": duration},
           "control": {"path_speed": 0.15},
           "path": {"kind": "segments",
                    "segments": [{"kind": "line", "direction": d, "start": [a, 0.0],
                                  "end": [b, 0.0]} for d, a, b in line]}}
    return scn.parse(doc, "test")


def test_a_leg_that_lies_behind_the_element_taking_over_is_not_reached():
    # The 0.5 m backward leg is shorter than the chain: the PoI that takes over at
    # the cusp lies past its end, so the controller switches on at once and the
    # leg is never driven. Its end was passed (path_s jumps over it), not reached.
    sc = three_legs(2.5)
    res = runner.simulate(sc)
    s = metrics.run_summary(res, sc)
    assert s["status"] == "completed"
    assert s["segments_reached"] == 1
    assert s["segment_durations_s"] == s["segment_end_times_s"][:1]
    assert min(s["segment_durations_s"]) > 0


def test_segment_arrivals_need_the_instant_before_on_the_leg_short_of_the_end():
    sc = three_legs(0.5)  # a 2.5 m backward leg, which its PoI drives
    path, tol = sc.path_geometry, sc.controller.cusp.switch_distance
    ends = path.segment_ends  # 3.0, 5.5, 11.0
    # Driven: each end approached from short of it on its own leg.
    s = np.array([0.0, 2.0, 2.995, 4.7, 5.0, 5.495, 7.0, 10.0, ends[2]])
    got = [np.nonzero(h)[0].tolist() for h in metrics.segment_arrivals(path, s, tol, 0.15)]
    assert got == [[2], [5], [8]]
    # Jumped: from the first leg straight past the second leg's end.
    s = np.array([0.0, 2.995, 5.6, 7.0])
    got = [np.nonzero(h)[0].tolist() for h in metrics.segment_arrivals(path, s, tol, 0.15)]
    assert got == [[1], [], []]


def test_segments_behind_a_mid_manoeuvre_start_count_at_the_start():
    # Start 0.6 m into the backward leg (0.1 m before the second segment's end): the
    # forward leg lies behind the run, and the count goes on through the rest.
    sc = three_legs(0.5, duration=5.0)
    doc = dict(sc.raw)
    doc["initial"] = {"path_s": 3.6}
    sc = scn.parse(doc, "test")
    s = np.array([3.6, 4.0, 5.495])
    got = [np.nonzero(h)[0].tolist()
           for h in metrics.segment_arrivals(sc.path_geometry, s, 0.01, 0.15)]
    assert got == [[0], [2], []]


def test_progress_over_a_cusp_jump_longer_than_half_the_path_is_not_a_wrap():
    # A 0.6 m forward leg, then 2.1 m back: at the cusp the PoI takes over 1.69 m
    # into the 2.7 m path, a step longer than half of it. Only a closed path wraps.
    doc = {"run": {"name": "wrap", "backend": "kinematic", "duration": 30.0},
           "control": {"path_speed": 0.15},
           "path": {"kind": "segments",
                    "segments": [{"kind": "line", "direction": "forward", "start": [0.0, 0.0],
                                  "end": [0.6, 0.0]},
                                 {"kind": "line", "direction": "backward", "start": [0.6, 0.0],
                                  "end": [-1.5, 0.0]}]}}
    sc = scn.parse(doc, "test")
    res = runner.simulate(sc)
    a = res.log.arrays()
    assert res.status.value == "completed" and np.diff(a["path_s"]).max() > 1.35
    s = metrics.run_summary(res, sc, a)
    assert s["path_progress_m"] == pytest.approx(a["path_s"][-1] - a["path_s"][0])
    assert s["path_progress_m"] == pytest.approx(sc.path_geometry.length)


def four_segments():
    """Forward to x = 3, backward to 0.5, forward to 4, forward on to 6: leg 2 has two."""
    line = [("forward", 0.0, 3.0), ("backward", 3.0, 0.5), ("forward", 0.5, 4.0),
            ("forward", 4.0, 6.0)]
    doc = {"run": {"name": "four-segments", "backend": "kinematic", "duration": 60.0},
           "control": {"path_speed": 0.15},
           "path": {"kind": "segments",
                    "segments": [{"kind": "line", "direction": d, "start": [a, 0.0],
                                  "end": [b, 0.0]} for d, a, b in line]}}
    return scn.parse(doc, "test").path_geometry


def test_a_segment_of_the_third_leg_is_reached_only_from_that_leg():
    path = four_segments()
    assert path.segment_ends.tolist() == [3.0, 5.5, 9.0, 11.0]
    assert [leg.start for leg in path.legs] == [0.0, 3.0, 5.5]
    # From 4.0 (on the backward leg, before the third leg starts at 5.5) to 9.0:
    # the second segment's end is driven to, the third's only passed over.
    s = np.array([0.0, 4.0, 9.0])
    hits = metrics.segment_arrivals(path, s, 0.01, 0.15)
    assert [np.nonzero(h)[0].tolist() for h in hits] == [[1], [2], [], []]
    assert all(h.dtype == bool and h.shape == s.shape for h in hits)
    # From 6.0, on the third leg, the same end is reached.
    s = np.array([0.0, 4.0, 6.0, 9.0])
    got = [np.nonzero(h)[0].tolist() for h in metrics.segment_arrivals(path, s, 0.01, 0.15)]
    assert got == [[1], [2], [3], []]


def test_a_segment_end_is_reached_at_exactly_its_tolerance():
    path = four_segments()
    s = np.array([0.0, 2.75])  # 3.0 - 0.25, exact in binary
    assert np.nonzero(metrics.segment_arrivals(path, s, 0.25, 0.15)[0])[0].tolist() == [1]
    s = np.array([0.0, np.nextafter(2.75, 0.0)])
    assert not metrics.segment_arrivals(path, s, 0.25, 0.15)[0].any()
