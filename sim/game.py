"""A game: one World, every robot's software, the simulated network, the built-in GameController
(and, where asked, the automatic referee), stepped together in lockstep (DESIGN.md "A `Game` adds
the referee/GameController and team-communication transport").

    with Game("game", seed=7) as g:            # scene name or SceneConfig; namespace optional
        g.gc.set_state("ready")
        g.step(100)                             # 100 ticks of 10 ms: GameController, network, robots, physics
        snap = g.snapshot(); g.step(500); g.restore(snap)   # back in time; the run continues bit for bit
        g.events                                # what happened (GameEvent), newest last

Per tick, in this order (the order is part of a seeded game's result): the built-in GameController
sends its packet when one is due (real UDP to the hub, which waits for it), the hub hands the
datagrams that arrived to the robots, every robot's software runs (cognition first on its grid),
physics advances, then the tick listeners run (the referee looks at the world the tick left).

The headless `touchline game`, the scenarios, `touchline bench game` and the dashboard's session all
run games through here.

Options (keywords, all with defaults that keep the old behaviour apart from the referee):
- `referee`: None/True the automatic referee (sim/referee.py, configs/game/referee.toml) when there is
  a GameController, False none, or a RefereeParams; `stats`: the statistics (sim/game_stats.py).
  Both are tick listeners after physics; `game.touches` (who touched the ball) feeds both.
- `opponent`: the red team: "ours" (the same software), "static" (no perception, no behaviour: it
  stands at its kick-off positions all game, never called inactive) or "params:<path>" (our
  software with another behaviour parameter set: a player.toml, or a folder with any of player.toml,
  goalie.toml, head.toml; the rest from configs/behaviour).
- `halves` (1 or 2), `half_s` (the GameController's half length), `ready_s`, `half_time_s`;
  `perception` ("oracle" | "vision": every robot that perceives) and `seed` override the scene's.

This is sim code, not robot software: it reads and writes no blackboard table.
"""
from __future__ import annotations

import dataclasses
import hashlib
import inspect
import math
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from runtime.gamecontroller.packets import RETURN_PORT
from sim.network import UdpHub
from sim.scene import SceneConfig, load_scene
from sim.software import InstalledSoftware, install_software
from sim.world import TICK_S, World

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()


@dataclasses.dataclass(frozen=True)
class GameEvent:
    """Something a spectator would name: a goal, a penalty, a role change, a flip correction, ...
    `kind` is a short machine name (goal, penalty, unpenalised, state, ball_out, kick_in, role,
    flip, fall, crash, touch, shot, ...); `message` the sentence the event feed shows."""
    time_s: float
    kind: str
    message: str
    team: str | None = None     # "blue" | "red"
    robot: str | None = None    # robot id, e.g. "red3"
    data: dict[str, Any] = dataclasses.field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


class SceneMismatch(ValueError):
    """A snapshot of another scene (or another set of robots) cannot be restored into this game."""


@dataclasses.dataclass(frozen=True)
class GameSnapshot:
    """A game at one tick (Game.snapshot): the pickled state and what it must be restored into."""
    tick: int
    time_s: float
    fingerprint: dict[str, Any]
    blob: bytes
    # big blackboard tables, outside the pickle: (robot, table) -> zlib-compressed chunks; a chunk
    # that did not change since the game's previous snapshot is the same bytes object (shared)
    big_tables: dict[tuple[str, str], tuple[bytes, ...]] = dataclasses.field(default_factory=dict)

    def pieces(self) -> list[bytes]:
        """The bytes objects this snapshot holds (some shared with its neighbours: count by id)."""
        return [self.blob, *(c for chunks in self.big_tables.values() for c in chunks)]

    @property
    def size_bytes(self) -> int:
        """Its size, shared chunks counted in full."""
        return sum(len(p) for p in self.pieces())


BIG_TABLE = 4096      # bytes: a table this big goes in chunks outside the pickle (vcm.image: 696 KB)
CHUNK = 65536         # bytes per chunk


