"""Statistics of a game: what a match report shows, counted as the game runs (cheap: a tick
listener that looks every `every_ticks` ticks, plus the ball's touches and the game's events).

    stats = game.stats                # GameStats, made by the Game
    stats.result()                    # plain data: per team and per robot (the `touchline game` table)

Counted:
- goals (the referee's goal events), penalties (penalty events, by code), shots: after a touch,
  the ball faster than `shot_speed_m_s` toward the goal the toucher's team attacks, its straight
  path crossing the goal line between the posts (± `shot_margin_m`) within the distance it can roll
  (v² / 2·`ball_decel_m_s2`): one per touch, "on target"; per team and half.
- possession: in playing, the team of the nearest robot to the ball (not penalised, upright),
  as a share of the time.
- touches per robot (sim.referee.BallTouches), falls per robot (the torso tilted past 60° after
  standing), seconds each robot stood still in playing while not penalised (the bench's "stuck":
  the longest spell with less than 5 cm travel, 10° turn and 3° of any joint).
- from each robot's blackboard where the tables exist: role changes (gcm.team.role), team play's
  wcm.team.role_changes and wcm.team.flips (helper A's table; absent: no figure), and the
  localisation error (wcm.robot.pose against the ground truth, sampled every second in playing,
  upright and not penalised robots: mean position error, mean heading error).
Events: touch, shot, fall, role, flip (Game.emit).

This is sim code: it reads robots' gcm.team, wcm.robot and wcm.team through their blackboards
(read only) and writes nothing.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from sim.gamecontroller import DEFENDS
from sim.referee import ROLE_NAMES

READS = ("gcm.team", "wcm.robot")  # and team play's wcm.team where a robot has it (TEAM_TABLE)
TEAM_TABLE = "wcm" + ".team"     # helper A's table: read only if present (not registered on every branch)
WRITES: tuple[str, ...] = ()


class GameStats:
    def __init__(self, game: "Game", *, every_ticks: int = 10, shot_speed_m_s: float = 0.6,
                 shot_margin_m: float = 0.2, ball_decel_m_s2: float = 0.4, shot_window_s: float = 1.0,
                 fallen_upright: float = 0.5, risen_upright: float = 0.8, touch_events: bool = True):
        self.game, self.world = game, game.world
        self.every = every_ticks
        self.shot_speed, self.shot_margin, self.decel = shot_speed_m_s, shot_margin_m, ball_decel_m_s2
        self.shot_window = shot_window_s
        self.fallen_up, self.risen_up = fallen_upright, risen_upright
        self.touch_events = touch_events
        f = self.world.field
        self.L2 = f.field.length_m / 2
        self.post_y = f.goal.inner_width_m / 2
        self.ids = list(self.world.robot_ids)
        self.team = {p.robot_id: p.team for p in self.world.placements}
        z = {rid: 0 for rid in self.ids}
        self.touches, self.falls, self.shots_by = dict(z), dict(z), dict(z)
        self.goals_by = dict(z)
        self.role_changes = dict(z)
        self.penalties_of = dict(z)
        self.team_role_changes: dict[str, int] = {}
        self.flips: dict[str, int] = {}
        self.goals = {"blue": [0, 0], "red": [0, 0]}      # per half
        self.shots = {"blue": [0, 0], "red": [0, 0]}      # on target, per half
        self.penalties: dict[str, dict[int, int]] = {"blue": {}, "red": {}}
        self.possession_s = {"blue": 0.0, "red": 0.0}
        self.playing_s = 0.0
        self.loc_err: dict[str, list[float]] = {rid: [] for rid in self.ids}
        self.loc_head_err: dict[str, list[float]] = {rid: [] for rid in self.ids}
        self.still_max_s = {rid: 0.0 for rid in self.ids}
        self._still: dict[str, tuple[float, float, float, np.ndarray, float]] = {}
        self._down = {rid: False for rid in self.ids}
        self._role: dict[str, int] = {}
        self._flips_seen: dict[str, float] = {}
        self._pending_shot: tuple[str, float] | None = None   # (robot, touch time)
        self._next_loc = 0.0
        game.touches.listeners.append(self._touched)
        game.event_listeners.append(self._event)
        self.world.tick_listeners.append(self)

    # ------------------------------------------------------------------ inputs
    @property
    def half(self) -> int:
        gc = self.game.gc
        return 0 if gc is None or gc.first_half else 1

    def _playing(self) -> bool:
        gc = self.game.gc
        return gc is None or gc.state == "playing"

    def _penalised(self, rid: str) -> bool:
        gc = self.game.gc
        return gc is not None and rid in gc.penalties

    def _touched(self, rid: str, t: float) -> None:
        self.touches[rid] += 1
        self._pending_shot = (rid, t)
        if self.touch_events:
            self.game.emit("touch", f"{rid} touches the ball", team=self.team[rid], robot=rid)

    def _event(self, ev) -> None:
        if ev.kind == "goal" and ev.team in self.goals:
            self.goals[ev.team][self.half] += 1
            if ev.robot in self.goals_by and not ev.data.get("own_goal"):
                self.goals_by[ev.robot] += 1
        elif ev.kind == "penalty" and ev.robot in self.penalties_of:
            self.penalties_of[ev.robot] += 1
            code = int(ev.data.get("code", 0))
            per = self.penalties[self.team[ev.robot]]
            per[code] = per.get(code, 0) + 1

    def _table(self, rid: str, table: str):
        sw = self.game.software
        if sw is None or rid not in sw:
            return None
        bb = sw[rid].blackboard
        if bb is None or bb.closed or table not in bb:
            return None
        return bb[table]

    # ------------------------------------------------------------------ the tick
    def __call__(self, world) -> None:
        if self._pending_shot is not None:
            self._shot(world)
        if world.tick % self.every:
            return
        dt = self.every * 0.01
        t = world.time_s
        d = world.data
        poses = d.xpos[world.torso_ids]
        ups = d.xmat[world.torso_ids, 8]
        for k, rid in enumerate(self.ids):
            up = float(ups[k])
            if not self._down[rid] and up < self.fallen_up:
                self._down[rid] = True
                self.falls[rid] += 1
                self.game.emit("fall", f"{rid} fell", team=self.team[rid], robot=rid)
            elif self._down[rid] and up > self.risen_up:
                self._down[rid] = False
        playing = self._playing()
        if playing:
            self.playing_s += dt
            ball = d.qpos[world.ball_qadr:world.ball_qadr + 2]
            best, best_d = None, math.inf
            for k, rid in enumerate(self.ids):
                if self._penalised(rid) or self._down[rid]:
                    continue
                dist = math.hypot(float(poses[k, 0] - ball[0]), float(poses[k, 1] - ball[1]))
                if dist < best_d:
                    best, best_d = rid, dist
            if best is not None:
                self.possession_s[self.team[best]] += dt
            self._stillness(world, poses, t)
        else:
            self._still.clear()
        if t >= self._next_loc:
            self._next_loc = t + 1.0
            self._blackboards(world, poses, playing)

    def _stillness(self, world, poses, t: float) -> None:
        q_all = world.sensors.q
        for k, rid in enumerate(self.ids):
            if self._penalised(rid):
                self._still.pop(rid, None)
                continue
            x, y = float(poses[k, 0]), float(poses[k, 1])
            rot = world.data.xmat[world.torso_ids[k]]
            a = math.atan2(float(rot[3]), float(rot[0]))
            q = q_all[k]
            s = self._still.get(rid)
            if s is None or math.hypot(x - s[0], y - s[1]) > 0.05 or \
                    abs((a - s[2] + math.pi) % (2 * math.pi) - math.pi) > math.radians(10) or \
                    float(np.max(np.abs(q - s[3]))) > math.radians(3):
                self._still[rid] = (x, y, a, q.copy(), t)
                continue
            self.still_max_s[rid] = max(self.still_max_s[rid], t - s[4])

    def _shot(self, world) -> None:
        rid, t0 = self._pending_shot
        t = world.time_s
        if t - t0 > self.shot_window:
            self._pending_shot = None
            return
        d = world.data
        bx, by = (float(v) for v in d.qpos[world.ball_qadr:world.ball_qadr + 2])
        vx, vy = (float(v) for v in d.qvel[world.ball_dadr:world.ball_dadr + 2])
        speed = math.hypot(vx, vy)
        if speed < self.shot_speed:
            return
        attack = -DEFENDS[self.team[rid]]          # +1: the goal at +x
        if vx * attack <= 0:
            return
        goal_x = attack * self.L2
        s = (goal_x - bx) / vx                     # time to the goal line at this speed
        if s < 0:
            return
        y_at = by + vy * s
        path = speed * s
        if abs(y_at) > self.post_y + self.shot_margin or path > speed * speed / (2 * self.decel):
            return
        self._pending_shot = None
        team = self.team[rid]
        self.shots[team][self.half] += 1
        self.shots_by[rid] += 1
        self.game.emit("shot", f"shot on goal by {rid} ({speed:.1f} m/s from {abs(goal_x - bx):.1f} m)",
                       team=team, robot=rid, data={"speed_m_s": round(speed, 2), "at": [round(bx, 2), round(by, 2)]})

    def _blackboards(self, world, poses, playing: bool) -> None:
        for k, rid in enumerate(self.ids):
            team_tab = self._table(rid, "gcm.team")
            if team_tab is not None:
                role = int(team_tab.view("role"))
                old = self._role.get(rid)
                if old is not None and role != old and self.game.gc is not None \
                        and self.game.gc.state in ("set", "playing"):
                    self.role_changes[rid] += 1
                    self.game.emit("role", f"{rid} is now {ROLE_NAMES.get(role, role)} "
                                   f"(was {ROLE_NAMES.get(old, old)})", team=self.team[rid], robot=rid,
                                   data={"role": role, "was": old})
                self._role[rid] = role
            wteam = self._table(rid, TEAM_TABLE)
            if wteam is not None:
                names = wteam.schema.names if hasattr(wteam.schema, "names") else \
                    [f.name for f in wteam.schema.fields]
                if "role_changes" in names:
                    self.team_role_changes[rid] = int(wteam.view("role_changes").reshape(-1)[0])
                if "flips" in names:
                    flips = float(wteam.view("flips").reshape(-1)[0])
                    if flips > self._flips_seen.get(rid, 0.0):
                        self.game.emit("flip", f"{rid}'s pose was flipped back by the goalie's ball",
                                       team=self.team[rid], robot=rid, data={"flips": int(flips)})
                    self._flips_seen[rid] = flips
                    self.flips[rid] = int(flips)
            if not playing or self._penalised(rid) or self._down[rid]:
                continue
            robot = self._table(rid, "wcm.robot")
            if robot is None:
                continue
            est = robot.view("pose")
            rot = world.data.xmat[world.torso_ids[k]]
            a = math.atan2(float(rot[3]), float(rot[0]))
            self.loc_err[rid].append(math.hypot(float(est[0]) - float(poses[k, 0]),
                                                float(est[1]) - float(poses[k, 1])))
            self.loc_head_err[rid].append(abs((float(est[2]) - a + math.pi) % (2 * math.pi) - math.pi))

    # ------------------------------------------------------------------ results
    def result(self) -> dict[str, Any]:
        """Plain data (JSON-ready): per team and per robot."""
        total = sum(self.possession_s.values())
        teams = {}
        for team in ("blue", "red"):
            robots = [r for r in self.ids if self.team[r] == team]
            errs = [e for r in robots for e in self.loc_err[r]]
            herrs = [e for r in robots for e in self.loc_head_err[r]]
            flips = [self.flips[r] for r in robots if r in self.flips]
            team_roles = [self.team_role_changes[r] for r in robots if r in self.team_role_changes]
            teams[team] = {
                "goals": sum(self.goals[team]), "goals_per_half": list(self.goals[team]),
                "shots_on_goal": sum(self.shots[team]), "shots_per_half": list(self.shots[team]),
                "possession_pct": round(100.0 * self.possession_s[team] / total, 1) if total else None,
                "touches": sum(self.touches[r] for r in robots),
                "falls": sum(self.falls[r] for r in robots),
                "penalties": sum(self.penalties[team].values()),
                "penalties_by_code": {str(k): v for k, v in sorted(self.penalties[team].items())},
                "role_changes": sum(self.role_changes[r] for r in robots),
                "team_role_changes": sum(team_roles) if team_roles else None,
                "flips": sum(flips) if flips else None,
                "loc_error_m": round(float(np.mean(errs)), 3) if errs else None,
                "loc_heading_error_deg": round(math.degrees(float(np.mean(herrs))), 1) if herrs else None,
            }
        robots = {r: {"team": self.team[r], "touches": self.touches[r], "shots": self.shots_by[r],
                      "goals": self.goals_by[r], "falls": self.falls[r], "penalties": self.penalties_of[r],
                      "role_changes": self.role_changes[r], "flips": self.flips.get(r),
                      "still_max_s": round(self.still_max_s[r], 1),
                      "loc_error_m": round(float(np.mean(self.loc_err[r])), 3) if self.loc_err[r] else None}
                  for r in self.ids}
        return {"playing_s": round(self.playing_s, 2), "teams": teams, "robots": robots,
                "robots_touching": sum(1 for r in self.ids if self.touches[r] > 0)}

    def snapshot(self) -> dict[str, Any]:
        import copy
        return copy.deepcopy({k: v for k, v in vars(self).items() if k not in ("game", "world")})

    def restore(self, snap: dict[str, Any]) -> None:
        import copy
        for k, v in copy.deepcopy(snap).items():
            setattr(self, k, v)
