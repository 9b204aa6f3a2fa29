"""Property-based fuzzing of the scenario loader (hypothesis).

For any document -- wrong types, missing sections, huge, NaN or infinite
numbers, unknown keys, nested junk, empty arrays, deeply nested values --
``scenario.parse`` (on dicts) and ``scenario.load`` (on TOML text in a file)
either return a scenario that can run, or raise ScenarioError naming the
offending key. Nothing else escapes, and nothing hangs (a per-example
deadline). Strategies mutate the real paper-circle.toml, so most examples are
near-valid and reach the deep checks, besides fully random documents.

Regression examples (``@example``) pin each bug the fuzzing found.
"""

import contextlib
import copy
import dataclasses
import json
import math
import re
import signal
import tomllib
from datetime import timedelta

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from marv_mujoco import scenario as scn
from marv_mujoco.backends import KinematicBackend
from marv_mujoco.controllers import ControllerConfig, ControllerMemory, step
from marv_mujoco.scenario import rules

# An overflow or invalid operation anywhere (numpy warns, it does not raise) fails a test.
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

FUZZ = settings(max_examples=200, derandomize=True, database=None,
                deadline=timedelta(seconds=2),
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                       HealthCheck.data_too_large])

PAPER_TEXT = scn.scenario_path("paper-circle").read_text()
PAPER = tomllib.loads(PAPER_TEXT)

# Every table and key the schema knows (each number also as <key>_deg).
SCHEMA = {t: ({f.name for f in dataclasses.fields(cls) if f.init} if cls else
              set(rules._CONTROL_KEYS)) for t, (cls, _a) in rules._TABLES.items()}
KNOWN_KEYS = sorted({k for ks in SCHEMA.values() for k in ks}
                    | {f"{k}_deg" for ks in SCHEMA.values() for k in ks})


# --- what the loader must do ---------------------------------------------------------

class HangError(AssertionError):
    pass


@contextlib.contextmanager
def time_limit(seconds: float = 10.0):
    """Fail instead of hanging: the deadline only judges examples that finish."""
    def expire(signum, frame):
        raise HangError(f"no answer within {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


SEGMENT = r'(?:"(?:[^"\\]|\\.)*"|[^\s=."\[\]]+)'
KEY = rf"{SEGMENT}(?:\[\d+\])?(?:\.{SEGMENT})*"


def named_key(msg: str) -> str:
    """The key an error names: 'SRC: KEY = VALUE: RULE' or 'SRC: [KEY]: RULE'."""
    m = re.match(rf"^.*?: (?:\[(?P<t>{KEY})\]: |(?P<k>{KEY}|<document>) = )", msg, re.S)
    assert m, f"no key named in {msg!r}"
    return m.group("t") or m.group("k")


def unquote(key: str) -> str:
    return json.loads(key) if key.startswith('"') else key


def is_schema_or_document_key(key: str, doc) -> bool:
    """True if `key` (a.b, a[i], a[i].b) is a table/field of the schema or exists in doc."""
    m = re.fullmatch(rf"(?P<t>{SEGMENT})(?:\[(?P<i>\d+)\])?(?:\.(?P<f>{SEGMENT}))?", key)
    if not m:
        return False
    table, index, fld = (unquote(m.group("t")), m.group("i"),
                         None if m.group("f") is None else unquote(m.group("f")))
    if isinstance(doc, dict) and any(str(k) == table for k in doc) and index is None \
            and fld is None:
        return True  # e.g. an unknown table, named as it was written
    if table not in SCHEMA:
        return False
    if fld is None:
        return True
    if fld in SCHEMA[table] or fld.removesuffix("_deg") in SCHEMA[table]:
        return True
    body = doc.get(table) if isinstance(doc, dict) else None
    if index is not None:
        body = body[int(index)] if isinstance(body, list) and int(index) < len(body) else None
    return isinstance(body, dict) and any(str(k) == fld for k in body)


def assert_runnable(sc):
    """A scenario that parses can start: finite initial state, one finite control step,
    and its resolved copy (what scenario.toml holds) parses back to the same scenario."""
    tractor, gamma, uav_pos, uav_yaw = scn.initial_conditions(sc)
    assert np.all(np.isfinite(np.concatenate([tractor, gamma, uav_pos, [uav_yaw]])))
    c = sc.controller
    steps = sc.run.duration / c.sample_time
    assert math.isfinite(steps) and steps <= 1e6
    backend = KinematicBackend(c.geometry, c.pioneer, c.bebop, tractor, gamma, uav_pos,
                               uav_yaw, dt=sc.run.dt)
    cfg = ControllerConfig(c, sc.path_geometry, sc.obstacles)
    out = step(backend.observe(), ControllerMemory(path_s=sc.initial.path_s), cfg)
    assert np.all(np.isfinite(out.commands.tractor)) and np.all(np.isfinite(out.commands.uav))
    back = scn.parse(tomllib.loads(scn.dumps(sc)), "<copy>")
    assert (back.run, back.controller, back.path, back.initial, back.obstacles) == \
        (sc.run, sc.controller, sc.path, sc.initial, sc.obstacles)


def check_parse(doc, must_name: str | None = None):
    """parse(doc) gives a runnable scenario or a ScenarioError naming a real key."""
    try:
        with time_limit():
            sc = scn.parse(doc, "<fuzz>")
    except scn.ScenarioError as exc:
        msg = str(exc)
        assert msg.startswith("<fuzz>: ") and "\n" not in msg and len(msg) < 2000, msg
        key = named_key(msg)
        assert key == "<document>" and not isinstance(doc, dict) or \
            is_schema_or_document_key(key, doc), f"{key!r} is no key of the document: {msg}"
        if must_name is not None:
            assert key.removesuffix("_deg") == must_name.removesuffix("_deg"), msg
        event("rejected")
        return None
    assert_runnable(sc)
    event("valid scenario")
    return sc


def check_load(tmp_path, text: str | bytes):
    p = tmp_path / "fuzz.toml"
    p.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    try:
        with time_limit():
            sc = scn.load(str(p))
    except scn.ScenarioError as exc:
        msg = str(exc)
        assert msg.startswith(str(p)) and len(msg) < 2000, msg
        event("rejected: not TOML" if "not valid TOML" in msg else "rejected: content")
        return None
    assert_runnable(sc)
    event("valid scenario")
    return sc


# --- strategies ----------------------------------------------------------------------

EXTREME_NUMBERS = (1e308, -1e308, 1.7976931348623157e308, 5e-324, -5e-324, 1e-300, 0.0, -0.0,
                   math.nan, math.inf, -math.inf, 2 ** 63 - 1, -2 ** 63, 10 ** 400, -1, 0, 1)

keys = st.one_of(st.sampled_from(KNOWN_KEYS), st.sampled_from(sorted(rules._TABLES)),
                 st.text(min_size=0, max_size=8))
scalars = st.one_of(
    st.booleans(), st.integers(), st.floats(), st.sampled_from(EXTREME_NUMBERS),
    st.text(max_size=12), st.sampled_from(("circle", "line", "polyline", "figure-eight",
                                           "mujoco", "kinematic", "", "\x00", "a/b", "..")),
    st.dates(), st.datetimes())
junk = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4)
                    | st.dictionaries(keys, inner, max_size=4), max_leaves=12)


