"""`touchline colortable`: train the default colortable from the simulator's ground truth, show one.

    touchline colortable train [--scenes 96] [--frames 4] [--seed 10000] [--out configs/vision/colortable.raw]
    touchline colortable show configs/vision/colortable.raw

`train` renders random training scenes (sim/colortable_training.py; seeds >= 10_000, never a
benchmark's) with a progress bar, trains the table (runtime/vision/train.py) and writes the
`.raw` and its `.toml` side file atomically. MuJoCo is imported only inside `train`, so the other
commands (and `touchline shm`) start without it.
"""
from __future__ import annotations

import time
from pathlib import Path

import typer

from runtime.config import ConfigError

app = typer.Typer(no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False,
                  help="Train and inspect colortables (colour look-up tables of the vision).")

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "configs" / "vision" / "colortable.raw"


def _entries_table(title: str, rows: list[tuple[str, ...]], headers: tuple[str, ...]):
    from rich.table import Table

    t = Table(title=title, title_justify="left")
    for i, h in enumerate(headers):
        t.add_column(h, justify="left" if i == 0 else "right")
    for r in rows:
        t.add_row(*r)
    return t


@app.command("train", help="Train a colortable from sim ground truth over random training scenes.")
def train_cmd(
    scenes: int = typer.Option(96, min=1, max=10_000, help="number of random training scenes"),
    frames: int = typer.Option(4, min=1, max=100, help="views per scene (each a top and a bottom frame)"),
    seed: int = typer.Option(10_000, min=10_000, max=2**31 - 1 - 10_000,
                             help="first scene seed (training seeds are >= 10000; benchmarks use the seeds below)"),
    out: Path = typer.Option(DEFAULT_OUT, help="the .raw file to write (its .toml side file goes beside it)"),
) -> None:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from sim.colortable_training import train_colortable

    if out.suffix != ".raw":
        typer.echo(f"error: --out {out}: a colortable file ends in .raw (its side file is the .toml beside it)", err=True)
        raise typer.Exit(2)
    console = Console()
    t0 = time.perf_counter()
    with Progress(TextColumn("[progress.description]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=console) as progress:
        task = progress.add_task("rendering frames", total=scenes * frames * 2)

        def step(done: int, total: int) -> None:
            progress.update(task, completed=done)
            if done == total:
                progress.update(task, description="training (seeds, Gaussian mixtures)")

        try:
            result = train_colortable(scenes, frames, seed, progress=step, details=True)
        except (ValueError, ConfigError) as err:
            typer.echo(f"error: {err}", err=True)
            raise typer.Exit(2) from None
    table = result.colortable
    try:
        table.write(out, source=table.meta.source if table.meta else "")
    except OSError as err:
        typer.echo(f"error: cannot write {out}: {err.strerror}", err=True)
        raise typer.Exit(1) from None
    entries = table.entries()
    rows = [(name, f"{result.samples.get(name, 0):,}", f"{entries.get(name, 0):,}")
            for name in ["background", *(table.meta.classes if table.meta else [])]]
    rows[0] = ("background (0)", rows[0][1], f"{int((table.lut == 0).sum()):,}")
    console.print(_entries_table(f"{out} ({len(table.lut)} entries)", rows, ("class", "samples", "table entries")))
    console.print(f"{result.frames} frames from {scenes} scenes (seeds {seed}..{seed + scenes - 1}) "
                  f"in {time.perf_counter() - t0:.1f} s; wrote {out} and {out.with_suffix('.toml')}")


@app.command("show", help="Print a colortable's side file and its entries per class.")
def show_cmd(path: Path = typer.Argument(..., help="a .raw colortable (its .toml side file is read if present)")) -> None:
    from rich.console import Console

    from runtime.vision.colortable import Colortable, ColortableError, side_file

    try:
        table = Colortable.read(path)
    except ColortableError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    console = Console()
    side = side_file(path)
    if table.meta is None:
        console.print(f"{path}: no side file ({side} is missing)")
    else:
        console.print(f"[bold]{side}[/bold]")
        console.print(side.read_text(), markup=False, highlight=False)
    entries = table.entries()
    rows = [(name, f"{n:,}", f"{100 * n / len(table.lut):.2f} %") for name, n in entries.items()]
    rows.append(("none (0)", f"{int((table.lut == 0).sum()):,}", f"{100 * (table.lut == 0).mean():.2f} %"))
    mixed = int((table.lut & (table.lut - 1) != 0).sum())
    if mixed:
        rows.append(("several bits", f"{mixed:,}", f"{100 * mixed / len(table.lut):.2f} %"))
    console.print(_entries_table(f"{path} ({len(table.lut)} entries)", rows, ("label", "entries", "share")))
