"""A manoeuvre that stops before its segments' ends keeps its outputs and its status."""

import json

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
