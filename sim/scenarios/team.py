"""Team-play scenarios (issue 16 item 7): a supporter taking over from a fallen attacker, and a
kidnapped striker flipped back by the goalie's ball. Their games are the game scene's field with
a few robots, the GameController straight to playing, robots placed with their pose filters told
where they stand (or the mirror image: the kidnap a symmetric field cannot reveal)."""
from __future__ import annotations

import math

from runtime.team.roles import ATTACKER, DEFENDER, SUPPORTER
from sim.game import Game
from sim.scenarios import ScenarioResult, scenario
from sim.scene import SceneConfig, load_scene


def team_scene(robots, ball=(0.0, 0.0), network=None, seed: int = 2013) -> SceneConfig:
    """The game scene with these robots ((team, number, (x, y, yaw_deg))) and the ball."""
    base = load_scene("game").model_dump()
    base["robots"] = [dict(team=t, number=n, pose=list(p)) for t, n, p in robots]
    base["ball"] = {"position_m": list(ball)}
    base["network"] = network or {}
    base["scene"]["seed"] = seed
    return SceneConfig.model_validate(base)


def to_playing(g: Game) -> None:
    for state in ("ready", "set", "playing"):
        g.gc.set_state(state)
        g.step(1)


def place_told(g: Game, rid: str, x: float, y: float, yaw_deg: float, mirrored: bool = False,
               posture: str = "stand") -> None:
    """Put the robot there and tell its pose filter where it is (or the mirror image)."""
    g.world.place_robot(rid, x, y, yaw_deg, posture=posture)
    a = math.radians(yaw_deg)
    pose = (-x, -y, a + math.pi) if mirrored else (x, y, a)
    g.software[rid].cognition.world.filter.init_clusters([pose], (0.03, 0.03, 0.03))


def role(g: Game, rid: str) -> int:
    return int(g.software[rid].blackboard["gcm.team"].read()["role"])


def table(g: Game, rid: str, name: str = "wcm.team"):
    return g.software[rid].blackboard[name].read()


@scenario("supporter_takes_over", "blue's attacker falls next to the ball: the supporter becomes attacker "
          "within 3 s (and the fallen one does not keep the role)", timeout_s=10.0)
def supporter_takes_over(seed: int) -> ScenarioResult:
    # blue2 next to the ball, blue4 (supporter) a metre behind it, blue3 back as defender
    robots = [("blue", 1, (-4.2, 0.0, 0.0)), ("blue", 2, (-0.5, 0.0, 0.0)), ("blue", 3, (-3.0, -0.8, 0.0)),
              ("blue", 4, (-1.3, 0.6, 0.0))]
    with Game(team_scene(robots, ball=(0.0, 0.0), seed=seed)) as g:
        to_playing(g)
        for _, n, (x, y, yaw) in robots:
            place_told(g, f"blue{n}", x, y, yaw)
        g.run_for(1.5)
        before = {n: role(g, f"blue{n}") for n in (2, 3, 4)}
        if before != {2: ATTACKER, 3: DEFENDER, 4: SUPPORTER}:
            return ScenarioResult(False, f"roles before the fall: {before}", sim_s=g.time_s)
        bx, by, _ = g.world.ball_position()
        place_told(g, "blue2", bx - 0.3, by, 0.0, posture="front")
        t0, took = g.time_s, None
        for _ in range(30):
            g.run_for(0.1)
            if role(g, "blue4") == ATTACKER and role(g, "blue2") != ATTACKER:
                took = g.time_s - t0
                break
        figures = {"takeover_s": took, "role_changes_blue4": float(table(g, "blue4")["role_changes"])}
        if took is None:
            return ScenarioResult(False, f"blue4 did not take over within 3 s: roles "
                                         f"{[role(g, f'blue{n}') for n in (2, 3, 4)]}", figures, sim_s=g.time_s)
        return ScenarioResult(True, f"the supporter took over {took:.2f} s after the attacker fell", figures,
                              sim_s=g.time_s)


@scenario("striker_flipped_back", "blue's striker localised in the mirrored pose (a kidnap the symmetric field "
          "hides) is flipped back by the goalie's ball within 4 s, ending within 0.6 m of the truth",
          timeout_s=10.0)
def striker_flipped_back(seed: int) -> ScenarioResult:
    robots = [("blue", 1, (-4.2, 0.0, 0.0)), ("blue", 2, (-2.0, 0.3, 180.0))]
    with Game(team_scene(robots, ball=(-3.0, 0.2), seed=seed)) as g:
        to_playing(g)
        place_told(g, "blue1", -4.2, 0.0, 0.0)
        place_told(g, "blue2", -2.0, 0.3, 180.0, mirrored=True)
        t0, flipped = g.time_s, None
        for _ in range(40):
            g.run_for(0.1)
            if table(g, "blue2")["flips"] >= 1:
                flipped = g.time_s - t0
                break
        g.run_for(0.5)
        x, y, _ = g.world.torso_pose("blue2")
        est = table(g, "blue2", "wcm.robot")["pose"]
        err = math.hypot(est[0] - x, est[1] - y)
        figures = {"flip_after_s": flipped, "error_m": round(err, 3)}
        if flipped is None:
            return ScenarioResult(False, "no flip within 4 s", figures, sim_s=g.time_s)
        if err > 0.6:
            return ScenarioResult(False, f"flipped, but the estimate is {err:.2f} m off", figures, sim_s=g.time_s)
        return ScenarioResult(True, f"flipped back {flipped:.2f} s after the kidnap, {err:.2f} m off", figures,
                              sim_s=g.time_s)