def nested(depth: int, kind: str, leaf=1.0):
    v = leaf
    for _ in range(depth):
        v = [v] if kind == "list" else {"k": v}
    return v


deep = st.builds(nested, st.integers(1, 1500), st.sampled_from(("list", "dict")))
flat_values = st.one_of(junk, st.builds(list), st.builds(dict), st.lists(st.floats(), max_size=6),
                        st.lists(st.lists(st.floats(), max_size=3), max_size=4))
values = st.one_of(flat_values, deep)


@st.composite
def mutated_paper(draw, values=values):
    """The paper document with 1-4 random edits: set, delete, add, wrap, drop tables."""
    doc = copy.deepcopy(PAPER)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(("set", "set", "set", "delete", "add", "drop", "table",
                                   "scale", "obstacle")))
        tables = sorted(doc)
        if op == "drop" and tables:
            del doc[draw(st.sampled_from(tables))]
        elif op == "table":
            doc[draw(st.sampled_from(sorted(rules._TABLES)))] = draw(values)
        elif op == "obstacle":
            doc.setdefault("obstacles", [])
            if isinstance(doc["obstacles"], list):
                doc["obstacles"].append(draw(st.dictionaries(
                    st.sampled_from(("x", "y", "radius", "radius_deg", "z")), values,
                    max_size=3)))
        else:
            table = draw(st.sampled_from(sorted(rules._TABLES)))
            body = doc.setdefault(table, {})
            if isinstance(body, list):  # obstacles: edit one of them
                if not body or not isinstance(body[0], dict):
                    continue
                body = body[draw(st.integers(0, len(body) - 1))]
                if not isinstance(body, dict):
                    continue
            if not isinstance(body, dict):
                continue
            existing = sorted(body)
            if op == "delete" and existing:
                del body[draw(st.sampled_from(existing))]
            elif op == "scale" and existing:
                k = draw(st.sampled_from(existing))
                v = body[k]
                f = draw(st.sampled_from((1e300, -1e300, 1e-300, 0.0, -1.0, 1e6, 1e-6, 10.0)))
                if isinstance(v, (int, float)) and not isinstance(v, bool):
                    body[k] = v * f
                elif isinstance(v, list) and v and all(isinstance(c, (int, float)) for c in v):
                    body[k] = [c * f for c in v]
            else:
                k = draw(st.sampled_from(existing) if existing and op == "set" else keys)
                body[k] = draw(values)
    return doc