_WHAT = {"scene": "the scene", "config": "the scene's configuration", "robots": "the robots",
         "software": "the robots running software", "network": "the network (its UDP ports)",
         "parts": "the game's parts (GameController, referee, statistics)"}


def _fingerprint_difference(theirs: dict[str, Any], mine: dict[str, Any]) -> str:
    """'' when a snapshot with fingerprint `theirs` may be restored into a game with `mine`."""
    out = []
    for key, what in _WHAT.items():
        a, b = theirs.get(key), mine.get(key)
        if a != b:
            if key in ("robots", "software"):
                out.append(f"{what} differ (snapshot: {', '.join(a or ()) or 'none'}; "
                           f"here: {', '.join(b or ()) or 'none'})")
            elif key == "config" and theirs.get("scene") == mine.get("scene"):
                out.append(f"{what} changed since the snapshot")
            elif key != "config":
                out.append(f"{what} differ (snapshot: {a}; here: {b})")
    return "; ".join(out)
OPPONENTS = ("ours", "static", "params:<path>")


@dataclasses.dataclass(frozen=True)
class TeamBehaviour:
    """A team's behaviour parameter sets (None: the configs/behaviour file); what Behaviour's
    `params` takes (body_player, body_goalie and head pick their own set from it)."""
    player: Any = None
    goalie: Any = None
    head: Any = None
    source: str = ""


def load_team_behaviour(path: str | Path) -> TeamBehaviour:
    """A player.toml, or a folder with any of player.toml, goalie.toml, head.toml (ConfigError
    names the file, key and range of a bad value)."""
    from runtime.behaviour.goalie_params import load_goalie_params
    from runtime.behaviour.head_params import load_head_params
    from runtime.behaviour.params import load_player_params
    from runtime.config import ConfigError

    p = Path(path)
    if p.is_dir():
        files = {name: p / f"{name}.toml" for name in ("player", "goalie", "head")}
        found = {k: v for k, v in files.items() if v.exists()}
        if not found:
            raise ConfigError(f"opponent parameters {p}: the folder has none of player.toml, goalie.toml, head.toml")
        return TeamBehaviour(player=load_player_params(found["player"]) if "player" in found else None,
                          goalie=load_goalie_params(found["goalie"]) if "goalie" in found else None,
                          head=load_head_params(found["head"]) if "head" in found else None, source=str(p))
    if not p.exists():
        raise ConfigError(f"opponent parameters {p}: no such file or folder (give a player.toml or a folder "
                          "with player.toml / goalie.toml / head.toml)")
    return TeamBehaviour(player=load_player_params(p), source=str(p))


def parse_opponent(opponent: str) -> tuple[str, TeamBehaviour | None]:
    """("ours" | "static" | "params", its parameters) from "ours", "static" or "params:<path>"."""
    if opponent in ("ours", "static"):
        return opponent, None
    if opponent.startswith("params:") and len(opponent) > len("params:"):
        return "params", load_team_behaviour(opponent[len("params:"):])
    raise ValueError(f"opponent must be one of {', '.join(OPPONENTS)}, got {opponent!r}")


