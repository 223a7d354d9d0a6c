"""`touchline serve` as bench_stream starts it: the same command, except that every world the
server's session makes is watched by the benches' harness, so that TOUCHLINE_BENCH_FAULT injects
faults into the server's robots as it does into every benchmark world.

    PYTHONPATH=<repo> python tests/bench/stream_server.py serve --port 8123 --ns bench1

Without TOUCHLINE_BENCH_FAULT in the environment this is `touchline serve` unchanged. The server
reports each robot fault as an error event "<robot> stopped: <error>" (GET /api/events), which is
how bench_stream counts them.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import harness  # noqa: E402
from sim import game  # noqa: E402
from server.cli import main  # noqa: E402
from sim.world import World  # noqa: E402


def watched_world(scene) -> World:
    return harness.watch(World(scene))


game.World = watched_world  # the session's Game builds its worlds (first scene and reloads) with this

if __name__ == "__main__":
    main()