@st.composite
def single_bad_value(draw):
    """The paper document with one known numeric key set to something no number field takes."""
    doc = copy.deepcopy(PAPER)
    numeric = [(t, k) for t, body in doc.items() if isinstance(body, dict)
               for k, v in body.items() if isinstance(v, (int, float, list))
               and not isinstance(v, bool)]
    table, key = draw(st.sampled_from(numeric))
    doc[table][key] = draw(st.sampled_from((math.nan, math.inf, -math.inf, "1.0", True, {},
                                            {"x": 1.0}, [math.nan], [[1.0]])))
    return doc, f"{table}.{key}"


@st.composite
def single_scaled(draw):
    """The paper document with one numeric key (or every entry of a list) scaled."""
    doc = copy.deepcopy(PAPER)
    numeric = [(t, k) for t, body in doc.items() if isinstance(body, dict)
               for k, v in body.items() if isinstance(v, (int, float, list))
               and not isinstance(v, bool)]
    numeric += [("obstacles", k) for k in ("x", "y", "radius")]
    table, key = draw(st.sampled_from(numeric))
    f = draw(st.sampled_from((1e-300, 1e-9, 1e-6, -1.0, 1e3, 1e6, 1e9, 1e300)))
    body = doc[table][0] if table == "obstacles" else doc[table]
    v = body[key]
    body[key] = [c * f for c in v] if isinstance(v, list) else v * f
    return doc


# TOML text of a document (a writer for the fuzzer only: inline tables for nesting).
def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(c) for c in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(c)}" for k, c in v.items()) + "}"
    return v.isoformat()


def toml_text(doc: dict) -> str:
    lines = []
    for name, body in doc.items():
        if isinstance(body, dict):
            lines.append(f"[{json.dumps(name)}]")
            lines += [f"{json.dumps(k)} = {toml_value(v)}" for k, v in body.items()]
        elif isinstance(body, list) and body and all(isinstance(b, dict) for b in body):
            for b in body:
                lines.append(f"[[{json.dumps(name)}]]")
                lines += [f"{json.dumps(k)} = {toml_value(v)}" for k, v in b.items()]
        else:
            lines.insert(0, f"{json.dumps(name)} = {toml_value(body)}")
    return "\n".join(lines) + "\n"


LITERALS = ("1e999", "-1e999", "nan", "+inf", "-inf", "1" * 400, "0x7fffffffffffffff", "1e-400",
            "[]", "{}", "[[]]", '"x"', "true", "1979-05-27", "[" * 3000 + "]" * 3000,
            "{a = " * 1000 + "1" + "}" * 1000, "0", "-0.0", "1_000_000_000_000")
NUMBER = re.compile(r"(?<=[=\[, ])-?\d+(\.\d+)?(?=[\],\s])")


@st.composite
def mutated_text(draw):
    """The paper file with numbers replaced by literals, slices cut or text inserted."""
    text = PAPER_TEXT
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(("literal", "literal", "cut", "insert", "line")))
        if op == "literal":
            spans = [m.span() for m in NUMBER.finditer(text)]
            a, b = draw(st.sampled_from(spans))
            text = text[:a] + draw(st.sampled_from(LITERALS)) + text[b:]
        elif op == "cut":
            a = draw(st.integers(0, len(text)))
            text = text[:a] + text[a + draw(st.integers(1, 200)):]
        elif op == "insert":
            a = draw(st.integers(0, len(text)))
            text = text[:a] + draw(st.text(max_size=20)) + text[a:]
        else:
            text += "\n" + draw(st.sampled_from((
                "[run]", "[[path]]", "[path.extra]", "x = 1", "[[obstacles]]\nx = 0\ny = 0",
                "[marv]\ntrailer_lengths = []", "[control]\nsample_time = 1e308"))) + "\n"
    return text


def with_(where, value, doc=PAPER):
    """A copy of doc with doc[table][key] (or a new obstacle, key None) set to value."""
    doc = copy.deepcopy(doc)
    table, key = where
    if table == "obstacles" and key is None:
        doc["obstacles"].append(value)
    else:
        doc[table][key] = value
    return doc


# --- properties ----------------------------------------------------------------------

