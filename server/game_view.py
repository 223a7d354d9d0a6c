"""The game viewer's data: scoreboard, every robot's role and state, each robot's view of its
team-mates, and the game's event feed, built from the session for `GET /api/game` and the `game`
websocket channel (server/streams.py; sent only when something in it changed).

Where each part comes from:
- scoreboard: the built-in GameController (`session.gc.status()`: state, half, clock, secondary
  time, score, kick-off, timeout). With an external GameController or none, the robots' own view
  (gcm.game of one robot per team) stands in, marked `source: "robots"`.
- per robot: team and number (the scene), penalty (the GameController), crashed (`world.faults`),
  fallen (ground truth: torso z axis below 60° from vertical, as the field view draws it), role
  (gcm.team.role, see `role_of`), and its team-mate view from wcm.team (`team`: null when the robot
  has no such table, i.e. no team play: the panel says so).
- events: `session.game.events` (sim/game.GameEvent) when the session runs a Game, else the
  session's log (`session.events`), whose lines are sorted into the same kinds by their text.
  GameController lines ("GameController: goal for blue ...") become goal / penalty / unpenalised /
  state events; one a native event already reports (the referee's goal) is dropped.

Message (JSON; floats rounded to mm, 0.1 s for ages):
    {"time_s", "tick", "generation", "scoreboard": {...} | null, "team_play": bool,
     "robots": [{"id", "team", "number", "role", "role_letter", "role_name", "role_source",
                 "penalty", "penalty_name", "penalty_left_s", "crashed", "fallen", "eta",
                 "team": {"mates": [{"number", "age", "role", "pose", "ball", "ball_age", "eta",
                                     "fallen", "penalised"}], "confused", "confused_since", "flips",
                          "role_changes", "sent", "received", "dropped", "formula"} | null}],
     "events": [{"seq", "time_s", "kind", "message", "team", "robot", "level"}], "events_total",
     "event_source": "game" | "session",
     "setup": {"scene", "seed", "opponent", "halves", "half_s", "ready_s", "perception", "message_budget",
               "referee_flow", "origin": {"batch", "task", "kind", "name"} | null} | null}

This is server code: it reads the blackboard tables gcm.team, gcm.game and wcm.team of every robot
(read-only, through the server's ShmView) and writes none.
"""
from __future__ import annotations

import math
import re
import time
from typing import TYPE_CHECKING, Any

from runtime.shm import ShmError
from server.shm_view import NotFound, ShmView

if TYPE_CHECKING:
    from server.session import Session

READS = ("gcm.team", "gcm.game", "wcm.team")
WRITES: tuple[str, ...] = ()

# gcm.team.role codes (runtime/behaviour/body_player.py): letter and name
ROLES = {0: ("G", "goalie"), 1: ("A", "attacker"), 2: ("D", "defender"), 3: ("S", "supporter"),
         4: ("D2", "defender two")}
ROLE_BY_PLAYER = {1: 0, 2: 1, 3: 2, 4: 3, 5: 4}  # the fixed roles without team play (body_player)
EVENTS_SHOWN = 60          # the newest events in a message
EVENTS_MAX = 500           # what GET /api/game?events= may ask for
FALLEN_UPRIGHT = 0.5       # torso z axis' vertical component below this: fallen (the field view's rule)
INFINITE_ETA_S = 1e5       # wcm.team's "infinite" ETA is 1e6: shown as null
PRESENCE_REFRESH_S = 1.0   # how often the list of each robot's tables is looked at again
STATE_NAMES = ("initial", "ready", "set", "playing", "finished")

# GameController log lines (sim/gamecontroller.py, "GameController: ..." prefix) -> event kinds
_GC_PATTERNS = (
    (re.compile(r"goal for (blue|red) taken back"), "goal_undone"),
    (re.compile(r"goal for (blue|red)"), "goal"),
    (re.compile(r"(\w+) unpenalised"), "unpenalised"),
    (re.compile(r"(\w+) penalised"), "penalty"),
    (re.compile(r"ball out by (blue|red)"), "ball_out"),
    (re.compile(r"timeout"), "timeout"),
    (re.compile(r"^(initial|ready|set|playing|finished)\b|second half|end of|ready time|reset"), "state"),
)


