"""`touchline tune walk|behaviour`: parameter search with Optuna, trials as Ray tasks (sim/batch/tune.py).

    touchline tune walk --objective "fwd, falls_random==0" --trials 200 --start configs/walk/default.toml
    touchline tune walk --params "tStep,bodyHeight=0.28:0.32" --trials 16 --workers 2 --name fast
    touchline tune walk --resume fast                   # continue an interrupted study
    touchline tune behaviour --objective points_rate --trials 20 --games-per-trial 3 --minutes 1

Each finished trial prints one line; the study is in <out>/<id>.study.json (the dashboard's Batches
panel), <out>/<id>.db (Optuna's storage) and <out>/<id>.html (the report); the best parameters are
saved as configs/walk/tuned-<id>.toml or configs/behaviour/tuned-<id>/player.toml (--preset NAME),
never over an existing one without --force, and not at all when no trial beat the start (trial 0); the
saved preset's full path is printed. Bad input, or a Ray address that cannot be reached, exits 2 with
one message before any file is written. An interrupted study prints the command that resumes it.
"""
from __future__ import annotations

import time

import typer

app = typer.Typer(no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False,
                  help="Search walk or behaviour parameters with Optuna on Ray; save the best as a preset.")

_OBJ_HELP = ("the metric to maximise (NAME or max:NAME) or minimise (min:NAME or -NAME), then constraints "
             "NAME==v, NAME<=v, NAME>=v after commas (a trial that breaks one is infeasible)")


def _fail(err: Exception) -> None:
    typer.echo(f"error: {err}", err=True)
    raise typer.Exit(2)


def _run(make, workers: int | None, address: str | None) -> None:
    """Check the input (make() writes nothing), connect to Ray, then create or open the study's files:
    a bad input or a Ray that cannot be reached leaves no file behind."""
    from contextlib import ExitStack

    from sim.batch.cluster import ray_session
    from sim.batch.tune import TuneError

    if workers is not None and workers < 1:
        _fail(ValueError(f"--workers must be at least 1, got {workers}"))
    try:
        open_study = make()
    except TuneError as err:
        _fail(err)
    with ExitStack() as stack:
        try:
            info = stack.enter_context(ray_session(address, workers))
        except (ConnectionError, ValueError) as err:  # a bad address or none reachable
            _fail(err)
        study = open_study()
        _run_study(study, info, workers)


def _run_study(study, info, workers: int | None) -> None:
    typer.echo(f"study {study.s.id}: {study.s.target}, objective {study.s.objective!r} "
               f"({study.objective.direction}), {study.s.n_trials} trials over "
               + ", ".join(f"{p.name} {p.lo:g}..{p.hi:g}" for p in study.space)
               + f"; files in {study.out}")
    t0 = time.perf_counter()
    typer.echo(f"ray: {info.address}, {info.workers} CPUs")
    try:
        result = study.run(workers=info.workers if workers is None else min(workers, info.workers))
    except KeyboardInterrupt:
        raise typer.Exit(130) from None
    start = next((t for t in result["trials"] if t.get("start") and t["state"] == "complete"), None)
    best = result["best"]
    counts = {s: sum(1 for t in result["trials"] if t["state"] == s) for s in ("complete", "pruned", "fail")}
    typer.echo(f"tune {study.s.target} id={study.s.id} trials={len(result['trials'])} complete={counts['complete']} "
               f"pruned={counts['pruned']} failed={counts['fail']} "
               f"start={start['value'] if start else float('nan'):.4g} "
               f"best={best['value'] if best else float('nan'):.4g} (trial {best['number'] if best else '-'}) "
               f"wall_s={time.perf_counter() - t0:.0f} preset={_full(result['preset'])} "
               f"report={study.html_path.resolve()}")


def _full(preset: str | None) -> str:
    """The saved preset's full path (it may be in the repository's configs while --out is elsewhere)."""
    from sim.batch.tune import _abs

    return str(_abs(preset).resolve()) if preset else "-"


