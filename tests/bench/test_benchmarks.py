"""The benchmarks ship with the package: each one `flexarm bench` names imports from an
installed package (no source checkout) and has its main()."""

import importlib
import subprocess
import sys


def test_every_benchmark_is_a_module_of_the_package_with_a_main():
    from flexarm_mj.bench import BENCHMARKS

    for name in BENCHMARKS:
        assert callable(importlib.import_module(f"flexarm_mj.bench.{name}").main), name


def test_flexarm_bench_runs_from_outside_a_checkout(tmp_path):
    r = subprocess.run([sys.executable, "-m", "flexarm_mj.apps.cli", "bench", "model", "--json"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert '"ratios"' in r.stdout
