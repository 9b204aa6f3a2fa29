"""A planned run's plans in its folder (plans.npz), its video's overlay and its figure.

The planner is the loop tests' stand-in (``test_planned_run.straight_planner``):
the first plan lies 0.5 m off the chain, so the run replans once at its second
row, and the two plans differ everywhere.
"""

import dataclasses
import math
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest
import tomli_w

from marv_mujoco import planning
from marv_mujoco import scenario as scn
from marv_mujoco.cli import main
from marv_mujoco.controllers import chain, footprints, maneuver
from marv_mujoco.models import robots
from marv_mujoco.outputs import write_run
from marv_mujoco.plan_file import PLANS_FILE, load_plans, save_plans
from marv_mujoco.planning.problem import Plan
from marv_mujoco.runner import simulate
from marv_mujoco.video import plan_marks as pm
from marv_mujoco.video.frames import frame_specs, hide_path_markers, scene_for
from marv_mujoco.video.options import VideoOptions
from marv_mujoco.video.renderer import Overlay, add_overlay, scene_geoms

from .test_planned_run import Counting, doc, shifted, straight_planner

PLAN_FIELDS = ("s", "direction", "axles", "psi", "poi")


def planned_scenario():
    return scn.parse(doc(run={"duration": 4.0}), "t.toml")


@pytest.fixture(scope="module")
def replanned():
    """A short planned run with two plans (v0 0.5 m off, v1 from row 1 on)."""
    sc = planned_scenario()
    r = simulate(sc, planner=Counting(shifted, straight_planner))
    assert [p.version for p in r.plans] == [0, 1]
    return sc, r


@pytest.fixture(scope="module")
def layout():
    return scene_for(planned_scenario())[1]


def assert_same_plans(got, want):
    assert len(got) == len(want)
    for a, b in zip(got, want, strict=True):
        assert (a.version, a.t, a.row, a.why) == (b.version, b.t, b.row, b.why)
        assert a.plan.planning_time == b.plan.planning_time
        assert a.plan.expansions == b.plan.expansions
        for f in PLAN_FIELDS:
            x, y = getattr(a.plan, f), getattr(b.plan, f)
            assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), f
        assert len(a.plan.segments) == len(b.plan.segments)
        for sa, sb in zip(a.plan.segments, b.plan.segments, strict=True):
            assert (sa.direction, sa.kind) == (sb.direction, sb.kind)
            assert np.array_equal(sa.points, sb.points)
        assert a.plan.length == b.plan.length and a.plan.cusps == b.plan.cusps


def curved_plan(length=3.0, n_trailers=2, turn=1.0):
    """A plan with segments of both directions and headings that turn (its arrays only)."""
    s = np.arange(0.0, length + 1e-9, 0.02)
    psi = np.linspace(0.0, turn, len(s))[:, None] + np.linspace(0.0, 0.3, n_trailers + 1)
    axles = np.stack([np.column_stack([s - 0.5 * i, 0.2 * s * i]) for i in range(n_trailers + 1)],
                     1)
    half = len(s) // 2
    segs = (maneuver.line_segment((0.0, 0.0), (length / 2, 0.0), maneuver.BACKWARD),
            maneuver.line_segment((length / 2, 1.0), (length, 1.0), maneuver.FORWARD))
    direction = np.where(np.arange(len(s)) < half, -1.0, 1.0)
    return Plan(segs, s, direction, axles, psi, axles[:, -1] + 0.1, planning_time=0.5,
                expansions=7)


# --- plans.npz ----------------------------------------------------------------------------

def test_plans_npz_round_trips_bit_for_bit(replanned, tmp_path):
    sc, r = replanned
    write_run(r, sc, tmp_path, plots=False)
    assert_same_plans(load_plans(tmp_path / PLANS_FILE), r.plans)
    # A plan with both directions, a cusp and turning headings, among others.
    rec = dataclasses.replace(r.plans[1], plan=curved_plan(), version=2, why="a stall")
    save_plans(tmp_path / "x.npz", (*r.plans, rec))
    back = load_plans(tmp_path / "x.npz")
    assert_same_plans(back, (*r.plans, rec))
    assert back[2].plan.cusps == 1 and back[2].plan.length == pytest.approx(3.0)
    with np.load(tmp_path / "x.npz") as z:
        assert z["why"].tolist() == [p.why for p in (*r.plans, rec)]
        assert z["length"].tolist() == [p.plan.length for p in (*r.plans, rec)]


def test_an_unplanned_run_leaves_no_stale_plans_npz(replanned, tmp_path):
    sc, r = replanned
    write_run(r, sc, tmp_path, plots=False)
    unplanned = dataclasses.replace(r, plans=())
    write_run(unplanned, sc, tmp_path, plots=False)
    assert not (tmp_path / PLANS_FILE).exists()


# --- the overlay ---------------------------------------------------------------------------

