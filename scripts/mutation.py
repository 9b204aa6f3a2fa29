"""Mutation testing of the numerical core with mutmut, over the fast tests.

Usage: python scripts/mutation.py [--workers N] [--fresh] [--report] [--out DIR]
                                  [--also DIR ...] [--only MODULE ...] [--tests PATH ...]
                                  [MUTANT ...]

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
(DIR/marv_mujoco/{controllers,models}), beside a copy of the rest of the
repository (the tests read its docs and files), and runs mutmut in that copy.
The repository itself is never modified. Needs ``pip install -e '.[mutation]'``.

The tests are the fast tier, ``-m "not slow"`` over tests/ (the everyday
command of docs/development.md), so a new test file takes part without a list
to update. ``--only`` mutates the named modules alone, e.g. ``--only
marv_mujoco/judge.py``, and scores them (the stats run still runs the whole
fast tier once, to find which tests cover which function). ``--tests`` runs
only the named test files instead, for a quick look while writing tests: any
mutant they kill the fast tier kills too, so the score is a lower bound.
``--also`` merges earlier work folders into the report: a mutant is killed if
any run killed it, so runs over several subsets (each module with the tests
that exercise it, then its survivors with more) add up to a lower bound of the
fast tier's score without one run over all of it (hours: see
docs/development.md). A function whose source changed between the runs is
scored on --out's results alone.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import functools
import json
import os
import re
import shutil
import subprocess
import sys
from collections import Counter
from dataclasses import dataclass, field
from fnmatch import fnmatch
from pathlib import Path

from mutation_equivalents import GENERIC, SPECIFIC

ROOT = Path(__file__).resolve().parents[1]

# What is mutated, as paths of the installed package.
TARGETS = (
    "marv_mujoco/controllers/*.py",
    "marv_mujoco/metrics.py",
    "marv_mujoco/clearance.py",
    "marv_mujoco/atomic.py",
    "marv_mujoco/sensing.py",
    "marv_mujoco/sweep/results.py",
    "marv_mujoco/sweep/stats.py",
    "marv_mujoco/judge.py",
    "marv_mujoco/perception/detect.py",
    "marv_mujoco/perception/obstacle_map.py",
    "marv_mujoco/envs/reward.py",
    "marv_mujoco/envs/batch_judge.py",
)
# Tests that measure the sources as text, not the behaviour of the code: mutmut's
# copy gives every function a trampoline and its mutants (files 10 to 50 times
# longer), so test_sizes fails there and, failing the stats run, stops mutmut.
SOURCE_TEXT_TESTS = ("tests/test_sizes.py",)
# The tests: the fast tier, chosen by its marker (tests/conftest.py marks every
# full-scenario run slow), less SOURCE_TEXT_TESTS.
TESTS = ("-m", "not slow", *(f"--ignore={t}" for t in SOURCE_TEXT_TESTS), "tests")
# Modules whose score must reach THRESHOLD: those that decide a run's status or
# a number that a user reads.
GATED = ("marv_mujoco/controllers/", "marv_mujoco/metrics.py", "marv_mujoco/clearance.py",
         "marv_mujoco/judge.py",
         "marv_mujoco/perception/detect.py", "marv_mujoco/perception/obstacle_map.py",
         "marv_mujoco/envs/reward.py", "marv_mujoco/envs/batch_judge.py")
THRESHOLD = 0.90
# A mutant whose tests take more than 2 x this x (their CPU time + 1 s) of CPU
# is taken to hang: a timeout, which counts as killed (KILLED).
TIMEOUT_MULTIPLIER = 3.0
# Copied beside the package for the tests that read the repository's files.
_LAYOUT = {"marv_mujoco": "marv_mujoco", "controllers": "marv_mujoco/controllers",
           "models": "marv_mujoco/models"}

# mutmut's exit codes per mutant (mutmut/stats.py). A timeout is a detection:
# the mutant made the tests hang.
KILLED = {1, 3, 24, -24, 36, 152, 255}
SURVIVED = {0}
NO_TESTS = {5, 33}


def _copy_tree(src: Path, dst: Path) -> None:
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))


def _tracked_top_level() -> list[str]:
    """The repository's top-level files and folders that git tracks."""
    names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    # The package first: the layout then puts controllers/ and models/ inside it.
    return sorted({n.split("/", 1)[0] for n in names}, key=lambda n: (n != "marv_mujoco", n))


