"""What scenarios share: a game from a placed situation, and small measurements.

    with placed_game([("blue", 2, -1.0, 0.0, 0.0), ("red", 1, 4.3, 0.0, 180.0)], ball=(0.0, 0.0),
                     seed=seed) as g:        # a Game in playing, every robot's world model told its pose
        g.run_for(5.0)

Robots are (team, number, x, y, yaw_deg) or (team, number, x, y, yaw_deg, "static"): a static robot
has no perception and no behaviour (it stands; the scenario may drive its motion). The scene is
the game scene's field and robot with these robots and the ball; oracle percepts unless asked.
`state`: "playing" (the GameController goes initial → ready → set → playing before the first tick,
and after the first packet every perceiving robot's world model is told where it stands, as a
robot placed by hand in set is) or "set" (the referee whistles after its `whistle_after_s`).
"""
from __future__ import annotations

import math
from typing import Any

from sim.game import Game
from sim.gamecontroller import load_gamecontroller_params
from sim.referee import load_referee_params
from sim.scene import BallPlacement, RobotPlacement, SceneConfig, load_scene

POSE_SPREAD = (0.03, 0.03, math.radians(3.0))


def placed_scene(robots, ball=(0.0, 0.0), seed: int = 1, perception: str = "oracle",
                 name: str = "scenario") -> SceneConfig:
    base = load_scene("game")
    placements = []
    for r in robots:
        team, number, x, y, yaw = r[:5]
        static = len(r) > 5 and r[5] == "static"
        placements.append(RobotPlacement(team=team, number=number, pose=(x, y, yaw),
                                         **({"perception": "off", "behaviour": False} if static else {})))
    info = base.scene.model_copy(update={"name": name, "seed": seed, "perception": perception,
                                         "description": "a placed scenario"})
    return SceneConfig(scene=info, ball=BallPlacement(position_m=ball), robots=placements)


def placed_game(robots, ball=(0.0, 0.0), seed: int = 1, *, state: str = "playing", kicking: str = "blue",
                perception: str = "oracle", gc: dict[str, Any] | None = None,
                referee: dict[str, Any] | None = None, **game_kw) -> Game:
    gc_params = load_gamecontroller_params()
    gc_params = gc_params.model_validate({**gc_params.model_dump(), "half_s": 600.0, **(gc or {})})
    ref = load_referee_params()
    ref = ref.model_validate({**ref.model_dump(), **(referee or {})})
    g = Game(placed_scene(robots, ball, seed, perception), gc_params=gc_params, referee=ref, **game_kw)
    try:
        g.gc.kick_off(kicking)
        g.gc.set_state("ready")
        g.gc.set_state("set")
        if state == "playing":
            g.gc.set_state("playing")
        elif state != "set":
            raise ValueError(f"state must be playing or set, got {state!r}")
        g.step(3)  # the first packet reaches every robot (its receiver runs on tick 0)
        tell_poses(g)
    except BaseException:
        g.close()
        raise
    return g


def tell_poses(g: Game, robots: list[str] | None = None) -> None:
    """Every (or the named) perceiving robot's world model starts at its true pose."""
    for rid in robots or g.world.robot_ids:
        sw = g.software[rid]
        if sw.cognition is None or sw.cognition.world is None:
            continue
        x, y, a = (float(v) for v in g.world.torso_pose(rid))
        sw.cognition.world.filter.init_clusters([(x, y, a)], POSE_SPREAD)


def events(g: Game, kind: str, robot: str | None = None, team: str | None = None) -> list:
    return [e for e in g.events if e.kind == kind and (robot is None or e.robot == robot)
            and (team is None or e.team == team)]


def run_until(g: Game, done, limit_s: float, every_ticks: int = 10) -> bool:
    """Step until `done(g)` is true (True) or `limit_s` more simulated seconds passed (False)."""
    end = g.time_s + limit_s
    while g.time_s < end - 1e-9:
        g.step(every_ticks)
        if done(g):
            return True
    return False


def inject_fault(g: Game, rid: str, message: str = "scenario fault") -> None:
    """The robot's software raises on its next tick (the world stops it and reports a fault)."""
    def controller() -> None:
        raise RuntimeError(f"{message} in {rid}'s software")

    g.world.controllers[rid] = controller
