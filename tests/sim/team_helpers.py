"""Helpers of the team-play game tests (tests/sim/test_team.py, test_team_scenarios.py): a scene
from configs/scenes/game.toml with other robots, the GameController to playing, a robot placed with
its pose filter told where it is (or the mirror image), roles and tables read from the blackboard."""
import math

from sim.scene import SceneConfig, load_scene


def _scene(robots, ball=(0.0, 0.0), network=None, seed=2013) -> SceneConfig:
    base = load_scene("game").model_dump()
    base["robots"] = [dict(team=t, number=n, pose=list(p)) for t, n, p in robots]
    base["ball"] = {"position_m": list(ball)}
    base["network"] = network or {}
    base["scene"]["seed"] = seed
    return SceneConfig.model_validate(base)


def _play(g):
    for state in ("ready", "set", "playing"):
        g.gc.set_state(state)
        g.step(1)


def _place(g, rid, x, y, yaw_deg, mirrored=False, posture="stand"):
    """Put the robot there and tell its pose filter where it is (or the mirror image: a kidnap the
    symmetric field cannot reveal)."""
    g.world.place_robot(rid, x, y, yaw_deg, posture=posture)
    a = math.radians(yaw_deg)
    pose = (-x, -y, a + math.pi) if mirrored else (x, y, a)
    g.software[rid].cognition.world.filter.init_clusters([pose], (0.03, 0.03, 0.03))


def _role(g, rid):
    return int(g.software[rid].blackboard["gcm.team"].read()["role"])


def _table(g, rid, table="wcm.team"):
    return g.software[rid].blackboard[table].read()