def build_workspace(out: Path, only: tuple[str, ...] = TARGETS,
                    tests: tuple[str, ...] = TESTS) -> None:
    """Lay the sources out as the installed package, with the repository and a mutmut config.

    Args:
        out: the work folder.
        only: the globs of the modules to mutate (paths of the installed package).
        tests: pytest's arguments that select the tests.
    """
    out.mkdir(parents=True, exist_ok=True)
    extra = []
    for name in _tracked_top_level():
        src = ROOT / name
        if name == "pyproject.toml" or not src.exists():
            continue
        if name in _LAYOUT:
            _copy_tree(src, out / _LAYOUT[name])
        if name != "marv_mujoco":
            extra.append(name)
            if src.is_dir():
                _copy_tree(src, out / name)
            else:
                shutil.copy2(src, out / name)
    config = ["", "[tool.mutmut]", 'source_paths = ["marv_mujoco"]',
              f"only_mutate = {json.dumps(list(only))}",
              f"also_copy = {json.dumps(extra)}",
              f"pytest_add_cli_args_test_selection = {json.dumps(list(tests))}",
              'pytest_add_cli_args = ["-p", "no:cacheprovider", "-q"]',
              "use_git_change_detection = false",
              # mutmut stops a mutant after 2 * multiplier * (its tests' CPU time + 1 s);
              # at the default multiplier of 15 the mutants that hang a test held a
              # worker for minutes each and took most of a run.
              f"timeout_multiplier = {TIMEOUT_MULTIPLIER}", ""]
    text = (ROOT / "pyproject.toml").read_text()
    (out / "pyproject.toml").write_text(text.rstrip("\n") + "\n" + "\n".join(config))


def _mutmut(out: Path, *args: str, **kw) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("mutmut")
    if not exe.exists():
        sys.exit("mutmut is not installed: pip install -e '.[mutation]'")
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    return subprocess.run([str(exe), *args], cwd=out, env=env, **kw)


@dataclass
class Runs:
    """The mutants' exit codes of one or more work folders, merged.

    Attributes:
        codes: per mutated module, each mutant's codes (one per folder that ran it
            on the same source of its function as the first folder).
        sources: per mutated module, the first folder's mutated file (its
            functions give the survivors' diffs).
        skipped: per later folder, its results left out because its copy of the
            function differs from the first folder's.
    """

    codes: dict[str, dict[str, list]] = field(default_factory=dict)
    sources: dict[str, Path] = field(default_factory=dict)
    skipped: Counter = field(default_factory=Counter)


def _names(key: str) -> tuple[str, str]:
    """A mutant's function name in its mutated file, and its original's."""
    fn = key.rsplit(".", 1)[1]
    return fn, fn.rsplit("__mutmut_", 1)[0] + "__mutmut_orig"


def merged_runs(outs: list[Path]) -> Runs:
    """The results of the work folders `outs`: a mutant is killed if any run killed it.

    Runs over subsets of the tests add up to a lower bound of the score over their
    union. A later folder's result counts only where its copy of the mutated
    function and of the original is the first folder's, so that a function
    changed between the runs is scored on the first folder's source alone.
    """
    runs = Runs()
    for out in outs:
        for meta in sorted((out / "mutants").rglob("*.py.meta")):
            module = meta.relative_to(out / "mutants").as_posix().removesuffix(".meta")
            codes = json.loads(meta.read_text())["exit_code_by_key"]
            mine = runs.codes.setdefault(module, {})
            if module not in runs.sources:
                runs.sources[module] = meta.with_suffix("")
                for key, code in codes.items():
                    mine.setdefault(key, []).append(code)
                continue
            ran = {k: c for k, c in codes.items() if c is not None}
            if not ran:  # nothing to merge: spare parsing the file
                continue
            funcs, ref = _functions(meta.with_suffix("")), _functions(runs.sources[module])
            for key, code in ran.items():
                if any(funcs.get(n) != ref.get(n) for n in _names(key)):
                    runs.skipped[str(out)] += 1
                else:
                    mine.setdefault(key, []).append(code)
    return runs


