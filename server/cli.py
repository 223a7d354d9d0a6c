"""The `touchline` command. Each subcommand group lives next to the code it drives."""
from __future__ import annotations

import sys

import typer

app = typer.Typer(
    help="Touchline: a development environment for soccer-playing NAO robots.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _register(argv: list[str]) -> None:
    from runtime.shm.cli import app as shm_app
    from server.cli_batch import app as batch_app
    from server.cli_bench import app as bench_app, register_all
    from server.cli_colortable import app as colortable_app
    from server.cli_game import game, scenario
    from server.cli_log import app as log_app, record
    from server.cli_run import run
    from server.cli_serve import serve
    from server.cli_top import top
    from server.cli_tune import app as tune_app

    if argv[1:2] == ["bench"]:
        register_all()  # imports the benchmarks and MuJoCo: only when they are asked for

    app.add_typer(shm_app, name="shm", help="Inspect the shared-memory blackboard of running robots.")
    app.add_typer(bench_app, name="bench", help="Run a benchmark from tests/bench and print its figures.")
    app.add_typer(batch_app, name="batch", help="Run many seeded games, scenarios or benchmarks at once on Ray "
                  "(local, or a cluster by --address); compare two batches.")
    app.add_typer(colortable_app, name="colortable", help="Train and inspect colortables (sim ground truth -> .raw).")
    app.add_typer(log_app, name="log", help="Look into MCAP recordings: info, export a channel, cut a time range, "
                  "run the vision on logged frames, replay them into a live robot (camsim).")
    app.add_typer(tune_app, name="tune", help="Search walk or behaviour parameters with Optuna on Ray "
                  "(trials pruned early); save the best as a preset.")
    app.command("record", help="Run a scene or a game headless and record it to an MCAP file.")(record)
    app.command("run", help="Run a scene headless and print what happens.")(run)
    app.command("serve", help="Start the dashboard server (simulation, REST API, streams, web app).")(serve)
    app.command("game", help="Play a refereed 5 v 5 game headless; score and statistics at the end.")(game)
    app.command("top", help="Live view of the running simulators' robot processes (CPU, tick rate, lag, "
                "missed ticks, frame rate, state); --once prints one table.")(top)
    app.command("scenario", help="Run placed game situations (sim/scenarios) with a pass/fail verdict.")(scenario)


def main() -> None:
    _register(sys.argv)
    app()


if __name__ == "__main__":
    main()
