"""Mutation testing of the numerical core with mutmut, over the fast tests.

Usage: python scripts/mutation.py [--workers N] [--fresh] [--report] [--out DIR] [MUTANT ...]

mutmut makes one small change at a time (an operator, a constant, a
comparison, a dropped argument) in the modules of TARGETS and runs the tests
that cover the changed function; a mutant that no test notices "survives".
The script prints the score per module and writes DIR/report.md with every
survivor's diff. Exit 1 when the score of a GATED module falls below
THRESHOLD, or when a survivor matches no rule of mutation_equivalents.py. It
is a tool for the test author, not part of CI (20 minutes on 2 cores from
scratch).

mutmut imports the mutated copy of the package from its own work folder, so
the package must import as one tree there. Here controllers/ and models/ are
installed under ``marv_mujoco`` by a package-dir mapping, which mutmut cannot
follow, so the script first lays the sources out as the installed package
(DIR/marv_mujoco/{controllers,models}) and runs mutmut in that copy. The
repository itself is never modified. Needs ``pip install -e '.[mutation]'``.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from collections import Counter
from pathlib import Path

from mutation_equivalents import GENERIC, SPECIFIC

ROOT = Path(__file__).resolve().parents[1]

# What is mutated, as paths of the installed package.
TARGETS = (
    "marv_mujoco/controllers/*.py",
    "marv_mujoco/metrics.py",
    "marv_mujoco/atomic.py",
    "marv_mujoco/sensing.py",
    "marv_mujoco/sweep/results.py",
    "marv_mujoco/sweep/stats.py",
)
# The fast tests (each file under ~7 s) that exercise those modules in process.
TESTS = (
    "tests/test_chain.py", "tests/test_compensation.py", "tests/test_avoidance.py",
    "tests/test_formation.py", "tests/test_gain_adjust.py", "tests/test_paths.py",
    "tests/test_path_following_grid.py", "tests/test_properties_controllers.py",
    "tests/test_limits.py", "tests/test_metrics.py", "tests/test_run_safety.py",
    "tests/test_sensing.py", "tests/test_sweep_report.py", "tests/test_sweep_spec.py",
    "tests/test_status.py", "tests/test_stack.py", "tests/test_sweep_stats.py",
    "tests/test_sweep_results.py", "tests/test_chain_avoidance.py",
)
# Modules whose score must reach THRESHOLD.
GATED = ("marv_mujoco/controllers/", "marv_mujoco/metrics.py")
THRESHOLD = 0.90

# mutmut's exit codes per mutant (mutmut/stats.py). A timeout is a detection:
# the mutant made the tests hang.
KILLED = {1, 3, 24, -24, 36, 152, 255}
SURVIVED = {0}
NO_TESTS = {5, 33}


def _copy_tree(src: Path, dst: Path) -> None:
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))


def build_workspace(out: Path) -> None:
    """Lay the sources out as the installed package, with the tests and a mutmut config."""
    out.mkdir(parents=True, exist_ok=True)
    pkg = out / "marv_mujoco"
    _copy_tree(ROOT / "marv_mujoco", pkg)
    _copy_tree(ROOT / "controllers", pkg / "controllers")
    _copy_tree(ROOT / "models", pkg / "models")
    _copy_tree(ROOT / "tests", out / "tests")
    pytest_ini = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]
    lines = ["[tool.pytest.ini_options]"]
    for key, value in pytest_ini["ini_options"].items():
        lines.append(f"{key} = {json.dumps(value)}")
    lines += ["", "[tool.mutmut]", 'source_paths = ["marv_mujoco"]',
              f"only_mutate = {json.dumps(list(TARGETS))}",
              f"pytest_add_cli_args_test_selection = {json.dumps(list(TESTS))}",
              'pytest_add_cli_args = ["-p", "no:cacheprovider", "-q"]',
              "use_git_change_detection = false", ""]
    (out / "pyproject.toml").write_text("\n".join(lines))


def _mutmut(out: Path, *args: str, **kw) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("mutmut")
    if not exe.exists():
        sys.exit("mutmut is not installed: pip install -e '.[mutation]'")
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    return subprocess.run([str(exe), *args], cwd=out, env=env, **kw)


def results(out: Path) -> dict[str, Counter]:
    """Counts of killed / survived / no tests / other per mutated module."""
    per: dict[str, Counter] = {}
    for meta in sorted((out / "mutants").rglob("*.py.meta")):
        module = meta.relative_to(out / "mutants").as_posix().removesuffix(".meta")
        codes = json.loads(meta.read_text())["exit_code_by_key"]
        c = per.setdefault(module, Counter())
        for code in codes.values():
            c["killed" if code in KILLED else "survived" if code in SURVIVED
              else "no tests" if code in NO_TESTS else "other"] += 1
    return per


def _functions(path: Path) -> dict[str, list[str]]:
    """Source lines of every function (methods included) of a mutated file, by name."""
    text = path.read_text()
    lines = text.splitlines()
    return {n.name: lines[n.lineno - 1:n.end_lineno] for n in ast.walk(ast.parse(text))
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)}


def survivors(out: Path) -> list[tuple[str, str]]:
    """(name, diff against the original) of each mutant that survived or that no test reached.

    Read from mutmut's mutated files, where each mutant is a copy of its
    function named ``<function>__mutmut_<n>`` beside ``<function>__mutmut_orig``.
    """
    found = []
    for meta in sorted((out / "mutants").rglob("*.py.meta")):
        codes = json.loads(meta.read_text())["exit_code_by_key"]
        names = [k for k, code in codes.items() if code in SURVIVED | NO_TESTS]
        if not names:
            continue
        funcs = _functions(meta.with_suffix(""))
        for name in names:
            fn = name.rsplit(".", 1)[1]
            orig = fn.rsplit("__mutmut_", 1)[0] + "__mutmut_orig"
            a = funcs[orig]
            b = [funcs[fn][0].replace(fn, orig, 1), *funcs[fn][1:]]
            diff = [line for line in difflib.unified_diff(a, b, lineterm="", n=0)
                    if not line.startswith(("---", "+++", "@@"))]
            found.append((name, "\n".join(diff)))
    return found


def classify(found: list[tuple[str, str]]) -> list[tuple[str, str, str | None]]:
    """(name, diff, reason) of each survivor; reason None where no equivalence rule holds."""
    rules = [(re.compile(p), why) for p, why in (*GENERIC, *SPECIFIC)]
    return [(name, diff, next((why for rx, why in rules if rx.search(f"{name}\n{diff}")), None))
            for name, diff in found]


def unused_rules(found: list[tuple[str, str]]) -> list[str]:
    """Specific rules that no survivor matches: after a full run, stale ones to delete."""
    texts = [f"{name}\n{diff}" for name, diff in found]
    return [p for p, _why in SPECIFIC if not any(re.search(p, s) for s in texts)]


def score(c: Counter) -> float:
    """Killed over all mutants made (survivors, equivalent or not, count against)."""
    total = sum(v for k, v in c.items() if k != "equivalent")
    return c["killed"] / total if total else 1.0


def table(per: dict[str, Counter]) -> list[str]:
    lines = ["| module | mutants | killed | survived | of which equivalent | no tests | not run "
             "| score |", "|---|---:|---:|---:|---:|---:|---:|---:|"]

    def line(name: str, c: Counter, bold: str = "") -> str:
        made = sum(v for k, v in c.items() if k != "equivalent")
        return (f"| {name} | {made} | {c['killed']} | {c['survived']} | {c['equivalent']} "
                f"| {c['no tests']} | {c['other']} | {bold}{100 * score(c):.1f}%{bold} |")

    lines += [line(f"`{m}`", c) for m, c in per.items() if c["killed"] + c["survived"]]
    for name, prefix in (("controllers/", "marv_mujoco/controllers/"), ("all", "marv_mujoco/")):
        c = sum((v for k, v in per.items() if k.startswith(prefix)), Counter())
        lines.append(line(f"**{name}**", c, "**"))
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                    help="parallel mutant runs (default: the number of cores)")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "mutation",
                    help="work folder (default: build/mutation)")
    ap.add_argument("--fresh", action="store_true", help="forget earlier results")
    ap.add_argument("--report", action="store_true",
                    help="only report the results already in the work folder")
    ap.add_argument("mutants", nargs="*",
                    help="only these mutants (globs such as 'marv_mujoco.metrics*')")
    args = ap.parse_args()
    if args.fresh and args.out.exists():
        shutil.rmtree(args.out)
    if not args.report:
        build_workspace(args.out)
        run = _mutmut(args.out, "run", "--max-children", str(args.workers), *args.mutants)
        if run.returncode != 0:
            print(f"mutmut run failed (exit {run.returncode})", file=sys.stderr)
            return 2
    per = results(args.out)
    raw = survivors(args.out)
    found = classify(raw)
    for name, _diff, why in found:
        if why is not None:
            module = name.rsplit(".", 1)[0].replace(".", "/") + ".py"
            per[module]["equivalent"] += 1
    lines = table(per)
    open_ = [(n, d) for n, d, why in found if why is None]
    print("\n".join(lines))
    report = ["# Mutation run", "", *lines, "",
              f"## Open survivors ({len(open_)}): kill them, or add a rule to "
              "scripts/mutation_equivalents.py", ""]
    report += [line for n, d in open_ for line in (f"`{n}`", "", "```diff", d, "```", "")]
    by_reason = Counter(why for _n, _d, why in found if why is not None)
    report += ["## Equivalent survivors", "", "| reason | mutants |", "|---|---:|"]
    report += [f"| {why} | {k} |" for why, k in by_reason.most_common()]
    report += [""] + [line for n, d, why in found if why is not None
                      for line in (f"`{n}`: {why}", "", "```diff", d, "```", "")]
    (args.out / "report.md").write_text("\n".join(report))
    print(f"report: {args.out / 'report.md'}")
    gated = sum((c for m, c in per.items() if m.startswith(GATED)), Counter())
    low = [m for m, c in per.items() if m.startswith(GATED) and score(c) < THRESHOLD]
    ok = score(gated) >= THRESHOLD and not low
    print(f"controllers/ and metrics.py: {100 * score(gated):.1f}% "
          f"({'meets' if ok else 'below'} {100 * THRESHOLD:.0f}% in every module)"
          + (f"; below in {', '.join(low)}" if low else ""))
    print(f"open survivors: {len(open_)}")
    if not args.mutants:
        for p in unused_rules(raw):
            print(f"rule matching no survivor (delete it if the run was complete): {p}")
    return 0 if ok and not open_ else 1


if __name__ == "__main__":
    sys.exit(main())