def _verdict(codes: list) -> str:
    """One mutant's outcome over several runs: killed by any, else survived by any, ..."""
    for name, kind in (("killed", KILLED), ("survived", SURVIVED), ("no tests", NO_TESTS)):
        if any(c in kind for c in codes):
            return name
    return "other"


def results(runs: Runs) -> dict[str, Counter]:
    """Counts of killed / survived / no tests / other per mutated module."""
    return {module: Counter(_verdict(c) for c in codes.values())
            for module, codes in sorted(runs.codes.items())}


@functools.cache
def _functions(path: Path) -> dict[str, list[str]]:
    """Source lines of every function (methods included) of a mutated file, by name."""
    text = path.read_text()
    lines = text.splitlines()
    return {n.name: lines[n.lineno - 1:n.end_lineno] for n in ast.walk(ast.parse(text))
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)}


def survivors(runs: Runs) -> list[tuple[str, str]]:
    """(name, diff against the original) of each mutant that survived or that no test reached.

    Read from mutmut's mutated files, where each mutant is a copy of its
    function named ``<function>__mutmut_<n>`` beside ``<function>__mutmut_orig``.
    """
    found = []
    for module, codes in sorted(runs.codes.items()):
        names = [k for k, c in codes.items() if _verdict(c) in ("survived", "no tests")]
        funcs = _functions(runs.sources[module]) if names else {}
        for name in names:
            fn, orig = _names(name)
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
    ap.add_argument("--only", nargs="+", metavar="MODULE", default=None,
                    help="mutate and score only these modules (paths or globs of the installed "
                         "package, e.g. marv_mujoco/judge.py)")
    ap.add_argument("--tests", nargs="+", metavar="PATH", default=None,
                    help="run only these test files (default: the fast tier); the score is "
                         "then a lower bound")
    ap.add_argument("--also", nargs="+", type=Path, metavar="DIR", default=(),
                    help="earlier work folders whose results are merged with --out's: a "
                         "mutant is killed if any run killed it (runs over subsets of the "
                         "tests give a lower bound of their union's score); a function whose "
                         "source differs from --out's copy keeps --out's results alone")
    ap.add_argument("mutants", nargs="*",
                    help="only these mutants (globs such as 'marv_mujoco.metrics*')")
    args = ap.parse_args()
    only = tuple(args.only or TARGETS)
    if args.fresh and args.out.exists():
        shutil.rmtree(args.out)
    if not args.report:
        build_workspace(args.out, only, ("-m", "not slow", *args.tests) if args.tests else TESTS)
        run = _mutmut(args.out, "run", "--max-children", str(args.workers), *args.mutants)
        if run.returncode != 0:
            print(f"mutmut run failed (exit {run.returncode})", file=sys.stderr)
            return 2
    runs = merged_runs([args.out, *args.also])
    for folder, k in runs.skipped.items():
        print(f"left out {k} results of {folder}: their functions differ from {args.out}'s")
    per = {m: c for m, c in results(runs).items() if any(fnmatch(m, g) for g in only)}
    raw = [(n, d) for n, d in survivors(runs)
           if any(fnmatch(n.rsplit(".", 1)[0].replace(".", "/") + ".py", g) for g in only)]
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
    print(f"gated modules: {100 * score(gated):.1f}% "
          f"({'meets' if ok else 'below'} {100 * THRESHOLD:.0f}% in every module)"
          + (f"; below in {', '.join(low)}" if low else ""))
    print(f"open survivors: {len(open_)}")
    if not args.mutants and args.only is None:
        for p in unused_rules(raw):
            print(f"rule matching no survivor (delete it if the run was complete): {p}")
    return 0 if ok and not open_ else 1


if __name__ == "__main__":
    sys.exit(main())
