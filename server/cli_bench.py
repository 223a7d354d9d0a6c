"""`touchline bench NAME`: runs tests/bench/bench_NAME.py and prints its figures.

Benchmarks live with the tests (tests/bench, not collected by pytest). Each module defines
`run(...) -> str`: it prints its figures and returns a one-line summary such as
`physics rtf_1=… rtf_10=…`. Its keyword arguments (with type hints and defaults) become the
command's options, and its docstring the help, so adding a benchmark needs no change here.

A robot whose software raised fails the benchmark: benchmarks make their worlds with
`tests/bench/harness.py`, and after each one its faults are printed, `faults=N` is appended to
its summary line and the command exits with status 1.
"""
from __future__ import annotations

import importlib.util
import inspect
import sys
from pathlib import Path

import typer

BENCH_DIR = Path(__file__).resolve().parent.parent / "tests" / "bench"

app = typer.Typer(no_args_is_help=True)


def available() -> list[str]:
    return sorted(p.stem.removeprefix("bench_") for p in BENCH_DIR.glob("bench_*.py"))


def harness():
    """tests/bench/harness.py, importable by the benchmarks as `harness`."""
    if str(BENCH_DIR) not in sys.path:
        sys.path.insert(0, str(BENCH_DIR))
    import harness as module

    return module


def run_checked(name: str, **options) -> tuple[str, int]:
    """Run a benchmark; (its summary line, with faults=N if any robot's software raised; N)."""
    log = harness().LOG
    log.clear()
    summary = load(name).run(**options)
    faults = log.all()
    log.clear()
    for t, rid, err in faults:
        typer.echo(f"{name}: FAULT at {t:.2f} s: {rid}'s software stopped: {err}", err=True)
    if faults:
        summary = f"{summary} faults={len(faults)}"
    return summary, len(faults)


def load(name: str):
    harness()
    path = BENCH_DIR / f"bench_{name}.py"
    spec = importlib.util.spec_from_file_location(f"bench_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _register(name: str) -> None:
    run = load(name).run

    def command(**options):
        summary, faults = run_checked(name, **options)
        typer.echo(summary)
        if faults:
            raise typer.Exit(1)

    command.__signature__ = inspect.signature(run)
    command.__doc__ = run.__doc__ or (load(name).__doc__ or "").strip().splitlines()[0]
    app.command(name)(command)


def register_all() -> None:
    """Add a command per benchmark. This loads the benchmark modules (and so MuJoCo): the
    `touchline` command calls it only for `touchline bench ...`."""
    if not getattr(app, "registered_benchmarks", False):
        for name in available():
            _register(name)
        app.registered_benchmarks = True


@app.command("all")
def run_all() -> None:
    """Every benchmark in tests/bench with its default options (or its module's `IN_ALL` options,
    e.g. a one-minute soak); the summaries come last."""
    results = [run_checked(name, **(getattr(load(name), "IN_ALL", None) or {})) for name in available()]
    typer.echo("\n".join(summary for summary, _ in results))
    if any(faults for _, faults in results):
        raise typer.Exit(1)