def game_scene(config: SceneConfig, *, opponent: str = "ours", perception: str | None = None,
               seed: int | None = None, robots_mode: str | None = None) -> SceneConfig:
    """The scene with the game options applied (a new SceneConfig; the file is not touched).
    `robots_mode`: "inprocess" or "process" overrides the scene's `robots` (sim/procs)."""
    if perception is not None and perception not in ("oracle", "vision"):
        raise ValueError(f"perception must be oracle or vision, got {perception!r}")
    if robots_mode is not None and robots_mode not in ("inprocess", "process"):
        raise ValueError(f"robots must be inprocess or process, got {robots_mode!r}")
    info = config.scene
    update: dict[str, Any] = {}
    if seed is not None:
        update["seed"] = int(seed)
    if robots_mode is not None and robots_mode != info.robots:
        update["robots"] = robots_mode
    if perception is not None:
        update["perception"] = perception
    robots = list(config.robots)
    if perception is not None:
        robots = [r.model_copy(update={"perception": None}) if r.perception not in (None, "off") else r
                  for r in robots]
    if opponent == "static":
        from runtime.world.params import load_localization_params

        table = load_localization_params().kickoff_theirs
        placed = []
        for r in robots:
            if r.team != "red":
                placed.append(r)
                continue
            # its receiving team's set position, red's own-half frame rotated by 180 deg
            pose = table[min(r.number, len(table)) - 1] if table else None
            xya = (-pose.x, -pose.y, (pose.a_deg + 360.0) % 360.0 - 180.0) if pose else r.pose
            placed.append(r.model_copy(update={"perception": "off", "behaviour": False, "pose": xya}))
        robots = placed
    if not update and robots == list(config.robots):
        return config
    return config.model_copy(update={"scene": info.model_copy(update=update), "robots": robots})


