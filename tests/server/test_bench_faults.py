"""A crashed robot fails the benchmark: every `touchline bench NAME`, run with its quick options
and a fault injected into every robot's software (TOUCHLINE_BENCH_FAULT, tests/bench/harness.py),
prints the faults, ends its summary line with `faults=N` and exits 1; without one it exits 0.

Each benchmark declares `QUICK` at module level: the options of a run of a few seconds (a dict of
run()'s keyword arguments), or `QUICK = None` when it runs no robot software (nothing to fault),
which skips it here. A benchmark that declares nothing fails, so a new one cannot slip through.
"""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from server.cli_bench import available, harness, load

ROOT = Path(__file__).resolve().parents[2]
FAULT_AT_S = 0.3


def quick_options(name: str) -> dict | None:
    module = load(name)
    if not hasattr(module, "QUICK"):
        pytest.fail(f"tests/bench/bench_{name}.py declares no QUICK: the options of a quick run "
                    f"(a dict of run()'s keyword arguments), or QUICK = None if it runs no robot software")
    return module.QUICK


def cli_args(options: dict) -> list[str]:
    args = []
    for key, value in options.items():
        flag = key.replace("_", "-")
        if isinstance(value, bool):
            args.append(f"--{flag}" if value else f"--no-{flag}")
        else:
            args += [f"--{flag}", str(value)]
    return args


def bench(name: str, options: dict, fault_at_s: float | None = None) -> tuple[subprocess.CompletedProcess, str]:
    """Run `touchline bench NAME` with these options; (the process, its summary line)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="egl", COLUMNS="200")
    env.pop(harness().FAULT_ENV, None)
    if fault_at_s is not None:
        env[harness().FAULT_ENV] = str(fault_at_s)
    result = subprocess.run([sys.executable, "-c", "from server.cli import main; main()", "bench", name,
                             *cli_args(options)], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    lines = result.stdout.strip().splitlines()
    return result, lines[-1] if lines else ""


@pytest.mark.parametrize("name", available())
def test_a_crashed_robot_fails_the_benchmark(name):
    options = quick_options(name)
    if options is None:
        pytest.skip(f"bench_{name} runs no robot software (QUICK = None)")
    result, summary = bench(name, options, FAULT_AT_S)
    assert result.returncode == 1, result.stdout + result.stderr
    assert summary.startswith(f"{name} ") and " faults=" in summary, result.stdout + result.stderr
    assert "software stopped: RuntimeError: fault injected" in result.stderr


def test_a_benchmark_without_faults_passes():
    result, summary = bench("getup", quick_options("getup"))  # the robot's software, two get-ups
    assert result.returncode == 0, result.stdout + result.stderr
    assert summary.startswith("getup ") and "faults=" not in summary