def classify(kind: str, message: str, level: str = "info") -> tuple[str, str | None]:
    """(display kind, team named in it) of an event: GameController lines get the kind of what they
    report, a robot that stopped is a crash; everything else keeps its kind (session log lines: 'log',
    or their level for warnings and errors)."""
    text = message
    if text.startswith("GameController: "):
        text = text[len("GameController: "):]
        for pattern, k in _GC_PATTERNS:
            m = pattern.search(text)
            if m:
                team = m.group(1) if m.groups() and m.group(1) in ("blue", "red") else None
                return k, team
        return "gamecontroller", None
    if kind in ("log", "session"):
        if level == "error" and " stopped: " in text:
            return "crash", None
        return ("log" if level == "info" else level), None
    return kind, None


def role_of(role_value: float | None, number: int, team_play: bool) -> tuple[int, str]:
    """(role code, where it comes from). With team play (wcm.team present) gcm.team.role is the role,
    0 included (goalie); without it gcm.team.role is 0 until someone sets a field role, so, as the
    behaviour does (body_player.role_of), a field role 1-4 counts and otherwise the player number
    decides (player 1 the goalie)."""
    if role_value is not None and math.isfinite(role_value):
        r = int(role_value)
        if team_play and r in ROLES:
            return r, "team"
        if number != 1 and 1 <= r <= 4:
            return r, "gcm"
    return ROLE_BY_PLAYER.get(number, 1), "number"


def _r(v: Any, digits: int = 3) -> float | None:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return round(v, digits) if math.isfinite(v) else None


def _age(v: Any) -> float | None:
    """An age in s; negative (never) -> None."""
    a = _r(v, 1)
    return None if a is None or a < 0 else a


def _eta(v: Any) -> float | None:
    e = _r(v, 1)
    return None if e is None or e >= INFINITE_ETA_S or e < 0 else e


def _at(values: dict[str, Any], name: str, i: int) -> Any:
    a = values.get(name)
    if a is None:
        return None
    try:
        return a[i] if i < len(a) else None
    except TypeError:  # a scalar where an array was expected (another layout): none
        return None


def _scalar(values: dict[str, Any], name: str) -> Any:
    v = values.get(name)
    if v is None:
        return None
    try:
        return v.item() if hasattr(v, "item") and getattr(v, "size", 1) == 1 else v
    except (TypeError, ValueError):
        return None


def team_view(values: dict[str, Any], roles_of_mates: dict[int, int] | None = None) -> dict[str, Any]:
    """A robot's wcm.team as the viewer shows it: one entry per player number (1-5), its own too."""
    n = len(values.get("mate_age", ())) or 5
    mates = []
    for i in range(n):
        role = _at(values, "mate_role", i)
        role_i = int(role) if role is not None and math.isfinite(float(role)) else None
        pose = [_at(values, k, i) for k in ("mate_x", "mate_y", "mate_a")]
        ball = [_at(values, k, i) for k in ("mate_ball_x", "mate_ball_y")]
        fallen, pen = _at(values, "mate_fallen", i), _at(values, "mate_penalised", i)
        mates.append({
            "number": i + 1, "age": _age(_at(values, "mate_age", i)),
            "role": role_i if role_i in ROLES else None,
            "pose": [_r(v) for v in pose] if all(v is not None for v in pose) else None,
            "ball": [_r(v) for v in ball] if all(v is not None for v in ball) else None,
            "ball_age": _age(_at(values, "mate_ball_age", i)),
            "eta": _eta(_at(values, "mate_eta", i)),
            "fallen": bool(fallen) if fallen is not None else None,
            "penalised": bool(pen) if pen is not None else None})
    dropped = {k[len("dropped_"):]: int(_scalar(values, k) or 0) for k in values if k.startswith("dropped_")}
    out = {"mates": mates, "dropped": dropped}
    for k in ("confused", "flips", "role_changes", "sent", "received", "formula"):
        v = _scalar(values, k)
        out[k] = None if v is None else (bool(v) if k == "confused" else int(v))
    out["confused_since"] = _r(_scalar(values, "confused_since"), 1)
    return out


def scoreboard_from_gc(game: dict[str, Any]) -> dict[str, Any]:
    """The scoreboard part of the built-in GameController's status."""
    return {
        "source": "gamecontroller", "state": game["state"], "half": game["half"],
        "secs_remaining": game["secs_remaining"], "clock_s": game["clock_s"], "half_s": game["half_s"],
        "secondary_label": game["secondary_label"], "secondary_s": game["secondary_s"],
        "kick_off": game["kick_off"], "timeout": game["timeout"], "drop_in_team": game["drop_in_team"],
        "teams": [{"team": t["team"], "number": t["number"], "score": t["score"],
                   "penalised": sum(1 for r in t["robots"] if r["penalty"])} for t in game["teams"]]}


