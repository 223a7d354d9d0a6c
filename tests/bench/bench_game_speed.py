"""Game speed: the CPU real-time factor of the 10-robot 5 v 5 game on oracle percepts (the game
scene, configs/scenes/game.toml), headless, in playing.

The robots get `ready_s` of ready (they walk to their kick-off positions), a moment of set, then
`seconds` of playing are timed. CPU seconds (time.process_time) are the figure that counts: on a
shared machine wall time also measures the neighbours. Issue #16's bar is rtf_oracle >= 1.0, its
aim 3 (`touchline bench game` reports the same figure with the game's other results; this one is
only the speed, with the ticks' CPU split into physics, oracle percepts and the rest).

Summary: `game_speed rtf_cpu= rtf_wall= ms_per_tick= physics_ms= oracle_ms= other_ms= ticks=`.
"""
import time


from harness import LOG, physics_and_oracle_cpu, to_playing
from sim.game import Game
from sim.world import TICK_S

QUICK = {"seconds": 0.5, "ready_s": 0.5}  # tests/server/test_bench_faults.py

def run(seconds: float = 10.0, ready_s: float = 10.0) -> str:
    """Time `seconds` of playing of the 10-robot oracle game (after `ready_s` of ready)."""
    ticks = max(1, round(seconds / TICK_S))
    # the robots' software binds its percept source when it is installed: time it from the start
    with physics_and_oracle_cpu() as spent:
        with Game("game") as g:
            LOG.watch(g.world)
            try:
                to_playing(g, ready_s)
                spent.update(physics=0.0, oracle=0.0)
                cpu, wall = time.process_time(), time.perf_counter()
                g.step(ticks)
                cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
            finally:
                LOG.collect(g.world)
    sim_s = ticks * TICK_S
    per_tick = lambda s: 1e3 * s / ticks  # noqa: E731
    print(f"game speed: {ticks} ticks of playing, 10 robots on oracle percepts: {sim_s / cpu:.2f}x real time "
          f"in CPU seconds ({sim_s / wall:.2f}x wall); per tick {per_tick(cpu):.1f} ms CPU: physics "
          f"{per_tick(spent['physics']):.1f}, oracle percepts {per_tick(spent['oracle']):.1f}, the rest "
          f"(walk, world model, behaviour, shm) {per_tick(cpu - spent['physics'] - spent['oracle']):.1f}")
    return (f"game_speed rtf_cpu={sim_s / cpu:.2f} rtf_wall={sim_s / wall:.2f} ms_per_tick={per_tick(cpu):.2f} "
            f"physics_ms={per_tick(spent['physics']):.2f} oracle_ms={per_tick(spent['oracle']):.2f} "
            f"other_ms={per_tick(cpu - spent['physics'] - spent['oracle']):.2f} ticks={ticks}")


if __name__ == "__main__":
    print(run())
