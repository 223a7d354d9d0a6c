"""The 2D field view's data: the field's geometry (once, `GET /api/field`) and one compact message per
frame for the `field` websocket channels.

Per robot the message holds the true pose (ground truth: the torso in the simulation's frame, also
right after a placement while paused) and, when the robot has them in shared memory, its world
model's estimate (`wcm.robot`), its ball estimate (`wcm.ball`) and what it sees now (`vcm.ball`,
`vcm.goal`, `vcm.corner`, `vcm.line`, `vcm.spot`). Percepts are sent as the robot has them, in its
ground frame (x ahead, y left, m); the browser puts them on the field through the true pose (rays
from where the robot is to where the thing it saw really lies relative to it) or through the
estimate (where the robot believes the thing is). Robots without a table (perception "off", or the
world model not running) simply lack that part. `field/<robot>` adds that one robot's particles
(`wcm.particle`, the first n) and its filter status (`wcm.status`), so messages stay small.
Each robot with gcm.team also has its role letter (G, A, D, S, D2: as server/game_view.py reads
gcm.team.role; without team play the player number's fixed role).

Message (JSON text; floats rounded to mm and mrad):
    {"channel": "field[/<robot>]", "type": "field", "tick", "sim_time_s", "wall_s", "generation",
     "ball": [x, y] | null,
     "robots": [{"id", "team", "number", "pose": [x, y, heading], "upright", "role"?: "G"|"A"|"D"|"S"|"D2",
                 "est"?: {"pose": [x, y, heading], "std": [sx, sy, sa], "cov": [xx, yy, xy], "time"},
                 "ball"?: {"field": [x, y], "rel": [x, y], "p", "age"},
                 "sees"?: {"ball"?: [x, y], "posts"?: [[x, y], ...], "postType"?: 0..3,
                           "corner"?: {"v": [x, y], "type": 1 L | 2 T},
                           "lines"?: [[x1, y1, x2, y2], ...], "spot"?: [x, y]}}],
     "selected"?: robot, "particles"?: {"n", "x": [...], "y": [...], "a": [...], "w": [...],
                                         "pxx"?, "pyy"?, "pxy"?: [...] (the paper's filter's covariances)},
     "status"?: {"mode", "filter", "ess", "agreement", "resets", "lastReset", "dropped", "injections"}}
"""
from __future__ import annotations

import json
import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from runtime.shm import ShmError, TableReader
from runtime.field import FieldConfig, field_landmarks, post_centre_x, post_centre_y
from server.game_view import ROLES, role_of
from server.shm_view import NotFound, ShmView

if TYPE_CHECKING:
    from server.session import Frame, Session

ROBOT_TABLES = ("wcm.robot", "wcm.ball", "vcm.ball", "vcm.goal", "vcm.corner", "vcm.line", "vcm.spot", "gcm.team")
SELECTED_TABLES = ("wcm.particle", "wcm.status")
PRESENCE_REFRESH_S = 1.0  # how often the list of each robot's tables is looked at again


# ---------------------------------------------------------------------------------------- geometry

def field_geometry(cfg: FieldConfig) -> dict[str, Any]:
    """Everything the 2D view draws of a field, in field coordinates (m, line centres)."""
    f, g = cfg.field, cfg.goal
    hl, hw = f.length_m / 2, f.width_m / 2
    lines: list[dict[str, Any]] = []

    def line(name: str, x1: float, y1: float, x2: float, y2: float) -> None:
        lines.append({"name": name, "p1": [x1, y1], "p2": [x2, y2]})

    for s, n in ((1, "pos"), (-1, "neg")):
        line(f"sideline_{n}_y", -hl, s * hw, hl, s * hw)
        line(f"goal_line_{n}_x", s * hl, -hw, s * hl, hw)
    line("centre", 0.0, -hw, 0.0, hw)
    if f.centre_mark_size_m > 0:
        line("centre_mark", -f.centre_mark_size_m / 2, 0.0, f.centre_mark_size_m / 2, 0.0)
    boxes = [("penalty_area", f.penalty_area_depth_m, f.penalty_area_width_m)]
    if f.goal_area_depth_m is not None and f.goal_area_width_m is not None:
        boxes.append(("goal_area", f.goal_area_depth_m, f.goal_area_width_m))
    for box, depth, width in boxes:
        for s, n in ((1, "pos"), (-1, "neg")):
            fx = s * (hl - depth)
            line(f"{box}_{n}_x_front", fx, -width / 2, fx, width / 2)
            for sy, ny in ((1, "pos"), (-1, "neg")):
                line(f"{box}_{n}_x_side_{ny}_y", s * hl, sy * width / 2, fx, sy * width / 2)
    px, py = post_centre_x(cfg), post_centre_y(cfg)
    posts = [{"name": f"goal_{nx}_x_post_{ny}_y", "x": sx * px, "y": sy * py}
             for sx, nx in ((1, "pos"), (-1, "neg")) for sy, ny in ((1, "pos"), (-1, "neg"))]
    goals = [{"name": f"goal_{nx}_x", "x": sx * px, "back_x": sx * (px + g.depth_m), "half_width": py}
             for sx, nx in ((1, "pos"), (-1, "neg"))]
    marks = [{"x": s * (hl - f.penalty_mark_distance_m), "y": 0.0, "size": f.penalty_mark_size_m}
             for s in (1, -1)]
    landmarks = [{"name": k, "kind": lm.kind, "x": lm.x, "y": lm.y} for k, lm in field_landmarks(cfg).items()]
    rgb = lambda c: "#" + "".join(f"{round(v * 255):02x}" for v in c[:3])  # noqa: E731
    return {
        "name": f.name, "length_m": f.length_m, "width_m": f.width_m, "border_m": f.border_m,
        "line_width_m": f.line_width_m, "lines": lines,
        "centre_circle": {"x": 0.0, "y": 0.0, "radius_m": f.centre_circle_diameter_m / 2},
        "penalty_marks": marks, "goal_posts": posts, "post_diameter_m": g.post_diameter_m, "goals": goals,
        "landmarks": landmarks, "ball_radius_m": cfg.ball.radius_m,
        "colors": {"carpet": rgb(f.carpet_rgba), "line": rgb(f.line_rgba), "goal": rgb(g.rgba), "ball": rgb(cfg.ball.rgba)},
    }


