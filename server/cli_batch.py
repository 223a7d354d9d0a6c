"""`touchline batch`: many seeded games, scenarios or benchmark runs at once on Ray (issue 19).

    touchline batch games --n 40 --seeds 1-40 --minutes 5 --perception oracle [--opponent static]
    touchline batch scenarios --all --repeat 10          # or: scenarios kickoff_shot penalty_kick
    touchline batch bench walk --params 'configs/walk/*.toml' [--set seconds=5]
    touchline batch show batches/games-....json
    touchline batch compare A.json B.json                # did B (the change) help against A?
    touchline batch resume batches/games-....json        # or any of the above with --resume FILE

Common options: --address (ray://host:port or host:port of a cluster's GCS; default RAY_ADDRESS,
else a private local Ray with --workers CPUs), --workers (tasks at once), --timeout-s (per task),
--out (the directory of the results, default batches/), --name (the batch id), --resume FILE.
The batch file (batches/<id>.json + .csv, /work/batch-formats.md) is written after every task; a
live progress bar shows tasks done, running, failed and the time left; at the end a table of
every metric with its 95 % interval. Exit status: 0 all ok, 1 some task failed, 2 bad input,
130 interrupted (the file resumes).
"""
from __future__ import annotations

import glob
import inspect
import json
import sys
from pathlib import Path

import typer

from runtime.config import ConfigError

REPO = Path(__file__).resolve().parent.parent
OUT_DIR = REPO / "batches"

app = typer.Typer(no_args_is_help=True, help="Run many seeded games, scenarios or benchmarks on Ray; compare "
                  "batches.")


def fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


def parse_seeds(text: str, option: str = "--seeds") -> list[int]:
    """"1-40", "3,5,9-12" -> the seeds, in order, each once."""
    seeds: list[int] = []
    for part in text.replace(" ", "").split(","):
        if not part:
            continue
        try:
            if "-" in part:
                a, b = part.split("-", 1)
                lo, hi = int(a), int(b)
                if hi < lo:
                    fail(f"{option} {text!r}: the range {part} runs backwards (write {hi}-{lo})")
                if hi - lo >= 100000:
                    fail(f"{option} {text!r}: the range {part} has more than 100000 seeds")
                seeds.extend(range(lo, hi + 1))
            else:
                seeds.append(int(part))
        except ValueError:
            fail(f"{option} {text!r}: {part!r} is not a seed or a range such as 1-40 (seeds are whole numbers)")
    if not seeds:
        fail(f"{option} {text!r}: no seeds (write e.g. 1-40 or 3,5,9-12)")
    if any(not 0 <= s < 2**31 for s in seeds):
        fail(f"{option} {text!r}: seeds must be within 0 .. 2147483647")
    dup = sorted({s for s in seeds if seeds.count(s) > 1})
    if dup:
        fail(f"{option} {text!r}: seed {dup[0]} is given twice")
    return seeds


# -------------------------------------------------------------------------------------- common
ADDRESS = typer.Option(None, "--address", help="the Ray cluster: ray://host:port (Ray Client) or host:port "
                       "(the head's GCS, as `ray start --head` prints it); default RAY_ADDRESS, else a private "
                       "local Ray")
WORKERS = typer.Option(None, "--workers", min=1, max=4096, help="tasks at once (default: every CPU of the "
                       "machine, or of the cluster)")
TIMEOUT = typer.Option(None, "--timeout-s", min=1.0, max=7 * 86400.0, help="time limit per task in seconds "
                       "(default: from the task's length); a task over it is killed and retried once")
OUT = typer.Option(None, "--out", help="directory of the batch files (default: batches/ in the repository)")
NAME = typer.Option(None, "--name", help="the batch id and file name (default: <kind>-<UTC time>)")
RESUME = typer.Option(None, "--resume", help="a batch file to continue: its finished tasks are kept, the rest "
                      "(and failed ones) run; tasks of this command that it lacks are added")