@FUZZ
@given(mutated_paper())
# Each bug the fuzzing found, fixed in the scenario package:
@example(with_(("formation", "K1f"), []))  # any length passed; step() broadcast (0,) with (6,)
@example(with_(("marv", "hitch_offsets"), [3e299, 2.8e299]))  # parsed; NaN/inf commands
@example(with_(("potential", "K_obs"), 10 ** 400))  # OverflowError in math.isfinite(int)
@example(with_(("control", "sample_time"), 1e308))  # OverflowError: round(inf) in the
#                                                     mujoco_timestep divisibility check
@example(with_(("run", "duration"), 110000.0))  # 1.1e6 rows preallocated (660 MB)
@example(with_(("potential", "a_obs"), 3e-301))  # parsed; eq. (20) overflowed in step()
@example(with_(("run", "name"), "a\nb"))  # resolved copy was not valid TOML
@pytest.mark.slow
def test_parse_of_a_mutated_paper_document(doc):
    check_parse(doc)


@FUZZ
@given(single_scaled())
def test_parse_of_one_scaled_number(doc):
    check_parse(doc)


@FUZZ
@given(single_bad_value())
def test_a_bad_number_is_named_by_its_key(case):
    doc, key = case
    check_parse(doc, must_name=key)


@FUZZ
@given(st.one_of(st.dictionaries(keys, values, max_size=6), values,
                 mutated_paper().filter(lambda d: isinstance(d.get("run"), dict))
                 .map(lambda d: {**d, "run": {**d["run"], 7: 1.0}})))
@example({"k": list(range(1000))})  # a 5 kB error message
@example({"": False})  # an empty key printed as nothing: "<fuzz>:  = False"
@example({**PAPER, "run": {**PAPER["run"], 7: 1.0}})  # AttributeError: int has no .endswith
def test_parse_of_a_random_document(doc):
    check_parse(doc)


@FUZZ
@given(st.one_of(mutated_paper(flat_values).map(toml_text),
                 st.dictionaries(keys, flat_values, max_size=5).map(toml_text)))
@pytest.mark.slow
def test_load_of_generated_toml(tmp_path_factory, text):
    check_load(tmp_path_factory.mktemp("fuzz"), text)


@FUZZ
@given(st.one_of(mutated_text(), st.text(max_size=200), st.binary(max_size=100)))
@example("[run]\nx = " + "[" * 3000 + "]" * 3000)  # RecursionError out of tomllib
@example(PAPER_TEXT.replace("radius = 2.0", "radius = " + "9" * 400))  # OverflowError
@example(PAPER_TEXT.replace("sample_time = 0.1", "sample_time = 1"))  # the camera's rate was
#                      checked without a camera, so the file loaded and its resolved copy not
@pytest.mark.slow
def test_load_of_mutated_and_random_text(tmp_path_factory, text):
    check_load(tmp_path_factory.mktemp("fuzz"), text)


def test_the_paper_document_is_runnable():
    """The base of the mutations is itself valid (else they would all be rejections)."""
    assert_runnable(scn.parse(copy.deepcopy(PAPER)))


@pytest.mark.parametrize("doc", [[], "x", 1.0, None])
def test_a_document_that_is_not_a_table(doc):
    with pytest.raises(scn.ScenarioError, match="<document>"):
        scn.parse(doc)


def test_an_obstacle_without_x_or_y_is_named():
    with pytest.raises(scn.ScenarioError, match=r"^<memory>: obstacles\[2\] = \{'y': 1\.0\}: "
                                                r"needs x and y"):
        scn.parse(with_(("obstacles", None), {"y": 1.0}))


def test_a_negative_seed_is_refused():
    with pytest.raises(scn.ScenarioError, match=r"run.seed = -1: must be an integer in 0\.\."):
        scn.parse(with_(("run", "seed"), -1))


@pytest.mark.parametrize("kind", ["list", "dict"])
def test_deep_nesting_is_named_not_recursed(tmp_path, kind):
    """Regression (found by the fuzzing): repr() of a 2000-deep value in the error message
    raised RecursionError. Not an @example: hypothesis itself cannot print such a value."""
    with pytest.raises(scn.ScenarioError, match=r"^<memory>: path(\.k)? = .{0,40}: "):
        scn.parse({"path": nested(2000, kind)})
    with pytest.raises(scn.ScenarioError, match=r"^<memory>: run.name = .{0,40}: expected a"):
        scn.parse(with_(("run", "name"), nested(2000, kind)))


@pytest.mark.parametrize("name", ["", ".", "..", "a/b", "a\\b", "a\nb", "\x00", "x" * 101])
def test_run_name_must_be_usable_as_a_folder_name(name):
    with pytest.raises(scn.ScenarioError, match="run.name"):
        scn.parse(with_(("run", "name"), name))