class Game:
    def __init__(self, scene: str | Path | SceneConfig = "game", namespace: str | None = None, *,
                 protocol: int = 18, hub: UdpHub | None = None, gamecontroller: bool = True,
                 gc_params=None, on_event: Callable[[GameEvent], None] | None = None,
                 referee=None, stats: bool = True, opponent: str = "ours", halves: int = 2,
                 half_s: float | None = None, ready_s: float | None = None,
                 half_time_s: float | None = None, perception: str | None = None, seed: int | None = None,
                 network: bool = True, message_budget: int | None = None,
                 behaviour: str | Path | TeamBehaviour | None = None, robots: str | None = None):
        """`hub`: an existing UdpHub to use (the dashboard keeps one for its whole session: the ports
        stay the same across scene loads); without one the game opens its own on free ports
        (so many headless games can run side by side) and closes it at the end. `network=False`:
        no hub at all (the robots' GameController receivers play on their buttons, UPenn's Webots
        mode; the dashboard's `--gamecontroller none`), so no built-in GameController either.
        Game options: `referee` (None: on when a GameController runs; False: off; a RefereeParams),
        `stats`, `opponent` ("ours", "static", "params:<path>"), `halves`, `half_s`, `ready_s`,
        `half_time_s`, `message_budget` (team messages per team and game, 0 none), `perception`,
        `seed` and `robots` ("inprocess" | "process": each robot's software in its own OS process,
        sim/procs) override the scene's and the GameController's. Process mode has no snapshots.
        `behaviour`: the blue team's behaviour parameters (a TeamBehaviour, or a path as in
        "params:<path>"; None: configs/behaviour), the tuner's trials (sim/batch/tune.py)."""
        if not network and (hub is not None or gamecontroller):
            raise ValueError("Game(network=False) has no UDP hub: pass no hub and gamecontroller=False "
                             "(a built-in GameController needs the network)")
        from sim.game_stats import GameStats
        from sim.gamecontroller import BuiltinGameController, load_gamecontroller_params
        from sim.referee import BallTouches, Referee, RefereeParams

        if halves not in (1, 2):
            raise ValueError(f"halves must be 1 or 2, got {halves!r}")
        kind, team_params = parse_opponent(opponent)
        blue_params = load_team_behaviour(behaviour) if isinstance(behaviour, (str, Path)) else behaviour
        config = scene if isinstance(scene, SceneConfig) else load_scene(scene)
        config = game_scene(config, opponent=kind, perception=perception, seed=seed, robots_mode=robots)
        self.opponent = opponent
        self.halves = halves
        gc_update = {k: v for k, v in (("half_s", half_s), ("ready_s", ready_s), ("half_time_s", half_time_s),
                                       ("message_budget", message_budget)) if v is not None}
        if gc_update:
            base = gc_params or load_gamecontroller_params()
            gc_params = base.model_validate({**base.model_dump(), **gc_update})
        self.referee = None
        self.stats = None
        self.touches = None
        self.events: list[GameEvent] = []
        self.event_listeners: list[Callable[[GameEvent], None]] = [on_event] if on_event else []
        self.protocol = protocol
        self._chunk_cache: dict[tuple[str, str], tuple] = {}  # for snapshots (_chunks)
        self._own_hub = hub is None
        self._taps: dict[int, Callable] = {}   # team port -> the GameController hearing it
        self.hub: UdpHub | None = None
        self.world: World | None = None
        self.software: InstalledSoftware | None = None
        self.gc: BuiltinGameController | None = None
        try:
            if network:
                self.hub = hub if hub is not None else UdpHub(
                    gc_port=0, return_port=0 if protocol == 18 else None)
            self.world = World(config)
            teams = {"blue": self.world.scene.teams.blue, "red": self.world.scene.teams.red}
            self.teams = teams
            by_team = {"red": team_params, "blue": blue_params}
            team_of = {p.robot_id: by_team[p.team] for p in self.world.placements
                       if by_team.get(p.team) is not None}
            self.software = install_software(self.world, namespace, network=self.hub, teams=teams,
                                             behaviour_params=team_of or None)
            if gamecontroller:
                self.gc = BuiltinGameController(
                    teams=teams, protocol=protocol, send=self._gc_send, world=self.world, params=gc_params,
                    on_event=self._gc_event,
                    return_port=self.hub.return_port if protocol == 18 else self.hub.gc_port,
                    listen_returns=False)
                self.hub.on_return.append(self._gc_return)
                self._taps = {port: self._team_tap(colour) for colour, port in self.software.team_ports.items()}
                for port, tap in self._taps.items():
                    self.hub.taps.setdefault(port, []).append(tap)
            self.world.before_tick.insert(0, self._before_tick)
            self.touches = BallTouches(self.world)
            if referee is None:
                referee = self.gc is not None
            if referee is not False and self.gc is not None:
                params = referee if isinstance(referee, RefereeParams) else None
                self.referee = Referee(self, params, halves=halves,
                                       exempt_teams=("red",) if kind == "static" else ())
            if stats:
                self.stats = GameStats(self)
        except BaseException:
            self.close()
            raise

    # ---- the GameController on the wire -----------------------------------------------------------
    def _gc_send(self, data: bytes) -> None:
        # from the hub's own send socket: the hub waits for it in this tick's poll (a seeded game is
        # the same every run), and its source port, which the robots note in gcm.control, is the
        # hub's, the same for every game on this hub (a snapshot restores into a fresh game exactly)
        host = "127.0.0.1" if self.hub.bind_host in ("0.0.0.0", "") else self.hub.bind_host
        self.hub.send(data, (host, self.hub.gc_port), expect=True)

    def _gc_return(self, data: bytes, address) -> None:
        if self.gc is not None:
            self.gc.on_return(data, address)

    def _team_tap(self, colour: str):
        """What the GameController hears on a team's port: every message, counted against its budget."""
        def heard(data: bytes, address) -> None:
            if self.gc is not None:
                self.gc.team_message(colour, len(data))
        return heard

    def _gc_event(self, level: str, message: str, robot: str | None = None) -> None:
        self.emit("gamecontroller", message, robot=robot, data={"level": level})

    def _before_tick(self, world: World) -> None:
        if self.gc is not None:
            self.gc.tick()

    # ---- events -----------------------------------------------------------------------------------
    def emit(self, kind: str, message: str, *, team: str | None = None, robot: str | None = None,
             data: dict[str, Any] | None = None) -> GameEvent:
        ev = GameEvent(self.world.time_s if self.world is not None else 0.0, kind, message, team, robot,
                       dict(data or {}))
        self.events.append(ev)
        for listener in list(self.event_listeners):
            listener(ev)
        return ev

    # ---- running ----------------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self.world.time_s

    def step(self, ticks: int = 1) -> None:
        self.world.step(ticks)

    def run_for(self, seconds: float) -> None:
        self.world.step(max(0, round(seconds / TICK_S)))

    @property
    def over(self) -> bool:
        """The referee has called the end of the game (the last half is finished)."""
        return self.referee is not None and self.referee.over

    def play(self, max_s: float | None = None, on_progress: Callable[["Game"], None] | None = None,
             every_ticks: int = 100) -> None:
        """Run until the referee ends the game (or `max_s` of simulated time), calling `on_progress`
        every `every_ticks` ticks."""
        if self.referee is None and max_s is None:
            raise ValueError("without a referee the game never ends by itself: give max_s")
        end = math.inf if max_s is None else self.time_s + max_s
        while not self.over and self.time_s < end - 1e-9:
            ticks = every_ticks if end == math.inf else min(every_ticks, max(1, round((end - self.time_s) / TICK_S)))
            self.world.step(ticks)
            if on_progress is not None:
                on_progress(self)

    def result(self) -> dict[str, Any]:
        """The game as plain data: score, the statistics, the referee's status, faults, event counts."""
        counts: dict[str, int] = {}
        for ev in self.events:
            counts[ev.kind] = counts.get(ev.kind, 0) + 1
        gc = self.gc.status() if self.gc is not None else None
        return {
            "scene": self.world.scene.scene.name, "seed": self.world.scene.scene.seed,
            "opponent": self.opponent, "halves": self.halves, "time_s": round(self.time_s, 2),
            "score": dict(self.gc.score) if self.gc is not None else None,
            "state": gc["state"] if gc else None, "over": self.over,
            "stats": self.stats.result() if self.stats is not None else None,
            "referee": self.referee.status() if self.referee is not None else None,
            "faults": [{"time_s": round(t, 2), "robot": rid, "error": err} for t, rid, err, _ in self.world.faults],
            "event_counts": counts,
            "team_messages": {t["team"]: {"messages": t["messages"], "budget_left": t["message_budget_left"],
                                          "fault": t["message_fault"]} for t in gc["teams"]} if gc else None,
            # process mode: per robot process its pid, ticks answered, ticks missed (slow_robot "skip"), fault
            "robot_processes": self.software.stats() if hasattr(self.software, "stats") else None,
        }

    # ---- snapshots (the timeline) -----------------------------------------------------------------
    # Game attributes carried by a snapshot besides the world, the software, the network and the
    # events: one with snapshot()/restore() methods is asked for its state, any other object is an
    # anchor (its attributes are pickled and written back into it: sim/snapshot.py). None is skipped.
    snapshot_parts: tuple[str, ...] = ("gc", "referee", "stats", "touches")

    def fingerprint(self) -> dict[str, Any]:
        """What a snapshot must agree on to be restored here: the scene (its whole configuration),
        the robots running software, the network's ports and whether a GameController runs."""
        scene = self.world.scene
        hub = self.hub
        return {"scene": scene.scene.name,
                "config": hashlib.sha1(scene.model_dump_json().encode()).hexdigest()[:16],
                "robots": tuple(self.world.robot_ids), "software": tuple(self.software),
                "network": None if hub is None else (hub.gc_port, hub.return_port, hub.send_port, hub.ports),
                "parts": tuple(n for n in self.snapshot_parts if getattr(self, n, None) is not None)}

    def _shared(self) -> dict[tuple, Any]:
        """Name -> object for everything a snapshot refers to instead of copying (sim/snapshot.py)."""
        w = self.world
        out: dict[tuple, Any] = {("game",): self, ("world",): w, ("model",): w.model, ("data",): w.data,
                                 ("servo",): w.servo, ("renderers",): w.renderers, ("scene",): w.scene,
                                 ("field",): w.field, ("robot_config",): w.robot_config,
                                 ("software",): self.software, ("field_map",): self.software.field_map}
        for rid, robot in w.robots.items():
            out[("robot", rid)] = robot
        for key, cam in w.camera_models.items():
            out[("camera_model", *key)] = cam
        if self.hub is not None:
            out[("hub",)] = self.hub
        for rid, sw in self.software.items():
            if sw.blackboard is not None:
                out[("board", rid)] = sw.blackboard
                for key in sw.blackboard.tables:
                    writer = sw.blackboard.writer(key)
                    out[("writer", rid, key)] = writer
                    # the numpy views of its fields in shared memory that modules keep (writer.view)
                    for field, view in writer._views.items():
                        out[("view", rid, key, field)] = view
                    # and its float64 block (writer.float64_block: WorldView reads plain floats from it)
                    out[("doubles", rid, key)] = writer.float64_block()[0]
        for name in self.snapshot_parts:
            part = getattr(self, name, None)
            if part is not None:
                out[("part", name)] = part
        return out

    def _anchors(self) -> dict[tuple, Any]:
        """Name -> object for the software objects that keep their identity across a restore (the
        world's controllers, the dashboard and the trials hold them)."""
        out: dict[tuple, Any] = {}
        seen: set[int] = set()

        def add(name: tuple, obj: Any) -> None:
            if obj is not None and hasattr(obj, "__dict__") and id(obj) not in seen:
                seen.add(id(obj))
                out[name] = obj

        for rid, sw in self.software.items():
            add(("sw", rid), sw)
            for attr in ("runtime", "motion", "walk", "cognition", "behaviour", "gamecontrol"):
                add(("sw", rid, attr), getattr(sw, attr))
            if not inspect.ismethod(sw.controller):
                add(("sw", rid, "controller"), sw.controller)
            cog = sw.cognition
            if cog is not None:
                add(("sw", rid, "world_model"), getattr(cog, "world", None))
                add(("sw", rid, "vision"), getattr(cog, "vision", None))
                if inspect.ismethod(cog.percepts):
                    add(("sw", rid, "percepts"), cog.percepts.__self__)
            if sw.behaviour is not None:
                for name, fsm in getattr(sw.behaviour, "fsms", {}).items():
                    add(("sw", rid, "fsm", name), fsm)
        for name in self.snapshot_parts:
            part = getattr(self, name, None)
            if part is not None and not hasattr(part, "snapshot"):
                add(("part", name), part)
        return out

    def snapshot(self) -> "GameSnapshot":
        """Everything needed to continue exactly from now (world, every robot's software and
        blackboard, the GameController and the other parts, the network's queued datagrams, the
        events and faults so far), as one immutable pickle: restore it as often as you like.
        Call it between ticks (not from inside a tick hook)."""
        from sim import snapshot as snap_mod

        if self.world.scene.scene.robots == "process":
            raise RuntimeError("a game with robot processes (robots = \"process\") has no snapshots: the robots' "
                               "state is in their own processes; use robots = \"inprocess\" for the timeline")
        anchors = self._anchors()
        shared = {**self._shared(), **anchors}
        sw = self.software
        boards: dict[str, dict[str, bytes]] = {}
        big: dict[tuple[str, str], tuple[bytes, ...]] = {}
        for rid, s in sw.items():
            if s.blackboard is None:
                continue
            boards[rid] = {}
            for key, block in s.blackboard.snapshot().items():
                if len(block) < BIG_TABLE:
                    boards[rid][key] = block
                else:
                    big[(rid, key)] = self._chunks(rid, key, block)
        controllers = {rid: ("running" if sw.running(rid) else "taken" if rid in sw._taken else "stopped")
                       for rid in sw}
        state = {
            "world": self.world.snapshot(),
            "faults": list(self.world.faults),
            "boards": boards,
            "anchors": {name: snap_mod.anchor_state(obj) for name, obj in anchors.items()},
            "parts": {name: getattr(self, name).snapshot() for name in self.snapshot_parts
                      if hasattr(getattr(self, name, None), "snapshot")},
            "controllers": controllers,
            "hub": self.hub.snapshot() if self.hub is not None else None,
            "events": list(self.events),
        }
        blob = snap_mod.dumps(state, shared)
        return GameSnapshot(self.world.tick, self.world.time_s, self.fingerprint(), blob, big)

    def _chunks(self, rid: str, key: str, block: bytes) -> tuple[bytes, ...]:
        """A big table as compressed chunks, reusing the previous snapshot's where nothing changed
        (under oracle percepts vcm.image is 10 x 696 KB that hardly change: compressing it every
        time was half the cost of a snapshot)."""
        old = self._chunk_cache.get((rid, key))
        if old is not None and old[0] == block:
            return old[2]
        raws, packed = [], []
        for n, i in enumerate(range(0, len(block), CHUNK)):
            raw = block[i:i + CHUNK]
            if old is not None and n < len(old[1]) and old[1][n] == raw:
                packed.append(old[2][n])
            else:
                packed.append(zlib.compress(raw, 1))
            raws.append(raw)
        out = tuple(packed)
        self._chunk_cache[(rid, key)] = (block, raws, out)
        return out

    def restore(self, snap: "GameSnapshot") -> None:
        """Back (or forward) to a snapshot of this game or of another Game of the same scene with the
        same network; refuses any other (SceneMismatch, saying what differs). Call it between ticks."""
        from sim import snapshot as snap_mod

        if not isinstance(snap, GameSnapshot):
            raise TypeError(f"Game.restore needs a GameSnapshot (from Game.snapshot()), got {type(snap).__name__}")
        mine = self.fingerprint()
        diff = _fingerprint_difference(snap.fingerprint, mine)
        if diff:
            raise SceneMismatch(f"cannot restore a snapshot of scene {snap.fingerprint['scene']!r} "
                                f"(t = {snap.time_s:.2f} s) into this game of scene {mine['scene']!r}: {diff}")
        anchors = self._anchors()
        state = snap_mod.loads(snap.blob, {**self._shared(), **anchors})
        missing = set(state["anchors"]) ^ set(anchors)
        if missing:
            raise SceneMismatch(f"cannot restore the snapshot (t = {snap.time_s:.2f} s): its software objects "
                                f"differ from this game's ({', '.join(map(str, sorted(missing)))})")
        w = self.world
        w.restore(state["world"])
        w.faults[:] = state["faults"]
        for name, obj in anchors.items():
            snap_mod.restore_anchor(obj, state["anchors"][name])
        sw = self.software
        for rid, blocks in state["boards"].items():
            sw[rid].blackboard.restore(blocks)
        for (rid, key), chunks in snap.big_tables.items():
            sw[rid].blackboard.restore({key: b"".join(zlib.decompress(c) for c in chunks)})
        for rid, how in state["controllers"].items():
            if how == "running":
                sw._taken.discard(rid)
                w.controllers[rid] = sw[rid].controller
            else:  # a fault stopped it, or a trial had it (the trial is not part of the game): the servos hold
                w.controllers.pop(rid, None)
                if how == "taken":
                    sw._taken.add(rid)
                else:
                    sw._taken.discard(rid)
        for name, part_state in state["parts"].items():
            getattr(self, name).restore(part_state)
        if self.hub is not None:
            self.hub.restore(state["hub"])
        self.events[:] = state["events"]

    # ---- the end ----------------------------------------------------------------------------------
    def close(self) -> None:
        for listener in (self.stats, self.referee, self.touches):
            if listener is not None and self.world is not None and listener in self.world.tick_listeners:
                self.world.tick_listeners.remove(listener)
        if self.gc is not None:
            self.gc.close()
            self.gc = None
        if self.hub is not None and self._gc_return in self.hub.on_return:
            self.hub.on_return.remove(self._gc_return)
        for port, tap in self._taps.items():
            if self.hub is not None and tap in self.hub.taps.get(port, ()):
                self.hub.taps[port].remove(tap)
        self._taps = {}
        if self.software is not None:
            self.software.close()
            self.software = None
        if self.world is not None:
            self.world.close()
            self.world = None
        if self.hub is not None and self._own_hub:
            self.hub.close()
        self.hub = None

    def __enter__(self) -> "Game":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