def _launch(kind: str, tasks: list, *, address, workers, out, name, resume) -> None:
    from sim.batch.runner import extend, load_batch, new_batch

    try:
        if resume:
            batch = load_batch(resume)
            if batch.kind != kind and kind != "any":
                fail(f"--resume {resume}: a {batch.kind} batch, not {kind}")
            added = extend(batch, tasks)
            if added:
                typer.echo(f"{resume}: {added} new task(s) added", err=True)
        else:
            batch = new_batch(kind, tasks, out_dir=out or OUT_DIR, name=name, argv=["touchline", *sys.argv[1:]])
    except ValueError as err:
        fail(str(err))
    if not batch.tasks:
        fail("the batch has no tasks")
    run(batch, address=address, workers=workers)


def run(batch, *, address, workers) -> None:
    """Run the batch with a live progress bar; the summary table at the end."""
    from rich.console import Console
    from rich.markup import escape
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from sim.batch.cluster import ray_session
    from sim.batch.runner import run_batch

    from sim.batch.runner import code_differs, code_version

    if batch.pending() and batch.results:  # a resume: were the kept results made by this code?
        now = code_version()
        warning = code_differs(batch.code, now)
        if warning:
            typer.echo(f"warning: {batch.path}: {warning}", err=True)
        batch.code = {**now, "earlier": batch.code} if warning else now
    if not batch.pending():  # all finished: no Ray to start
        typer.echo(f"{batch.path}: nothing to run, all {len(batch.tasks)} task(s) are finished", err=True)
        show_file(batch.path)
        return
    EtaColumn = _eta_column()
    console = Console(stderr=True)
    skipped = len(batch.tasks) - len(batch.pending())
    if skipped:
        console.print(f"resuming {escape(str(batch.path))}: {skipped} finished task(s) kept, {len(batch.pending())} to run")
    try:
        session = ray_session(address, workers)
        info = session.__enter__()
    except (ConnectionError, ValueError) as err:
        fail(str(err))
    console.print(f"batch {escape(batch.id)}: {len(batch.pending())} task(s) on {escape(str(info.address))} "
                  f"({min(workers or info.workers, info.workers)} at once) -> {escape(str(batch.path))}")
    interrupted = False
    try:
        with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                      TextColumn("running {task.fields[running]}  failed {task.fields[failed]}"),
                      TimeElapsedColumn(), EtaColumn(), console=console) as bar:
            pid = bar.add_task(escape(batch.id), total=len(batch.tasks), completed=skipped, running=0, failed=0,
                               eta=None)

            def update(b, entry) -> None:
                failed = sum(1 for r in b.results.values() if r.get("status") != "ok")
                bar.update(pid, completed=len(b.results), running=len(b.running), failed=failed, eta=eta_inputs(b))
                if entry is not None and entry["status"] != "ok":
                    bar.console.print(failure_line(entry))

            run_batch(batch, info, workers=workers, on_update=update)
    except KeyboardInterrupt:
        interrupted = True
        import signal

        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the file says "interrupted"; let Ray shut down and the table print
    finally:
        session.__exit__(None, None, None)
    show_file(batch.path)
    if interrupted:
        typer.echo(f"interrupted: resume with  touchline batch resume {batch.path}", err=True)
        raise typer.Exit(130)
    if any(r.get("status") != "ok" for r in batch.results.values()):
        raise typer.Exit(1)


def eta_inputs(batch) -> dict:
    """What the ETA column needs of the batch now: the wall times of this run's finished tasks, the
    tasks still queued, the running ones' start times, the workers."""
    ids = {t.id for t in batch.tasks}
    walls = [r["wall_s"] for r in batch.results.values() if r.get("task") in ids and isinstance(r.get("wall_s"), (int, float))
             and r.get("status") == "ok"]
    since = [batch.running_since[i] for i in batch.running if i in batch.running_since]
    queued = max(0, len(batch.pending()) - len(batch.running))
    return {"walls": walls, "queued": queued, "since": since, "workers": batch.workers}


