"""What behaviour knows of the world: the blackboard's wcm, gcm and mcm read into plain floats once
per main-loop tick (UPenn's state files call wcm.get_ball_x() and friends; here one `refresh()`
reads them all, so the 100 Hz loop does no numpy on tiny vectors and every state sees one moment).

    view = WorldView(blackboard, body.time_s)
    view.refresh()
    if view.ball_age < 1.0 and view.ball_r < 0.28: ...

Reads: wcm.robot, wcm.ball, wcm.goal (the world model), wcm.team (team play: confused), gcm.game, gcm.team (the GameController
receiver), mcm.motion, mcm.walk (motion). Writes nothing. A table that is not on the blackboard
leaves its values at their defaults (no ball, pose at the origin, game playing).
"""
from __future__ import annotations

import math
from collections.abc import Callable

READS = ("wcm.robot", "wcm.ball", "wcm.goal", "wcm.team", "gcm.game", "gcm.team", "mcm.motion", "mcm.walk")
WRITES: tuple[str, ...] = ()

INF = math.inf
PLAYING = 3


def _text(view) -> str:
    return bytes(view).split(b"\0", 1)[0].decode("utf-8", "replace")


class WorldView:
    def __init__(self, blackboard, clock: Callable[[], float]):
        self.blackboard = blackboard
        self.clock = clock
        self._views: dict[str, dict] = {}
        self.time = 0.0
        # ball (robot frame), its field position and velocity
        self.ball_x = self.ball_y = 0.0
        self.ball_r, self.ball_a = INF, 0.0
        self.ball_age = INF
        self.ball_t = 0.0
        self.ball_vx = self.ball_vy = 0.0
        self.ball_field = (0.0, 0.0)
        self.ball_field_vel = (0.0, 0.0)
        # the robot's pose and the goals
        self.pose = (0.0, 0.0, 0.0)
        self.attack_goal, self.defend_goal = (4.5, 0.0), (-4.5, 0.0)
        self.attack_bearing = self.defend_bearing = 0.0
        self.ball_attack_bearing = 0.0
        self.attack_side = 1.0
        self.since_post = INF
        # game and team
        self.game_state = PLAYING
        self.kickoff = False
        self.half = 1
        self.penalised = False
        self.player = 0
        self.role = -1.0
        self.color = 0
        self.confused = False  # team play: fell near the centre, the pose may be mirrored
        # motion
        self.motion_state = ""
        self.is_fallen = False
        self.walking = False

    def _read(self, table: str) -> dict | None:
        views = self._views.get(table)
        if views is None:
            if table not in self.blackboard:
                return None
            writer = self.blackboard[table]
            views = {f.name: writer.view(f.name) for f in writer.schema.fields}
            self._views[table] = views
        return views

    def refresh(self) -> None:
        now = self.time = float(self.clock())
        robot = self._read("wcm.robot")
        if robot is not None:
            p = robot["pose"]
            self.pose = (float(p[0]), float(p[1]), float(p[2]))
        ball = self._read("wcm.ball")
        if ball is not None:
            t = float(ball["t"])
            self.ball_t = t
            if t > 0.0:
                x, y = float(ball["x"]), float(ball["y"])
                self.ball_x, self.ball_y = x, y
                self.ball_r, self.ball_a = math.hypot(x, y), math.atan2(y, x)
                self.ball_age = max(0.0, now - t)
                self.ball_vx, self.ball_vy = float(ball["velx"]), float(ball["vely"])
                f, fv = ball["field"], ball["fieldVel"]
                self.ball_field = (float(f[0]), float(f[1]))
                self.ball_field_vel = (float(fv[0]), float(fv[1]))
            else:
                self.ball_r, self.ball_age = INF, INF
        goal = self._read("wcm.goal")
        if goal is not None:
            a, d = goal["attack"], goal["defend"]
            self.attack_goal, self.defend_goal = (float(a[0]), float(a[1])), (float(d[0]), float(d[1]))
            self.attack_side = 1.0 if self.attack_goal[0] >= 0.0 else -1.0
            self.attack_bearing = float(goal["attack_bearing"])
            self.defend_bearing = float(goal["defend_bearing"])
            self.ball_attack_bearing = float(goal["ball_attack_bearing"])
            t = float(goal["t"])
            self.since_post = now - t if t > 0.0 else INF
        team = self._read("gcm.team")
        if team is not None:
            self.player = int(team["player_id"])
            self.role = float(team["role"])
            self.color = int(team["color"])
        tm = self._read("wcm.team")
        if tm is not None:
            self.confused = bool(tm["confused"] > 0.5)
        game = self._read("gcm.game")
        if game is not None:
            self.game_state = int(game["state"])
            self.kickoff = bool(game["kickoff"] > 0.5)
            self.half = int(game["half"])
            k = self.player - 1
            pen = game["penalty"]
            self.penalised = bool(0 <= k < len(pen) and pen[k] != 0)
        motion = self._read("mcm.motion")
        if motion is not None:
            self.motion_state = _text(motion["state"])
            self.is_fallen = bool(motion["is_fallen"] > 0.5)
        walk = self._read("mcm.walk")
        if walk is not None:
            self.walking = bool(walk["active"] > 0.5)

    # ---- frames --------------------------------------------------------------------------------
    def to_robot(self, x: float, y: float) -> tuple[float, float]:
        """A field point in the robot's frame (x forward, y left)."""
        px, py, pa = self.pose
        dx, dy = x - px, y - py
        c, s = math.cos(pa), math.sin(pa)
        return c * dx + s * dy, -s * dx + c * dy

    def to_field(self, rx: float, ry: float) -> tuple[float, float]:
        """A point of the robot's frame in the field frame."""
        px, py, pa = self.pose
        c, s = math.cos(pa), math.sin(pa)
        return px + c * rx - s * ry, py + s * rx + c * ry

    def ball_seen(self, within_s: float) -> bool:
        return self.ball_age < within_s
