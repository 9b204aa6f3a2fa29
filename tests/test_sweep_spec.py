"""Sweep files: validation with clear errors, expansion into jobs, dotted-path overrides."""

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.cli import main
from marv_mujoco.sweep import SweepError, load
from marv_mujoco.sweep.jobs import apply, expand

HEAD = """
[sweep]
base = "paper-circle"
"""


def write(tmp_path, body, name="s.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return p


@pytest.mark.parametrize(("body", "key", "what"), [
    (HEAD + '[grid]\n"control.path_sped" = [-0.1]\n', "grid.control.path_sped", "unknown dotted path"),
    (HEAD + '[grid]\n"nosuchtable.x" = [1.0]\n', "grid.nosuchtable.x", "unknown dotted path"),
    (HEAD + '[grid]\n"obstacles[7].x" = [1.0]\n', "grid.obstacles[7].x", "2 obstacles"),
    (HEAD + '[grid]\n"speed" = [1.0]\n', "grid.speed", "unknown dotted path"),
    (HEAD + '[grid]\n"control.path_speed" = []\n', "grid.control.path_speed", "empty grid"),
    (HEAD + "[grid]\n", "grid", "empty grid"),
    (HEAD + '[grid]\n"control.path_speed" = ["fast"]\n', "grid.control.path_speed", "finite number"),
    (HEAD + '[grid]\n"ablation.avoidance" = [1]\n', "grid.ablation.avoidance", "true or false"),
    (HEAD + '[grid]\n"control.path_speed" = -0.1\n', "grid.control.path_speed", "list of values"),
    (HEAD + '[grid]\n"run.backend" = ["bullet"]\n', "grid.run.backend", "allowed: mujoco, kinematic"),
    (HEAD + '[set]\n"run.stop_on" = ["crash"]\n', "set.run.stop_on", "allowed: collision, stalled"),
    (HEAD + '[grid]\n"avoidance.elements" = ["some"]\n', "grid.avoidance.elements",
     "allowed: poi, all"),
    (HEAD + '[grid]\n"marv.n_trailers" = [0, 2]\n', "grid.marv.n_trailers", "1..8"),
    ('[sweep]\nrepetitions = -2\n', "sweep.repetitions", "must be >= 1"),
    ('[sweep]\nrepetitions = 1.5\n', "sweep.repetitions", "expected an integer"),
    ('[sweep]\nseed = "x"\n', "sweep.seed", "expected an integer"),
    ('[sweep]\nbase = "nowhere.toml"\n', "sweep.base", "no such scenario file"),
    ('[sweep]\nflavour = 1\n', "sweep.flavour", "unknown key"),
    ('[sweeps]\n', "sweeps", "unknown table"),
    (HEAD + 'samples = 3\n[random]\n"marv.n_trailers" = { uniform = [1, 3] }\n',
     "random.marv.n_trailers", "use integers or choice"),
    (HEAD + 'samples = 3\n[random]\n"obstacles[0].x" = { uniform = [2.0, 1.0] }\n',
     "random.obstacles[0].x", "lo < hi"),
    (HEAD + 'samples = 3\n[random]\n"obstacles[0].x" = { beta = [2.0, 1.0] }\n',
     "random.obstacles[0].x", "expected one of"),
    (HEAD + '[random]\n"obstacles[0].x" = { normal = [0.7, 0.1] }\n', "sweep.samples", ">= 1"),
    (HEAD + '[set]\n"control.path_speed" = -0.1\n[grid]\n"control.path_speed" = [-0.2]\n',
     "control.path_speed", "set more than once"),
    (HEAD + '[grid]\n"marv.payload_mass" = [-1.0]\n', "grid.marv.payload_mass", "kg, >= 0"),
    (HEAD + 'compare_backends = 1\n', "sweep.compare_backends", "true or false"),
    (HEAD + 'compare_backends = true\n[grid]\n"backend" = ["mujoco", "kinematic"]\n',
     "backend", "do not sweep the backend"),
])
def test_bad_sweep_file_names_the_key_and_exits_2(tmp_path, capsys, body, key, what):
    p = write(tmp_path, body)
    with pytest.raises(SweepError) as exc:
        load(p)
    assert key in str(exc.value) and what in str(exc.value), str(exc.value)
    assert isinstance(exc.value, scn.ScenarioError)
    assert main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()  # nothing started


def test_grid_times_samples_times_repetitions(tmp_path):
    p = write(tmp_path, HEAD + """
    repetitions = 2
    seed = 5
    samples = 3
    [set]
    "run.duration" = 5.0
    [grid]
    "control.path_speed" = [-0.1, -0.2]
    "ablation.gain_adjustment" = [true, false]
    [random]
    "obstacles[0].x" = { uniform = [0.60, 0.75] }
    "obstacles[1].radius" = { choice = [0.1, 0.15] }
    """)
    spec = load(p)
    jobs = expand(spec)
    assert len(jobs) == 2 * 2 * 3 * 2
    assert [j.index for j in jobs] == list(range(24))
    assert len({j.key for j in jobs}) == 24
    assert {j.seed for j in jobs} == {5, 6}
    # Every grid point sees the same three samples (paired comparisons).
    samples = {}
    for j in jobs:
        point = tuple(v for k, v in j.values[:2])
        samples.setdefault(point, []).append(j.values[2:])
    assert len(samples) == 4 and len({tuple(v) for v in samples.values()}) == 1
    xs = [dict(j.values)["obstacles[0].x"] for j in jobs]
    assert all(0.60 <= x < 0.75 for x in xs) and len(set(xs)) == 3
    # The override reached the resolved scenario.
    j = jobs[7]
    sc = scn.parse(j.doc)
    assert sc.run.duration == 5.0 and sc.run.seed == j.seed
    assert sc.controller.path_speed == dict(j.values)["control.path_speed"]
    assert sc.obstacles[0].x == dict(j.values)["obstacles[0].x"]
    assert sc.controller.ablation.gain_adjustment == dict(j.values)["ablation.gain_adjustment"]
    # Same file, same jobs (the draws are seeded).
    assert [k.key for k in expand(load(p))] == [k.key for k in jobs]


def test_seed_changes_the_draws_but_not_the_grid(tmp_path):
    body = HEAD + 'seed = {}\nsamples = 4\n[random]\n"obstacles[0].x" = {{ normal = [0.7, 0.05] }}\n'
    a = [dict(j.values)["obstacles[0].x"] for j in expand(load(write(tmp_path, body.format(0), "a.toml")))]
    b = [dict(j.values)["obstacles[0].x"] for j in expand(load(write(tmp_path, body.format(1), "b.toml")))]
    assert a != b
    assert a == list(np.random.default_rng(0).normal(0.7, 0.05, 4))


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_n_trailers_resizes_the_chain(n):
    doc = scn.load("paper-circle").raw
    import copy
    doc = copy.deepcopy(doc)
    apply(doc, "marv.n_trailers", n)
    sc = scn.parse(doc)
    g = sc.controller.geometry
    assert g.n_trailers == n
    assert g.trailer_lengths == (0.455,) * n and g.hitch_offsets[0] == 0.30
    assert all(h == (0.28 if i else 0.30) for i, h in enumerate(g.hitch_offsets))


def test_degree_keys_replace_their_radian_twin():
    import copy
    doc = copy.deepcopy(scn.load("paper-circle").raw)
    apply(doc, "shape.beta", 0.5)
    assert "beta_deg" not in doc["shape"]
    assert scn.parse(doc).controller.shape.beta == 0.5
    apply(doc, "shape.beta_deg", 45.0)
    assert "beta" not in doc["shape"]
    assert math.isclose(scn.parse(doc).controller.shape.beta, math.radians(45))


def test_combination_that_cannot_run_is_a_job_marked_invalid(tmp_path):
    # Obstacle 0 moved onto the MARV's start pose: the scenario is rejected, the sweep goes on.
    p = write(tmp_path, HEAD + '[grid]\n"obstacles[0].x" = [0.684, 2.0]\n"obstacles[0].y" = [-1.8794, 0.5]\n')
    jobs = expand(load(p))
    assert jobs[0].invalid == "" and jobs[0].doc is not None
    assert [j.invalid == "" for j in jobs] == [True, True, True, False]
    assert "overlaps the initial MARV pose" in jobs[3].invalid and jobs[3].doc is None


@pytest.mark.parametrize(("argv", "msg"), [
    (["--workers", "0"], "argument --workers: '0': must be an integer in 1.."),
    (["--workers", "100000"], "(4 per core)"),
    (["--address", "auto"], "only with --engine ray"),
    (["--engine", "ray", "--address", "127.0.0.1:1"], "nothing answers at 127.0.0.1:1"),
])
def test_bad_sweep_flags_exit_2(tmp_path, capsys, argv, msg):
    p = write(tmp_path, HEAD + '[set]\n"run.duration" = 1.0\n')
    assert main(["sweep", str(p), "--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_unknown_study_and_missing_ray_are_clear_errors(tmp_path, capsys, monkeypatch):
    assert main(["study", "nope"]) == 2
    err = capsys.readouterr().err
    assert all(s in err for s in ("invalid choice: 'nope'", "ablation", "trailers"))
    monkeypatch.setitem(__import__("sys").modules, "ray", None)  # as if not installed
    p = write(tmp_path, HEAD + '[set]\n"run.duration" = 1.0\n"run.backend" = "kinematic"\n')
    assert main(["sweep", str(p), "--engine", "ray", "--out", str(tmp_path / "o")]) == 2
    assert "pip install 'marv-mujoco[ray]'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("body", [
    '[grid]\n"shape.beta" = [0.9, 1.0]\n[set]\n"shape.beta_deg" = 50.0\n',
    '[grid]\n"shape.beta_deg" = [50.0]\n[random]\n"shape.beta" = { uniform = [0.8, 1.0] }\n'
    '[sweep]\nsamples = 2\n',
    '[grid]\n"backend" = ["kinematic"]\n[set]\n"run.backend" = "mujoco"\n',
])
def test_two_spellings_of_one_key_are_one_key(tmp_path, body):
    p = tmp_path / "s.toml"
    p.write_text(body)
    with pytest.raises(SweepError, match="set more than once"):
        load(p)


def test_a_list_key_takes_any_of_its_choices(tmp_path):
    """run.stop_on is a list: [], ["stalled"] and both are all valid settings."""
    for value, want in (("[]", ()), ('["stalled"]', ("stalled",)),
                        ('["collision", "stalled"]', ("collision", "stalled"))):
        spec = load(write(tmp_path, HEAD + f'[set]\n"run.stop_on" = {value}\n'
                          '[grid]\n"control.path_speed" = [-0.15]\n'))
        (job,) = expand(spec)
        assert scn.parse(job.doc).run.stop_on == want


@pytest.mark.parametrize("name", ["ablation", "kinematic-vs-physics", "trailers", "clearance",
                                  "perception", "clearance-planned", "planning-mujoco"])
@pytest.mark.slow
def test_every_built_in_study_expands_into_runnable_scenarios(name):
    from importlib import resources

    path = resources.files("marv_mujoco") / "studies" / f"{name}.toml"
    jobs = expand(load(Path(str(path))))
    assert jobs and all(not j.invalid for j in jobs), [j.invalid for j in jobs if j.invalid][:3]
    assert len({j.key for j in jobs}) == len(jobs)


def test_a_list_of_bases_is_the_first_grid_key(tmp_path):
    spec = load(write(tmp_path, """
        [sweep]
        base = ["paper-circle", "parking"]
        [set]
        "run.backend" = "kinematic"
        [grid]
        "controller.kind" = ["paper", "lq"]
        """))
    assert spec.grid[0] == ("sweep.base", ("paper-circle", "parking"))
    jobs = expand(spec)
    assert len(jobs) == 4 and not any(j.invalid for j in jobs)
    kinds = [(dict(j.values)["sweep.base"], j.doc["path"]["kind"]) for j in jobs]
    assert kinds == [("paper-circle", "circle")] * 2 + [("parking", "segments")] * 2


@pytest.mark.parametrize("bases, what", [
    ('["paper-circle", "paper-circle"]', "distinct"),
    ("[]", "non-empty"),
    ('["paper-circle", "nowhere.toml"]', "no such scenario"),
])
def test_bad_base_lists_are_refused(tmp_path, bases, what):
    p = write(tmp_path, f'[sweep]\nbase = {bases}\n[grid]\n"run.backend" = ["kinematic"]\n')
    with pytest.raises(SweepError, match=what):
        load(p)


def test_a_key_missing_from_one_base_is_refused(tmp_path):
    open_circle = Path(scn.__file__).parents[1] / "studies" / "bases" / "open-circle.toml"
    p = write(tmp_path, f"""
        [sweep]
        base = ["paper-circle", "{open_circle}"]
        [grid]
        "obstacles[0].x" = [0.6, 0.7]
        """)
    with pytest.raises(SweepError, match=r"obstacles\[0\].x.*0 obstacles"):
        load(p)


def test_payload_key_loads_every_trailer_after_the_resize(tmp_path):
    p = write(tmp_path, HEAD + '[grid]\n"marv.payload_mass" = [4.5]\n"marv.n_trailers" = [3]\n')
    (job,) = expand(load(p))
    sc = scn.parse(job.doc, "t")
    assert [t.payload_mass for t in sc.trailers] == [4.5, 4.5, 4.5]