def _eta_column():
    from rich.progress import ProgressColumn
    from rich.text import Text

    class EtaColumn(ProgressColumn):
        """ETA from the finished tasks' mean wall time (sim.batch.results.eta_s), live between updates."""
        max_refresh = 1.0

        def render(self, task) -> Text:
            import time

            from sim.batch.results import eta_s

            x = task.fields.get("eta")
            if not x:
                return Text("ETA -:--:--", style="progress.remaining")
            now = time.monotonic()
            left = eta_s(x["walls"], x["queued"], [now - s for s in x["since"]], x["workers"])
            if left is None:
                return Text("ETA -:--:--", style="progress.remaining")
            m, sec = divmod(int(round(left)), 60)
            h, m = divmod(m, 60)
            return Text(f"ETA {h}:{m:02d}:{sec:02d}", style="progress.remaining")

    return EtaColumn


def failure_line(entry: dict) -> str:
    """The live line of a task that failed: its id and error are text, never rich markup (an
    error holding "[/x]" would raise MarkupError inside the progress callback)."""
    from rich.markup import escape

    return (f"[red]{escape(str(entry['status']))}[/red] {escape(str(entry['task']))} after "
            f"{entry.get('attempts')} attempt(s): {escape(str(entry.get('error')))}")


def show_file(path) -> None:
    from rich.console import Console
    from rich.markup import escape

    from sim.batch.results import failures_table, summary_table

    data = json.loads(Path(path).read_text())
    console = Console()
    console.print(summary_table(data))
    bad = failures_table(data)
    if bad is not None:
        console.print(bad)
    console.print(f"results: {escape(str(path))} and {escape(str(Path(path).with_suffix('.csv')))}")


# -------------------------------------------------------------------------------------- commands
@app.command("games")
def games(
    n: int = typer.Option(None, "--n", min=1, max=100000, help="number of games (seeds 1..N unless --seeds)"),
    seeds: str = typer.Option(None, "--seeds", help="the games' seeds: 1-40 or 3,5,9-12 (one game per seed)"),
    minutes: float = typer.Option(10.0, min=0.17, max=60.0, help="length of a half in minutes (2013: 10)"),
    halves: int = typer.Option(2, min=1, max=2, help="1 or 2 halves"),
    perception: str = typer.Option("oracle", help="oracle or vision"),
    opponent: str = typer.Option("ours", help="the red team: ours, static or params:<file or folder>"),
    ready_s: float = typer.Option(45.0, "--ready-s", min=5.0, max=600.0, help="ready time in seconds"),
    break_s: float = typer.Option(10.0, "--break-s", min=0.0, max=600.0, help="half-time break in seconds"),
    scene: str = typer.Option("game", help="scene name in configs/scenes, or a .toml path"),
    max_s: float = typer.Option(None, "--max-s", min=0.1, max=36000.0, help="stop each game after this many "
                                "simulated seconds (quick runs); default: to the end"),
    address: str = ADDRESS, workers: int = WORKERS, timeout_s: float = TIMEOUT, out: str = OUT, name: str = NAME,
    resume: str = RESUME,
) -> None:
    """Seeded refereed games headless, one per seed; blue is our team (metrics from its side)."""
    from sim.batch.tasks import game_task
    from sim.game import parse_opponent
    from sim.scene import load_scene

    if perception not in ("oracle", "vision"):
        fail(f"--perception must be oracle or vision, got {perception!r}")
    if seeds is not None:
        seed_list = parse_seeds(seeds)
        if n is not None and n != len(seed_list):
            fail(f"--n {n} but --seeds {seeds} gives {len(seed_list)} seed(s): give one of them, or both agreeing")
    elif n is not None:
        seed_list = list(range(1, n + 1))
    elif resume:
        seed_list = []
    else:
        fail("give --n N (seeds 1..N) or --seeds, e.g. --seeds 1-40")
    try:
        load_scene(scene)
        parse_opponent(opponent)
    except (ConfigError, ValueError, FileNotFoundError) as err:
        fail(str(err))
    tasks = [game_task(s, minutes=minutes, halves=halves, perception=perception, opponent=opponent,
                       ready_s=ready_s, break_s=break_s, scene=scene, max_s=max_s, timeout_s=timeout_s)
             for s in seed_list]
    _launch("games", tasks, address=address, workers=workers, out=out, name=name, resume=resume)