def test_each_frame_draws_the_plan_of_its_log_row(replanned, layout):
    sc, r = replanned
    log = dict(r.log.arrays())
    t = log["t"]
    cut = int(np.searchsorted(t, 2.0))  # a synthetic log: v0 until 2 s, v1 after
    log["plan_version"] = np.where(np.arange(len(t)) < cut, 0.0, 1.0)
    rec = [dataclasses.replace(r.plans[0]), dataclasses.replace(r.plans[1], t=float(t[cut]),
                                                                row=cut)]
    marks = [pm.plan_marks(p.plan, 2) for p in rec]
    assert not np.allclose(marks[0].lines, marks[1].lines)  # the two plans differ
    opts = VideoOptions(width=320, height=180, fps=10.0)
    seen = set()
    for spec in frame_specs(sc, log, opts, layout, rec):
        k = int(np.clip(np.searchsorted(t, spec.t, side="right") - 1, 0, len(t) - 1))
        v = int(log["plan_version"][k])
        seen.add(v)
        assert np.array_equal(spec.overlay.plan.lines, marks[v].lines)
        assert np.array_equal(spec.overlay.plan.outline, marks[v].outline)
        assert f"plan v{v}" in spec.overlay.text
        assert ("replanned at t 2.0 s: " + rec[1].why in spec.overlay.text) == (v == 1)
    assert seen == {0, 1}


def test_no_plans_no_marks(replanned, layout):
    sc, r = replanned
    spec = next(frame_specs(sc, r.log.arrays(), VideoOptions(width=320, height=180), layout))
    assert spec.overlay.plan.geoms == 0 and "plan v" not in spec.overlay.text


def test_footprints_are_the_hull_at_the_plans_samples_every_0_3_m():
    plan = curved_plan(length=5.0)
    m = pm.plan_marks(plan, 2)
    parts = np.asarray(robots.chain_hull(2), float)
    element, rects = parts[:, 0].astype(int), parts[:, 1:]
    want = footprints.rect_corners(plan.axles[m.rows][:, element], plan.psi[m.rows][:, element],
                                   rects)
    assert np.array_equal(m.outline[..., :2], want.reshape(-1, 4, 2))
    assert np.all(m.outline[..., 2] == pm.PLAN_Z)
    ds = np.diff(plan.s[m.rows])
    assert m.rows[0] == 0 and m.rows[-1] == len(plan.s) - 1
    assert ds.max() <= pm.FOOTPRINT_SPACING + 0.02 and ds.min() >= 0.2
    # The path: each segment's own points, in order, and no line across the cusp.
    for seg, fwd in zip(plan.segments, (False, True), strict=True):
        mine = m.lines[m.forward == fwd]
        assert np.array_equal(mine[0, 0, :2], seg.points[0])
        assert np.array_equal(mine[-1, 1, :2], seg.points[-1])
        assert np.array_equal(mine[1:, 0], mine[:-1, 1])


@pytest.mark.parametrize("n_trailers", [0, 2, 4])
def test_a_long_plans_marks_stay_within_the_budget(n_trailers):
    m = pm.plan_marks(curved_plan(length=200.0, n_trailers=n_trailers, turn=20.0), n_trailers)
    assert 0 < m.geoms <= pm.PLAN_GEOMS
    assert len(m.lines) <= pm.PATH_GEOMS and len(m.outline) <= pm.FOOTPRINT_GEOMS
    assert np.all(np.diff(m.rows) > 0)


def test_each_outline_is_drawn_as_the_wire_box_through_its_corners():
    marks = pm.plan_marks(curved_plan(length=1.0), 2)
    assert len(marks.boxes[0]) == len(marks.outline)
    for corners, pos, size, mat in zip(marks.outline, *marks.boxes, strict=True):
        mat = mat.reshape(3, 3)
        local = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]) * size
        assert np.allclose(pos + local @ mat.T, corners, atol=1e-12)
        assert np.allclose(mat.T @ mat, np.eye(3)) and np.linalg.det(mat) > 0


def test_the_scene_holds_the_robot_a_long_plan_and_the_trails():
    sc = planned_scenario()
    model, _ = scene_for(sc)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    scn_ = mujoco.MjvScene(model, maxgeom=scene_geoms(model))
    mujoco.mjv_updateScene(model, data, mujoco.MjvOption(), mujoco.MjvPerturb(),
                           mujoco.MjvCamera(), mujoco.mjtCatBit.mjCAT_ALL, scn_)
    own = scn_.ngeom
    marks = pm.plan_marks(curved_plan(length=200.0, turn=20.0), 2)
    trail = np.column_stack([np.linspace(0, 5, 51), np.zeros(51), np.full(51, 0.01)])
    tracks = np.tile([1.0, 1.0, 0.2, 1.0], (40, 1))
    add_overlay(scn_, Overlay(np.zeros(2), trail, trail + 1.0, "", tracks=tracks, plan=marks))
    drawn = marks.geoms + 1 + 2 * 50 + len(tracks)  # nothing dropped
    assert scn_.ngeom == own + drawn < scn_.maxgeom


def test_a_planned_runs_static_path_dashes_are_hidden():
    model, _ = scene_for(planned_scenario())
    dashes = [i for i in range(model.ngeom) if model.geom(i).name.startswith("path_")]
    assert dashes and hide_path_markers(model) == len(dashes)
    assert not mujoco.MjvOption().geomgroup[model.geom_group[dashes]].any()


