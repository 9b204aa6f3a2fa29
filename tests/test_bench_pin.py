"""scripts/_bench.pin_to_one_core: the one home of the benchmarks' core pinning."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
BENCHES = ("bench_env", "bench_guard", "bench_interface", "bench_kinematic", "bench_mujoco")


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="the OS cannot pin")
def test_it_pins_to_the_lowest_allowed_core_and_returns_the_ones_before():
    code = ("import os, sys; sys.path.insert(0, sys.argv[1]); import _bench;"
            "before = sorted(os.sched_getaffinity(0)); got = _bench.pin_to_one_core();"
            "assert got == before, (got, before);"
            "assert os.sched_getaffinity(0) == {before[0]}, os.sched_getaffinity(0)")
    r = subprocess.run([sys.executable, "-c", code, str(SCRIPTS)], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("name", BENCHES)
def test_each_benchmark_pins_through_it(name):
    text = (SCRIPTS / f"{name}.py").read_text()
    assert "from _bench import pin_to_one_core" in text and "pin_to_one_core()" in text
    assert "sched_getaffinity" not in text  # no second copy of the pinning