@app.command("walk")
def walk(
    objective: str = typer.Option("fwd, falls_random==0", help=_OBJ_HELP + "; metrics: fwd, back, side, turn, "
                                  "track_min, odo_err_max, falls_pattern, falls_random, stuck"),
    trials: int = typer.Option(None, help="number of trials, at least 1 (default 200; with --resume: the new total)"),
    start: str = typer.Option("configs/walk/default.toml", help="the preset the search starts from (trial 0) and "
                              "takes the untuned parameters from"),
    params: str = typer.Option(None, help="parameters to tune, comma-separated, each NAME or NAME=LO:HI within the "
                               "schema's range (default: tStep,tZmp,bodyHeight,stepHeight,supportX,velLimitXFwd,"
                               "stanceLimitXFwd)"),
    around: float = typer.Option(None, help="search each parameter without LO:HI only within the start value "
                                 "± this fraction of its schema range (e.g. 0.15: a local search near a working "
                                 "preset); default: the whole schema range"),
    stage_s: str = typer.Option("3,10", help="seconds each walk pattern is measured, per stage (comma-separated)"),
    random_s: str = typer.Option("6,30", help="seconds of random commands, per stage"),
    workers: int = typer.Option(None, help="trials at once (local Ray: its CPUs; default all cores)"),
    address: str = typer.Option(None, help="a Ray cluster (ray://host:port or host:port; default RAY_ADDRESS, "
                                "else a local Ray)"),
    name: str = typer.Option(None, help="study id (default walk-<UTC time>)"),
    out: str = typer.Option(None, help="folder of the study files (default batches/)"),
    seed: int = typer.Option(0, help="seed of the sampler and of the random commands"),
    preset: str = typer.Option(None, help="name of the saved preset in configs/walk (default tuned-<id>)"),
    presets_dir: str = typer.Option(None, help="save the preset in this folder instead of configs/walk"),
    force: bool = typer.Option(False, help="replace an existing preset"),
    prune: bool = typer.Option(True, help="prune trials worse than the median after a stage"),
    resume: str = typer.Option(None, help="continue the study with this id (its settings are kept)"),
) -> None:
    """Search walk parameters (configs/walk presets) over the schema's ranges; save the best as a preset."""
    from sim.batch.tune import TuneStudy, parse_stages

    def make():
        if resume:
            return TuneStudy.prepare_resume(resume, out, n_trials=trials, target="walk", log=typer.echo)
        return TuneStudy.prepare("walk", objective, 200 if trials is None else trials, start=start, params=params, name=name, out=out,
                                seed=seed, stages=parse_stages(stage_s, random_s), preset=preset, around=around,
                                presets_dir=presets_dir, force=force, prune=prune, log=typer.echo)

    _run(make, workers, address)


@app.command("behaviour")
def behaviour(
    objective: str = typer.Option("points_rate", help=_OBJ_HELP + "; metrics: points_rate (win 1, draw 1/2, "
                                  "loss 0, per game), win_rate (wins / games, as in batch), goal_diff, goals_for, "
                                  "goals_against, shots, falls, touches"),
    trials: int = typer.Option(None, help="number of trials, at least 1 (default 20; with --resume: the new total)"),
    games_per_trial: int = typer.Option(3, help="seeded games per trial (the same seeds for every trial); "
                                        "each game is a stage the pruner looks at"),
    minutes: float = typer.Option(1.0, min=0.17, max=60.0, help="length of each game (one half), minutes"),
    ready_s: float = typer.Option(10.0, min=1.0, max=120.0, help="ready time before each game's kick-off, s"),
    opponent: str = typer.Option("static", help="the red team: static, ours (default parameters) or "
                                 "params:<file or folder>"),
    start: str = typer.Option("configs/behaviour/player.toml", help="the player.toml the search starts from"),
    params: str = typer.Option(None, help="parameters to tune, comma-separated group.name or NAME=LO:HI (default: "
                               "approach.max_speed_m_s,approach.kick_x_m,approach.align_deg,aim.post_frac,"
                               "aim.tolerance_m)"),
    around: float = typer.Option(None, help="search each parameter without LO:HI only within the start value "
                                 "± this fraction of its schema range; default: the whole schema range"),
    workers: int = typer.Option(None, help="trials at once"),
    address: str = typer.Option(None, help="a Ray cluster (default RAY_ADDRESS, else a local Ray)"),
    name: str = typer.Option(None, help="study id (default behaviour-<UTC time>)"),
    out: str = typer.Option(None, help="folder of the study files (default batches/)"),
    seed: int = typer.Option(0, help="seed of the sampler; the games use seeds seed+1 .. seed+games"),
    preset: str = typer.Option(None, help="folder name in configs/behaviour for the best player.toml "
                               "(default tuned-<id>)"),
    presets_dir: str = typer.Option(None, help="save it under this folder instead of configs/behaviour"),
    force: bool = typer.Option(False, help="replace an existing saved parameter file"),
    prune: bool = typer.Option(True, help="prune trials worse than the median after a game"),
    resume: str = typer.Option(None, help="continue the study with this id"),
) -> None:
    """Search behaviour parameters (a player.toml) against a fixed opponent over seeded short games."""
    from sim.batch.tune import TuneStudy

    def make():
        if resume:
            return TuneStudy.prepare_resume(resume, out, n_trials=trials, target="behaviour", log=typer.echo)
        return TuneStudy.prepare("behaviour", objective, 20 if trials is None else trials, start=start, params=params, name=name, out=out,
                                seed=seed, games_per_trial=games_per_trial, minutes=minutes, ready_s=ready_s,
                                opponent=opponent, preset=preset, presets_dir=presets_dir, force=force, prune=prune,
                                around=around,
                                log=typer.echo)

    _run(make, workers, address)