# --- render of a saved run, and the figure -------------------------------------------------

def test_render_of_a_saved_planned_run_draws_its_plans(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(planning, "plan", Counting(shifted, straight_planner))
    path = tmp_path / "p.toml"
    path.write_text(tomli_w.dumps(doc(run={"duration": 3.0})))
    out = tmp_path / "out"
    assert main(["run", str(path), "--quiet", "--no-plots", "--out", str(out)]) == 1  # short
    got = {}

    def fake_write_video(sc, log, video, opts, software, progress=True, plans=()):
        got.update(sc=sc, plans=plans)
        return {"frames": 0, "fps": 0.0}

    import marv_mujoco.cli as cli
    import marv_mujoco.video.writer as writer
    monkeypatch.setattr(writer, "write_video", fake_write_video)
    monkeypatch.setattr(cli, "_select_gl", lambda: SimpleNamespace(software=True, name="x",
                                                                   renderer="y"))
    assert main(["render", str(out / "trajectory.npz")]) == 0
    saved = load_plans(out / PLANS_FILE)
    assert [p.version for p in got["plans"]] == [0, 1]
    assert_same_plans(got["plans"], saved)
    last = saved[-1].plan.maneuver.polyline()
    assert np.array_equal(got["sc"].path_geometry.polyline(), last)
    stand_in = scn.load(str(out / "scenario.toml")).path_geometry.polyline()
    assert not np.array_equal(stand_in, last)
    # Without plans.npz (a run saved before it was written): the stand-in, and a warning.
    (out / PLANS_FILE).unlink()
    assert main(["render", str(out / "trajectory.npz"), "--force"]) == 0
    assert got["plans"] == () and np.array_equal(got["sc"].path_geometry.polyline(), stand_in)
    assert "plans.npz not found" in capsys.readouterr().err


def test_figure_draws_every_plan_earlier_ones_faded(replanned):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from marv_mujoco import plots
    _, r = replanned
    plans = [p.plan for p in r.plans]
    fig, ax = plt.subplots()
    plots._plans(ax, plans)
    lines = ax.get_lines()
    assert len(lines) == sum(len(p.segments) for p in plans)
    for line, (v, seg) in zip(lines, [(v, s) for v, p in enumerate(plans) for s in p.segments],
                              strict=True):
        assert np.array_equal(line.get_xydata(), seg.points)
        assert (line.get_alpha() or 1.0) == (1.0 if v == len(plans) - 1 else 0.35)
    plt.close(fig)


def test_hull_outline_uses_chain_headings():
    # The footprint follows each element's own heading (a turned trailer turns its box).
    plan = curved_plan(length=1.0)
    m = pm.plan_marks(plan, 2)
    hull = chain.Hull(robots.chain_hull(2))
    first = m.outline[: len(hull.rect), :, :2]
    edge = first[:, 1] - first[:, 0]  # rear-right to front-right: along the heading
    heading = np.arctan2(edge[:, 1], edge[:, 0])
    assert np.allclose(np.remainder(heading - plan.psi[0][hull.element] + math.pi, 2 * math.pi),
                       math.pi)


def test_the_docs_list_every_key_of_plans_npz(replanned):
    from pathlib import Path

    from marv_mujoco.plan_file import plan_arrays
    text = (Path(__file__).resolve().parents[1] / "docs" / "outputs.md").read_text()
    section = text.split("## `plans.npz`", 1)[1].split("\n## ", 1)[0]
    documented = {line.split("`")[1] for line in section.splitlines() if line.startswith("| `")}
    assert documented == set(plan_arrays(replanned[1].plans))


@pytest.mark.slow
def test_a_rendered_frame_holds_the_plan_and_drops_no_geom(replanned):
    from marv_mujoco.video.frames import open_renderer
    sc, r = replanned
    log = r.log.arrays()
    opts = VideoOptions(width=320, height=180, fps=2.0, camera="overview")
    frames = {}
    for plans in ((), r.plans):
        rend, layout = open_renderer(sc, opts, True, plans)
        try:
            spec = list(frame_specs(sc, log, opts, layout, plans))[-1]
            frames[len(plans)] = rend.render(spec.qpos, spec.view, spec.overlay).copy()
            drawn = spec.overlay.plan.geoms
            assert rend.scn.ngeom < rend.scn.maxgeom
            m = rend.model
            dashes = {i for i in range(m.ngeom) if m.geom(i).name.startswith("path_")}
            shown = {int(g.objid) for g in rend.scn.geoms[:rend.scn.ngeom]
                     if g.objtype == mujoco.mjtObj.mjOBJ_GEOM} & dashes
            assert bool(shown) == (not plans)  # the static dashes only without plans
        finally:
            rend.close()
    assert drawn > 0
    # The plan's lines change the frame (the stand-in's dashes are hidden).
    assert np.count_nonzero(np.any(frames[0] != frames[2], axis=-1)) > 200