def scoreboard_from_robots(games: dict[str, dict[str, Any]], numbers: dict[str, int]) -> dict[str, Any] | None:
    """Without the built-in GameController: the game as one robot of each team has it (gcm.game)."""
    if not games:
        return None
    any_game = next(iter(games.values()))
    state = int(_scalar(any_game, "state") or 0)
    secs = _scalar(any_game, "time_remaining")
    teams = []
    for team in ("blue", "red"):
        g = games.get(team)
        other = games.get("red" if team == "blue" else "blue")
        score = _scalar(g, "our_score") if g is not None else (_scalar(other, "opponent_score") if other else None)
        teams.append({"team": team, "number": numbers.get(team), "score": int(score) if score is not None else None,
                      "penalised": int(sum(1 for p in g["penalty"] if p)) if g is not None and "penalty" in g else None})
    return {"source": "robots", "state": STATE_NAMES[state] if 0 <= state < len(STATE_NAMES) else str(state),
            "half": int(_scalar(any_game, "half") or 1), "secs_remaining": int(math.ceil(secs)) if secs is not None else None,
            "clock_s": _r(secs), "half_s": None, "secondary_label": None, "secondary_s": None, "kick_off": None,
            "timeout": None, "drop_in_team": None, "teams": teams}


class GameView:
    """Builds the viewer's state from a session (one per server; shared by REST and every client)."""

    def __init__(self, session: "Session", shm: ShmView | None = None):
        self.session = session
        self.shm = shm if shm is not None else ShmView(session.shm_namespace)
        self._own_shm = shm is None
        self._present: dict[str, set[str]] = {}
        self._present_at = -1e9
        self._layout: tuple[int, list[tuple[str, str, int, int]]] | None = None
        self._cache: tuple[tuple, dict[str, Any]] | None = None  # ((frame, events stamp, limit), state)

    # ---- reading --------------------------------------------------------------------------------
    def _tables(self) -> dict[str, set[str]]:
        now = time.monotonic()
        if now - self._present_at > PRESENCE_REFRESH_S:
            self._present = {r: set(t) for r, t in self.shm.segments().items()}
            self._present_at = now
        return self._present

    def _read(self, rid: str, table: str) -> dict[str, Any] | None:
        if table not in self._tables().get(rid, ()):
            return None
        try:
            r = self.shm.reader(rid, table)
            if r.write_count == 0:
                return None
            return r.read()
        except (NotFound, ShmError, ValueError):  # gone meanwhile
            self._present.get(rid, set()).discard(table)
            return None

    def _robots(self) -> list[tuple[str, str, int, int]]:
        """(id, team, number, index of its torso in the frame's bodies) per robot, per scene generation."""
        s = self.session
        if self._layout is None or self._layout[0] != s.generation:
            w = s.world
            where = {int(b): i for i, b in enumerate(s.bodies)}
            placed = {p.robot_id: p for p in w.placements}
            robots = [(rid, placed[rid].team, placed[rid].number, where.get(int(w.torso_ids[k]), -1))
                      for k, rid in enumerate(w.robot_ids)]
            self._layout = (s.generation, robots)
            self._present_at = -1e9
        return self._layout[1]

    def _event_stamp(self) -> tuple[int, int]:
        """Changes when an event is added (also to a full bounded log, whose length stays the same)."""
        game = getattr(self.session, "game", None)
        evs = getattr(game, "events", None) if game is not None else None
        if evs is None:
            evs = self.session.events
        return len(evs), id(evs[-1]) if len(evs) else 0

    def _events(self, limit: int) -> tuple[list[dict[str, Any]], int, str]:
        """The newest `limit` events as the feed shows them (oldest first), the total, the source."""
        game = getattr(self.session, "game", None)
        if game is not None and getattr(game, "events", None) is not None:
            evs = list(game.events)
            total, source = len(evs), "game"
            tail = evs[-limit:]
            start = total - len(tail)
            raw = [(start + k, e.time_s, e.kind, e.message, e.team, e.robot,
                    (e.data or {}).get("level", "info")) for k, e in enumerate(tail)]
            # a robot whose software raised is a crash in the feed even where no one in the game reported it
            reported = {e.robot for e in evs if e.kind == "crash"}
            world = self.session.world
            for k, (t, rid, err, _) in enumerate(list(world.faults) if world is not None else []):
                if rid not in reported:
                    raw.append((-1 - k, t, "crash", f"{rid} stopped: {err}", None, rid, "error"))
        else:
            evs = list(self.session.events)  # a bounded deque: its positions shift, so seq is the wall time in µs
            total, source = len(evs), "session"
            raw = [(round(e.wall_s * 1e6), e.time_s, "log", e.message, None, e.robot, e.level) for e in evs[-limit:]]
        team_of = {p.robot_id: p.team for p in self.session.world.placements} if self.session.world else {}
        rows = []
        for seq, t, kind, message, team, robot, level in raw:
            shown, named = classify(kind, message, level)
            rows.append((seq, t, shown, message, team or named or team_of.get(robot), robot, level))  # a robot's event is its team's

        def same(kind: str, team: str | None, robot: str | None, t: float) -> tuple:
            # a goal is the team's (the referee may name the scorer, the GameController does not); a penalty the robot's
            return kind, robot if kind in ("penalty", "unpenalised") else team, round(t, 2)
        native = {same(r[2], r[4], r[5], r[1]) for r in rows if not r[3].startswith("GameController: ")}
        out: list[dict[str, Any]] = []
        for seq, t, shown, message, team, robot, level in rows:
            if message.startswith("GameController: ") and same(shown, team, robot, t) in native:
                continue  # the referee (or whoever) already reported it
            out.append({"seq": seq, "time_s": _r(t), "kind": shown, "message": message, "team": team,
                        "robot": robot, "level": level})
        out.sort(key=lambda e: e["time_s"] if e["time_s"] is not None else 0.0)  # stable: oldest first
        return out, total, source

    # ---- the state ------------------------------------------------------------------------------
    def state(self, events: int = EVENTS_SHOWN) -> dict[str, Any] | None:
        """The viewer's state now; None while a scene is being replaced. Built once per frame, event
        count and GameController packet for every caller asking the same number of events."""
        s = self.session
        frame, world = s.frame, s.world
        if frame is None or world is None or frame.generation != s.generation:
            return None
        gc = s.gc
        stamp = (frame, self._event_stamp(), events)
        if self._cache is not None and self._cache[0][0] is frame and self._cache[0][1:] == stamp[1:]:
            return self._cache[1]
        gc_status = gc.status() if gc is not None else None
        penalties = {}
        if gc_status is not None:
            for t in gc_status["teams"]:
                for r in t["robots"]:
                    penalties[r["robot"]] = r
        crashed = {rid for _, rid, _, _ in world.faults}
        robots_out = []
        team_play = False
        robot_games: dict[str, dict[str, Any]] = {}
        for rid, team, number, i in self._robots():
            gteam = self._read(rid, "gcm.team")
            wteam = self._read(rid, "wcm.team")
            has_team = wteam is not None
            team_play |= has_team
            role, source = role_of(_scalar(gteam, "role") if gteam is not None else None, number, has_team)
            letter, name = ROLES.get(role, ("?", "unknown"))
            pen = penalties.get(rid)
            if gc_status is None and team not in robot_games:
                g = self._read(rid, "gcm.game")
                if g is not None:
                    robot_games[team] = g
            upright = float(frame.xmat[i, 8]) if i >= 0 else 1.0
            tv = team_view(wteam) if has_team else None
            eta = tv["mates"][number - 1]["eta"] if tv is not None and 0 < number <= len(tv["mates"]) else None
            robots_out.append({
                "id": rid, "team": team, "number": number, "role": role, "role_letter": letter, "role_name": name,
                "role_source": source,
                "penalty": pen["penalty"] if pen else 0, "penalty_name": pen["penalty_name"] if pen else "none",
                "penalty_left_s": _r(pen["penalty_left_s"], 1) if pen and pen["penalty_left_s"] is not None else None,
                "crashed": rid in crashed, "fallen": upright < FALLEN_UPRIGHT, "eta": eta, "team_view": tv})
        if gc_status is not None:
            board = scoreboard_from_gc(gc_status)
        else:
            numbers = {"blue": world.scene.teams.blue, "red": world.scene.teams.red}
            board = scoreboard_from_robots(robot_games, numbers)
        evs, total, ev_source = self._events(events)
        out = {"time_s": _r(frame.time_s), "tick": frame.tick, "generation": frame.generation,
               "gc_mode": s.gc_options.mode, "scoreboard": board, "team_play": team_play, "robots": robots_out,
               "events": evs, "events_total": total, "event_source": ev_source, "setup": _setup(s.game_setup)}
        self._cache = (stamp, out)
        return out

    def close(self) -> None:
        if self._own_shm:
            self.shm.close()


def _setup(setup: dict[str, Any] | None) -> dict[str, Any] | None:
    """How the session made its game (server/session.py `game_setup`), without the raw Game keywords."""
    if setup is None:
        return None
    return {k: v for k, v in setup.items() if k not in ("options", "source")}
