"""`touchline run`: the scene headless, with a line per second of what happens.

The robots run their software (sim.software, the same factory as `touchline serve`) and the
world publishes its shared memory, so `touchline shm` can watch from another terminal.
"""
from __future__ import annotations

import os
import time

import typer

from runtime.config import ConfigError


def run(
    scene: str = typer.Option("default", help="scene name in configs/scenes, or a .toml path"),
    seconds: float = typer.Option(0.0, min=0.0, help="simulated seconds to run; 0 runs until Ctrl-C"),
    realtime: bool = typer.Option(True, help="pace the simulation to the wall clock (--no-realtime: as fast as possible)"),
    ns: str = typer.Option(os.environ.get("TOUCHLINE_SHM_NS", "default"),
                           help="shared-memory namespace for `touchline shm` readers"),
    robots: str = typer.Option(None, help="inprocess or process (one OS process per robot, reaching the "
                               "simulator only through shared memory); default: the scene's"),
) -> None:
    from sim.publish import ShmPublisher
    from sim.software import install_software
    from sim.world import TICK_S, World

    from sim.scene import load_scene

    if robots not in (None, "inprocess", "process"):
        typer.echo(f"error: --robots must be inprocess or process, got {robots!r}", err=True)
        raise typer.Exit(2)
    try:
        config = load_scene(scene)
        if robots is not None:
            config = config.model_copy(update={"scene": config.scene.model_copy(update={"robots": robots})})
        world = World(config)
    except ConfigError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    with world, ShmPublisher(world, ns), install_software(world, ns) as software:
        faults_seen = 0
        typer.echo(f"scene {world.scene.scene.name!r}: {world.scene.scene.description}")
        typer.echo(f"robots: {', '.join(world.robot_ids)}; shared memory namespace {ns!r} "
                   f"(try `touchline shm ls` in another terminal)")
        fallen: set[str] = set()
        wall0 = time.perf_counter()
        last_report_tick = 0
        last_report_wall = wall0
        try:
            while seconds == 0 or world.time_s < seconds - 1e-9:
                world.step(1)
                for t, rid, err, _ in world.faults[faults_seen:]:
                    typer.echo(f"[{t:7.2f} s] {rid}'s software stopped: {err}", err=True)
                faults_seen = len(world.faults)
                for rid in world.robot_ids:
                    down = world.torso_upright(rid) < 0.5
                    if down and rid not in fallen:
                        typer.echo(f"[{world.time_s:7.2f} s] {rid} fell")
                        fallen.add(rid)
                    elif not down and rid in fallen:
                        typer.echo(f"[{world.time_s:7.2f} s] {rid} is up again")
                        fallen.discard(rid)
                if realtime:
                    ahead = world.time_s - (time.perf_counter() - wall0)
                    if ahead > 0:
                        time.sleep(ahead)
                if world.tick - last_report_tick >= 100:
                    now = time.perf_counter()
                    rtf = (world.tick - last_report_tick) * TICK_S / (now - last_report_wall)
                    bx, by, _ = world.ball_position()
                    missed = ""
                    if hasattr(software, "stats"):  # robot processes: ticks they missed (slow_robot "skip")
                        misses = {rid: v["misses"] for rid, v in software.stats().items() if v["misses"]}
                        missed = f", missed ticks {misses}" if misses else ""
                    typer.echo(f"[{world.time_s:7.2f} s] real-time factor {rtf:5.2f}, "
                               f"{len(world.robot_ids) - len(fallen)}/{len(world.robot_ids)} robots upright, "
                               f"ball at ({bx:+.2f}, {by:+.2f}) m{missed}")
                    last_report_tick, last_report_wall = world.tick, now
        except KeyboardInterrupt:
            typer.echo("stopped")