# ---------------------------------------------------------------------------------------- per frame

def _r(v: float, digits: int = 3) -> float | None:
    v = float(v)
    return round(v, digits) if math.isfinite(v) else None


def _rl(a, digits: int = 3) -> list[float | None]:
    if len(a) <= 8:  # numpy's per-call cost is more than this loop for a pose or a point
        return [_r(v, digits) for v in a]
    r = np.round(np.asarray(a, dtype=float), digits)
    if np.isfinite(r).all():
        return r.tolist()
    return [v if math.isfinite(v) else None for v in r.tolist()]


def percepts(tables: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """What the robot sees in its current frame, in its ground frame (x ahead, y left), from its vcm tables."""
    sees: dict[str, Any] = {}
    b = tables.get("vcm.ball")
    if b is not None and b["detect"] > 0:
        sees["ball"] = _rl(b["v"][:2])
    g = tables.get("vcm.goal")
    if g is not None and g["detect"] > 0:
        t = int(g["type"])
        sees["posts"] = [_rl(g["v1"][:2])] + ([_rl(g["v2"][:2])] if t == 3 else [])
        sees["postType"] = t
    c = tables.get("vcm.corner")
    if c is not None and c["detect"] > 0:
        sees["corner"] = {"v": _rl(c["v"][:2]), "type": int(c["type"])}
    ln = tables.get("vcm.line")
    if ln is not None and ln["detect"] > 0:
        n = int(min(max(ln["nLines"], 0), len(ln["v1x"])))
        sees["lines"] = [_rl((ln["v1x"][i], ln["v1y"][i], ln["v2x"][i], ln["v2y"][i])) for i in range(n)]
    s = tables.get("vcm.spot")
    if s is not None and s["detect"] > 0:
        sees["spot"] = _rl(s["v"][:2])
    return sees


def robot_entry(rid: str, team: str, number: int, pose, upright: float,
                tables: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """One robot's part of the message: truth, and whatever of estimate and percepts its tables give."""
    e: dict[str, Any] = {"id": rid, "team": team, "number": number, "pose": _rl(pose), "upright": _r(upright, 2)}
    w = tables.get("wcm.robot")
    if w is not None:
        e["est"] = {"pose": _rl(w["pose"]), "std": _rl(w["poseStd"]), "cov": _rl(w["poseCov"], 5),
                    "time": _r(w["time"])}
    wb = tables.get("wcm.ball")
    if wb is not None:
        e["ball"] = {"field": _rl(wb["field"]), "rel": _rl((wb["x"], wb["y"])), "p": _r(wb["p"]),
                     "age": _r(wb["age"], 2)}
    if any(k.startswith("vcm.") for k in tables):
        e["sees"] = percepts(tables)
    return e


def particles(p: dict[str, Any]) -> dict[str, Any]:
    n = int(min(max(p["n"], 0), len(p["x"])))
    out = {"n": n, "x": _rl(p["x"][:n]), "y": _rl(p["y"][:n]), "a": _rl(p["a"][:n]), "w": _rl(p["w"][:n], 2)}
    if "pxx" in p and np.any(np.asarray(p["pxx"][:n]) != 0):   # the paper's filter: each hypothesis' Gaussian
        out.update(pxx=_rl(p["pxx"][:n], 4), pyy=_rl(p["pyy"][:n], 4), pxy=_rl(p["pxy"][:n], 4))
    return out


def filter_status(s: dict[str, Any]) -> dict[str, Any]:
    return {"mode": s["mode"], "filter": s["filter"], "ess": _r(s["ess"]), "agreement": _r(s["agreement"]),
            "resets": int(s["resets"]), "lastReset": s["lastReset"], "dropped": int(s["dropped"]),
            "injections": int(s["injections"])}


class FieldFeed:
    """Builds the field messages from the session's frames and the server's shm view (one per server)."""

    def __init__(self, session: "Session", shm: ShmView):
        self.session = session
        self.shm = shm
        self._layout: tuple[int, list[tuple[str, str, int, int]], int] | None = None
        self._present: dict[str, set[str]] = {}
        self._readers: dict[tuple[str, str], TableReader] = {}  # checked for currency at each presence refresh
        self._present_at = -1e9
        self._cache: dict[str | None, tuple[Any, str]] = {}

    def _robots(self, frame: "Frame") -> tuple[list[tuple[str, str, int, int]], int]:
        """(id, team, number, index of its torso in the frame's bodies) per robot, and the ball's index."""
        if self._layout is None or self._layout[0] != frame.generation:
            w = self.session.world
            where = {int(b): i for i, b in enumerate(self.session.bodies)}
            placed = {p.robot_id: p for p in w.placements}
            robots = [(rid, placed[rid].team, placed[rid].number, where[int(w.torso_ids[k])])
                      for k, rid in enumerate(w.robot_ids)]
            self._layout = (frame.generation, robots, where.get(int(w.ball_body), -1))
            self._present_at = -1e9
            self._cache.clear()
        return self._layout[1], self._layout[2]

    def _tables(self) -> dict[str, set[str]]:
        now = time.monotonic()
        if now - self._present_at > PRESENCE_REFRESH_S:
            self._present = {r: set(t) for r, t in self.shm.segments().items()}
            self._present_at = now
            self._readers.clear()  # the view's reader() looks again whether each segment is still the same
        return self._present

    def _read(self, rid: str, table: str) -> dict[str, Any] | None:
        if table not in self._tables().get(rid, ()):
            return None
        try:
            r = self._readers.get((rid, table))
            if r is None or r.closed:
                r = self._readers[(rid, table)] = self.shm.reader(rid, table)
            if r.write_count == 0:  # created, never written: nothing to show yet
                return None
            return r.read()
        except (NotFound, ShmError, ValueError):  # gone meanwhile (ValueError: its mapping was closed)
            self._present.get(rid, set()).discard(table)
            self._readers.pop((rid, table), None)
            return None

    def check_robot(self, rid: str) -> None:
        w = self.session.world
        if w is None or rid not in w.robots:
            robots = ", ".join(w.robot_ids) if w is not None else ""
            raise NotFound(f"unknown robot {rid!r} for the field view; robots: {robots}")

    def message(self, frame: "Frame", selected: str | None = None) -> str | None:
        """The message for this frame (JSON text), built once per frame and selection for every client;
        None for a frame of a scene that is being replaced (its world is gone)."""
        cached = self._cache.get(selected)
        if cached is not None and cached[0] is frame:
            return cached[1]
        if frame.generation != self.session.generation:
            return None
        robots, ball_i = self._robots(frame)
        out_robots = []
        for rid, team, number, i in robots:
            m = frame.xmat[i]
            tables = {t: v for t in ROBOT_TABLES if (v := self._read(rid, t)) is not None}
            pose = (frame.xpos[i, 0], frame.xpos[i, 1], math.atan2(m[3], m[0]))
            entry = robot_entry(rid, team, number, pose, m[8], tables)
            if "gcm.team" in tables:  # the role; with team play (wcm.team) gcm.team.role 0 is a goalie
                role, _ = role_of(float(tables["gcm.team"]["role"]), number, "wcm.team" in self._tables().get(rid, ()))
                entry["role"] = ROLES[role][0]
            out_robots.append(entry)
        msg: dict[str, Any] = {
            "channel": "field" if selected is None else f"field/{selected}", "type": "field",
            "tick": frame.tick, "sim_time_s": frame.time_s, "wall_s": frame.wall_s, "generation": frame.generation,
            "ball": _rl(frame.xpos[ball_i, :2]) if ball_i >= 0 else None, "robots": out_robots}
        if selected is not None:
            msg["selected"] = selected
            p = self._read(selected, "wcm.particle")
            if p is not None:
                msg["particles"] = particles(p)
            s = self._read(selected, "wcm.status")
            if s is not None:
                msg["status"] = filter_status(s)
        text = json.dumps(msg, separators=(",", ":"))
        self._cache[selected] = (frame, text)
        if len(self._cache) > 16:  # selections nobody looks at any more
            self._cache = {k: v for k, v in self._cache.items() if v[0] is frame}
        return text
