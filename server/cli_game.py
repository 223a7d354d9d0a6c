"""`touchline game` (a refereed game headless) and `touchline scenario` (placed situations, pass/fail).

    touchline game --seed 7 --minutes 2 --opponent static --json result.json
    touchline scenario penalty_kick --seed 3
    touchline scenario --all          # every scenario; exit 1 if one fails
    touchline scenario --list

The game runs through sim.game.Game with the automatic referee in charge of the flow (ready, the
whistle, half time, the end); a rich progress bar shows the game clock, the score and the
real-time factor; at the end the score, a statistics table per team and per robot, and (with
--json) the whole result (sim.game.Game.result) written atomically.
"""
from __future__ import annotations

import json
import time

import typer

from runtime.config import ConfigError


def _speed(value: str) -> float | None:
    if value == "max":
        return None
    try:
        factor = float(value)
    except ValueError:
        raise typer.BadParameter(f"--speed must be max or a real-time factor such as 1 or 0.5, got {value!r}") from None
    if not 0.01 <= factor <= 100:
        raise typer.BadParameter(f"--speed factor must be within 0.01 .. 100, got {factor}")
    return factor


def game(
    seed: int = typer.Option(None, help="seed of the whole game (default: the scene's)"),
    minutes: float = typer.Option(10.0, min=0.17, max=60.0, help="length of a half in minutes (2013: 10)"),
    halves: int = typer.Option(2, min=1, max=2, help="1 or 2 halves"),
    perception: str = typer.Option("oracle", help="oracle (ground-truth percepts with noise) or vision (rendered "
                                   "camera images; slow)"),
    speed: str = typer.Option("max", help="max (as fast as the machine goes) or a real-time factor, e.g. 1"),
    opponent: str = typer.Option("ours", help="the red team: ours, static (stands still) or params:<file or folder> "
                                 "(our software with another behaviour parameter set)"),
    json_path: str = typer.Option(None, "--json", help="write the result as JSON to this file"),
    scene: str = typer.Option("game", help="scene name in configs/scenes, or a .toml path"),
    ready_s: float = typer.Option(45.0, min=5.0, max=600.0, help="ready time in seconds (2013: 45)"),
    break_s: float = typer.Option(10.0, min=0.0, max=600.0, help="half-time break in simulated seconds "
                                  "(2013: 600; nothing happens in it)"),
    message_budget: int = typer.Option(None, min=0, max=65534, help="team messages each team may send in the game "
                                       "(today's rules: 1200 for two 10 min halves; 0: none, the 2013 rules; "
                                       "default: configs/game/gamecontroller.toml)"),
    events: bool = typer.Option(False, help="print the game's events (goals, penalties, ...) as they happen"),
    record: str = typer.Option(None, "--record", help="record the game to this MCAP file (touchline log info FILE; "
                               "opens in Foxglove or Lichtblick)"),
    record_tables: str = typer.Option("all", help="with --record: the blackboard tables, all or a comma list"),
    robots: str = typer.Option(None, help="inprocess (every robot's software in this process, deterministic) or "
                               "process (one OS process per robot, through shared memory; the same game for a "
                               "seed); default: the scene's"),
) -> None:
    """A refereed 5 v 5 game headless; the score and statistics at the end."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from sim.game import Game

    if perception not in ("oracle", "vision"):
        raise typer.BadParameter(f"--perception must be oracle or vision, got {perception!r}")
    factor = _speed(speed)
    console = Console(stderr=True)
    try:
        g = Game(scene, seed=seed, opponent=opponent, halves=halves, half_s=minutes * 60.0, ready_s=ready_s,
                 half_time_s=break_s, perception=perception, message_budget=message_budget, robots=robots)
    except (ConfigError, ValueError) as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    recorder = None
    if record:
        from server.cli_log import record_options
        from sim.log.recorder import Recorder

        try:
            recorder = Recorder(g, record, record_options(record_tables, 10.0, False))
        except ValueError as err:
            g.close()
            typer.echo(f"error: {err}", err=True)
            raise typer.Exit(2) from None
    quiet = {"touch", "fall", "role", "gamecontroller"}
    if events:
        g.event_listeners.append(lambda e: console.print(f"[{e.time_s:7.2f} s] {e.message}")
                                 if e.kind not in quiet else None)
    half_s = minutes * 60.0
    total = halves * half_s
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    with g, Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                     TimeElapsedColumn(), console=console, transient=False) as bar:
        task = bar.add_task("starting", total=total)

        def progress(g: Game) -> None:
            gc = g.gc
            played = (0.0 if gc.first_half else half_s) + (half_s - gc.clock_s)
            wall = time.perf_counter() - wall0
            rtf = g.time_s / wall if wall > 0 else 0.0
            s = gc.score
            clock = int(gc.clock_s)
            bar.update(task, completed=min(total, played),
                       description=f"half {1 if gc.first_half else 2} {clock // 60:02d}:{clock % 60:02d} "
                                   f"{gc.state:8s} blue {s['blue']} : {s['red']} red  sim {g.time_s:6.0f} s  "
                                   f"rtf {rtf:4.2f}")
            if factor is not None:
                ahead = g.time_s / factor - (time.perf_counter() - wall0)
                if ahead > 0:
                    time.sleep(ahead)

        try:
            g.play(on_progress=progress, every_ticks=50)
        except KeyboardInterrupt:
            console.print("stopped: the result so far")
        wall = time.perf_counter() - wall0
        cpu = time.process_time() - cpu0
        result = g.result()
        if recorder is not None:
            from server.cli_log import report

            stats = recorder.close()
            report(stats, record)
            result["recording"] = {"path": record, "written": stats.written_total, "dropped": stats.dropped_total,
                                   "error": stats.error}
    result["wall_s"] = round(wall, 2)
    result["cpu_s"] = round(cpu, 2)
    result["rtf_wall"] = round(result["time_s"] / wall, 3) if wall > 0 else None
    result["rtf_cpu"] = round(result["time_s"] / cpu, 3) if cpu > 0 else None
    result["events"] = [e.to_dict() for e in g.events if e.kind not in ("touch",)]
    print_result(result)
    if json_path:
        from runtime.config import write_atomic

        write_atomic(json_path, json.dumps(result, indent=1, default=float) + "\n", keep_backup=False)
        typer.echo(f"result: {json_path}")
    if result["faults"]:
        raise typer.Exit(1)


def print_result(result: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    s = result["score"]
    console.print(f"[bold]final score: blue {s['blue']} : {s['red']} red[/bold]   ({result['halves']} half/halves, "
                  f"{result['time_s']:.0f} s simulated, opponent {result['opponent']}, seed {result['seed']})")
    stats = result["stats"]
    teams = stats["teams"]
    t = Table(title="statistics")
    t.add_column("")
    t.add_column("blue", justify="right")
    t.add_column("red", justify="right")
    rows = [("goals", "goals"), ("goals per half", "goals_per_half"), ("shots on goal", "shots_on_goal"),
            ("possession %", "possession_pct"), ("touches", "touches"), ("falls", "falls"),
            ("penalties", "penalties"), ("role changes", "role_changes"),
            ("role changes (team play)", "team_role_changes"), ("localisation error m", "loc_error_m"),
            ("heading error deg", "loc_heading_error_deg"), ("flips corrected", "flips")]
    for label, key in rows:
        t.add_row(label, *("–" if teams[c][key] is None else str(teams[c][key]) for c in ("blue", "red")))
    msgs = result.get("team_messages")
    if msgs:
        t.add_row("team messages", *(str(msgs[c]["messages"]) + ("" if msgs[c]["budget_left"] is None
                                     else f" ({msgs[c]['budget_left']} left)") for c in ("blue", "red")))
    console.print(t)
    for c in ("blue", "red"):
        if msgs and msgs[c]["fault"]:
            console.print(f"[red]{c} broke the team-message rules[/red]: {msgs[c]['fault']} (score reset to 0)")
    r = Table(title="robots")
    for col in ("robot", "touches", "shots", "goals", "falls", "penalties", "role changes", "loc err m",
                "longest still s"):
        r.add_column(col, justify="right")
    for rid, v in stats["robots"].items():
        r.add_row(rid, str(v["touches"]), str(v["shots"]), str(v["goals"]), str(v["falls"]), str(v["penalties"]),
                  str(v["role_changes"]), "–" if v["loc_error_m"] is None else f"{v['loc_error_m']:.2f}",
                  f"{v['still_max_s']:.0f}")
    console.print(r)
    procs = result.get("robot_processes")
    if procs:
        missed = {rid: v["misses"] for rid, v in procs.items() if v["misses"]}
        console.print(f"robot processes: {len(procs)}, ticks answered {sum(v['ticks'] for v in procs.values())}, "
                      + (f"[yellow]missed ticks[/yellow] {missed}" if missed else "no tick missed"))
    for f in result["faults"]:
        console.print(f"[red]FAULT[/red] at {f['time_s']:.2f} s: {f['robot']}'s software stopped: {f['error']}")
    if result.get("rtf_cpu"):
        console.print(f"real-time factor {result['rtf_cpu']:.2f} (CPU time), {result['rtf_wall']:.2f} (wall)")


def scenario(
    name: str = typer.Argument(None, help="the scenario to run (see --list)"),
    all_: bool = typer.Option(False, "--all", help="run every scenario"),
    list_: bool = typer.Option(False, "--list", help="list the scenarios"),
    seed: int = typer.Option(1, help="seed of the scenario"),
    json_path: str = typer.Option(None, "--json", help="write the results as JSON to this file"),
) -> None:
    """Run placed game situations with a pass/fail verdict (sim/scenarios)."""
    from sim.scenarios import get_scenario, list_scenarios, run_scenario

    if list_:
        for sc in list_scenarios():
            typer.echo(f"{sc.name:22s} {sc.description} (up to {sc.timeout_s:.0f} s)")
        return
    if all_ == (name is not None):
        raise typer.BadParameter("give a scenario NAME or --all (or --list)")
    names = [sc.name for sc in list_scenarios()] if all_ else [name]
    if not all_:
        try:
            get_scenario(name)
        except KeyError as err:
            typer.echo(f"error: {err.args[0]}", err=True)
            raise typer.Exit(2) from None
    results = []
    for n in names:
        r = run_scenario(n, seed=seed)
        results.append(r)
        verdict = "PASS" if r.passed else "FAIL"
        typer.echo(f"{verdict} {n}: {r.message} ({r.sim_s:.1f} s simulated, {r.wall_s:.1f} s wall)")
        if r.figures:
            typer.echo("     " + ", ".join(f"{k}={v}" for k, v in r.figures.items() if k != "traceback"))
        if "traceback" in r.figures:
            typer.echo(r.figures["traceback"], err=True)
    passed = sum(r.passed for r in results)
    typer.echo(f"scenarios passed={passed}/{len(results)}")
    if json_path:
        from runtime.config import write_atomic

        write_atomic(json_path, json.dumps([r.to_dict() for r in results], indent=1, default=float) + "\n",
                     keep_backup=False)
    if passed < len(results):
        raise typer.Exit(1)