@app.command("scenarios")
def scenarios(
    names: list[str] = typer.Argument(None, help="the scenarios to run (touchline scenario --list)"),
    all_: bool = typer.Option(False, "--all", help="every scenario"),
    repeat: int = typer.Option(1, min=1, max=10000, help="runs of each scenario, seeds 1..N (or --seeds)"),
    seeds: str = typer.Option(None, "--seeds", help="the seeds of each scenario, e.g. 1-10"),
    address: str = ADDRESS, workers: int = WORKERS, timeout_s: float = TIMEOUT, out: str = OUT, name: str = NAME,
    resume: str = RESUME,
) -> None:
    """Placed game situations with a pass/fail verdict, each repeated with several seeds."""
    from sim.batch.tasks import scenario_task
    from sim.scenarios import list_scenarios

    known = [s.name for s in list_scenarios()]
    if all_ and names:
        fail("give scenario NAMES or --all, not both")
    if not all_ and not names and not resume:
        fail(f"give scenario NAMES or --all; scenarios: {', '.join(known)}")
    chosen = known if all_ else list(names or [])
    unknown = [x for x in chosen if x not in known]
    if unknown:
        fail(f"unknown scenario {unknown[0]!r}; scenarios: {', '.join(known)}")
    seed_list = parse_seeds(seeds) if seeds else list(range(1, repeat + 1))
    tasks = [scenario_task(x, s, timeout_s) for x in chosen for s in seed_list]
    _launch("scenarios", tasks, address=address, workers=workers, out=out, name=name, resume=resume)


def _option_value(bench: str, run, text: str) -> tuple[str, object]:
    if "=" not in text:
        fail(f"--set {text!r}: write KEY=VALUE, e.g. --set seconds=5")
    key, raw = text.split("=", 1)
    params = inspect.signature(run).parameters
    if key not in params:
        fail(f"--set {text!r}: bench {bench} has no option {key!r}; options: {', '.join(params)}")
    default = params[key].default
    kind = type(default) if default is not inspect.Parameter.empty and default is not None else str
    try:
        if kind is bool:
            if raw.lower() not in ("true", "false", "1", "0", "yes", "no"):
                raise ValueError
            return key, raw.lower() in ("true", "1", "yes")
        return key, kind(raw)
    except ValueError:
        fail(f"--set {text!r}: {key} must be a {kind.__name__}, got {raw!r}")


@app.command("bench")
def bench(
    bench_name: str = typer.Argument(..., metavar="NAME", help="the benchmark (tests/bench/bench_NAME.py)"),
    params: list[str] = typer.Option(None, "--params", help="walk parameter files (bench walk): one task per "
                                     "file; globs such as 'configs/walk/*.toml' are expanded"),
    set_: list[str] = typer.Option(None, "--set", help="a bench option for every task, KEY=VALUE (repeatable)"),
    repeat: int = typer.Option(1, min=1, max=10000, help="runs of each, seeds 1..N (or --seeds)"),
    seeds: str = typer.Option(None, "--seeds", help="the bench's seed option for each run, e.g. 1-5"),
    address: str = ADDRESS, workers: int = WORKERS, timeout_s: float = TIMEOUT, out: str = OUT, name: str = NAME,
    resume: str = RESUME,
) -> None:
    """Benchmark runs (touchline bench NAME), e.g. bench walk once per walk parameter file."""
    from sim.batch.tasks import bench_task, load_bench, walk_params_option

    try:
        run_fn = load_bench(bench_name).run
    except ValueError as err:
        fail(str(err))
    options = dict(_option_value(bench_name, run_fn, s) for s in (set_ or []))
    files: list[str] = []
    for pattern in params or []:
        hits = sorted(glob.glob(pattern)) if any(c in pattern for c in "*?[") else [pattern]
        if not hits:
            fail(f"--params {pattern!r}: no file matches")
        files.extend(hits)
    variants: list[dict] = [options]
    if files:
        if "params" not in inspect.signature(run_fn).parameters:
            fail(f"--params: bench {bench_name} has no params option (bench walk has)")
        try:
            variants = [{**options, "params": walk_params_option(f)} for f in files]
        except ValueError as err:
            fail(str(err))
    has_seed = "seed" in inspect.signature(run_fn).parameters
    seed_list = parse_seeds(seeds) if seeds else (list(range(1, repeat + 1)) if repeat > 1 or not has_seed else [None])
    try:
        tasks = [bench_task(bench_name, s, v, timeout_s) for v in variants for s in seed_list]
    except ValueError as err:
        fail(str(err))
    _launch("bench", tasks, address=address, workers=workers, out=out, name=name, resume=resume)


@app.command("resume")
def resume_cmd(
    path: str = typer.Argument(..., help="the batch file"),
    address: str = ADDRESS, workers: int = WORKERS,
) -> None:
    """Continue a batch from its file: finished tasks are kept, the others (and failed ones) run."""
    from sim.batch.runner import load_batch

    try:
        batch = load_batch(path)
    except ValueError as err:
        fail(str(err))
    run(batch, address=address, workers=workers)


@app.command("show")
def show(path: str = typer.Argument(..., help="a batch file")) -> None:
    """The summary table of a batch file (finished or still running)."""
    from sim.batch.runner import load_batch

    try:
        load_batch(path)
    except ValueError as err:
        fail(str(err))
    show_file(path)


@app.command("compare")
def compare_cmd(
    a: str = typer.Argument(..., help="the baseline batch file (A)"),
    b: str = typer.Argument(..., help="the batch with the change (B)"),
    json_path: str = typer.Option(None, "--json", help="write the comparison rows as JSON to this file"),
) -> None:
    """Did the change help? Per metric B − A with its 95 % interval (Welch; Newcombe for rates)."""
    from rich.console import Console

    from sim.batch.results import COMPARE_FORMAT, compare, compare_table, comparability, side
    from sim.batch.runner import load_batch

    data = []
    for p in (a, b):
        try:
            load_batch(p)
        except ValueError as err:
            fail(str(err))
        data.append(json.loads(Path(p).read_text()))
    refuse, warnings = comparability(data[0], data[1])
    if refuse:
        fail(f"{a} and {b}: {refuse}")
    rows = compare(data[0], data[1])
    if not rows:
        fail(f"{a} and {b} have no metric in common with an ok result")
    for w in warnings:
        typer.echo(f"warning: {w}", err=True)
    sides = {"a": side(data[0], a), "b": side(data[1], b)}
    console = Console()
    console.print(compare_table(rows, data[0]["id"], data[1]["id"]))
    for key in ("a", "b"):
        s = sides[key]
        typer.echo(f"{key.upper()} {s['path']}: {s['ok']} ok, {s['failed']} failed, {s['timeouts']} timeout(s) of "
                   f"{s['tasks']} task(s)")
    if json_path:
        from runtime.config import write_atomic

        out = {"format": COMPARE_FORMAT, "a": sides["a"], "b": sides["b"], "warnings": warnings, "rows": rows}
        write_atomic(json_path, json.dumps(out, indent=1, default=float) + "\n", keep_backup=False)
        typer.echo(f"comparison: {json_path}")
