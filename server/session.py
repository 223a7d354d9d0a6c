"""A Session owns one Game (sim/game.py: the World, every robot's software, the built-in
GameController) and runs it on its own simulation thread; `session.world`, `session.software` and
`session.gc` are the game's. The UDP hub is the session's (its ports stay across scene loads).

Everything that touches MuJoCo (stepping, placing, rendering cameras with EGL, loading a scene)
happens on that thread: REST handlers send it a command (`session.call(fn)`) that runs between
two ticks, so pause and step are exact. After every tick the thread leaves a `Frame` (tick, sim
time, wall time, body poses) for the streams to pick up; it never waits for a client.

Cameras are rendered only while someone asked for them (`camera_demand`), at most at the rate
asked: the simulation thread copies the state (mj_copyData) for a render thread, which owns its
own EGL renderers, puts each render through the robot's camera model (the frame the robot's
vision gets at that tick) and hands back that frame, as YUYV and as RGB (JPEG encoding happens
elsewhere): what the dashboard shows is what the robot sees.
"""
from __future__ import annotations

import collections
import concurrent.futures
import dataclasses
import errno
import queue
import socket
import threading
import time
import traceback
from typing import Any, Callable

import mujoco
import numpy as np

from server.limits import DashboardConfig, load_dashboard_config, put_back_point
from sim.game import Game, GameEvent
from sim.publish import ShmPublisher
from sim.software import InstalledSoftware
from sim.world import TICK_S, World

MAX_SPEED = 100.0
MIN_SPEED = 0.1
EVENT_HISTORY = 200


@dataclasses.dataclass(frozen=True)
class Frame:
    tick: int
    time_s: float
    wall_s: float          # time.time() when the tick finished (for latency measurements)
    generation: int        # scene generation: changes when a scene is (re)loaded
    xpos: np.ndarray       # (B, 3) world positions of the moving bodies
    xmat: np.ndarray       # (B, 9) their rotations, row-major


@dataclasses.dataclass(frozen=True)
class CameraImage:
    robot: str
    camera: str
    tick: int
    time_s: float
    wall_s: float          # time.time() when rendering finished
    rgb: np.ndarray        # the camera's frame as RGB (yuyv_to_rgb of `yuyv`)
    tick_wall_s: float = 0.0  # time.time() when the rendered tick finished (its Frame's wall_s)
    yuyv: np.ndarray | None = None  # the frame as the camera delivers it (through its camera model)


@dataclasses.dataclass(frozen=True)
class GameControllerOptions:
    """How the robots get their game state (`touchline serve --gamecontroller ...`):
    builtin  the server's own GameController (sim/gamecontroller.py) sends to the robots' hub;
    external the hub listens on `port` for a standard GameController on this machine;
    none     no network at all: the robots play on their buttons (UPenn's Webots mode)."""
    mode: str = "builtin"
    port: int = 3838        # the robots' GameController port (the hub binds it)
    protocol: int = 18      # what the built-in GameController sends: 7 (2013) or 18 (current)
    bind: str = "127.0.0.1"  # where the hub (and the built-in GameController's return socket) bind

    def __post_init__(self):
        if self.mode not in ("builtin", "external", "none"):
            raise ValueError(f"gamecontroller mode must be builtin, external or none, got {self.mode!r}")
        if self.protocol not in (7, 18):
            raise ValueError(f"gamecontroller protocol must be 7 or 18, got {self.protocol!r}")
        if not 0 <= self.port <= 65535:
            raise ValueError(f"gamecontroller port must be 0-65535, got {self.port}")


class GcPortBusy(OSError):
    """The GameController UDP port is taken (external mode: the user must choose another)."""


def udp_port_busy(host: str, port: int) -> bool:
    """True if a UDP socket is bound to (host, port). The probe sets no SO_REUSEADDR, so it fails on
    any socket bound there, also one that set it (which a second bind would silently share)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind((host, port))
        except OSError as err:
            if err.errno == errno.EADDRINUSE:
                return True
            raise
    return False


@dataclasses.dataclass(frozen=True)
class Event:
    level: str  # info, warning, error
    message: str
    time_s: float
    wall_s: float
    robot: str | None = None
    detail: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


class SpeedMeter:
    """The one measure of achieved speed: simulated seconds per wall second over windows of
    `window_s` in which the simulation ran without a pause, a speed change or a scene load.

    `update` is called every loop turn; it returns the new real-time factor when a window closes
    (0.0 as soon as the simulation pauses, None otherwise) and a warning when the last `slow_windows`
    windows in a row all ran below `slow_fraction` of the speed asked. The warning quotes the figure
    just returned, which is the status's `real_time_factor` from then on, so the two agree; a window
    that spans a pause, a speed change or a scene load is dropped, not measured.
    """

    def __init__(self, window_s: float = 0.5, slow_fraction: float = 0.8, slow_windows: int = 2,
                 repeat_s: float = 30.0):
        self.window_s, self.slow_fraction, self.slow_windows, self.repeat_s = \
            window_s, slow_fraction, slow_windows, repeat_s
        self._key: tuple | None = None
        self._wall = self._ticks = 0.0
        self._slow = 0
        self._warned_wall = -1e9

    def update(self, now: float, ticks: int, running: bool, speed: float | None,
               generation: int) -> tuple[float | None, str | None]:
        key = (running, speed, generation)
        if key != self._key:  # start a fresh window at the new setting
            self._key, self._wall, self._ticks, self._slow = key, now, ticks, 0
            return (None if running else 0.0), None
        if not running or now - self._wall < self.window_s:
            return None, None
        rtf = (ticks - self._ticks) * TICK_S / (now - self._wall)
        self._wall, self._ticks = now, ticks
        self._slow = self._slow + 1 if speed is not None and rtf < self.slow_fraction * speed else 0
        if self._slow >= self.slow_windows and now - self._warned_wall > self.repeat_s:
            self._warned_wall = now
            return rtf, (f"the simulation runs at {rtf:.2f}× real time, slower than the {speed:g}× asked "
                         f"(the machine cannot keep up)")
        return rtf, None


class Session:
    def __init__(self, scene: str = "default", shm_namespace: str = "serve", settings: DashboardConfig | None = None,
                 gamecontroller: GameControllerOptions | None = None):
        from server.scene3d import moving_bodies
        from sim.gamecontroller import load_gamecontroller_params

        self._moving_bodies = moving_bodies
        self.settings = settings or load_dashboard_config()  # push limits, ball put-back (raises ConfigError)
        self.shm_namespace = shm_namespace
        self.scene_name = scene
        self.running = False
        self.speed: float | None = 1.0  # None: as fast as possible
        self.rtf = 0.0  # the achieved speed: the status shows it and the slow-speed warning quotes it
        self._ticks_run = 0  # ticks simulated since start (all worlds): what the speed measure counts
        self.generation = 0
        self.frame: Frame | None = None
        self.images: dict[tuple[str, str], CameraImage] = {}
        self.camera_demand: dict[tuple[str, str], float] = {}  # (robot, camera) -> Hz; replaced whole
        self.events: collections.deque[Event] = collections.deque(maxlen=EVENT_HISTORY)
        self.event_listeners: list[Callable[[Event], None]] = []
        self.frame_listeners: list[Callable[[Frame], None]] = []
        self.image_listeners: list[Callable[[tuple[str, str]], None]] = []  # called from the render thread
        self._commands: queue.Queue = queue.Queue()
        self._stop = threading.Event()
        self._ready = concurrent.futures.Future()
        self.game: Game | None = None
        self.publisher: ShmPublisher | None = None
        # the simulated network and the GameController (builtin: ours, per game; external: none here)
        self.gc_options = gamecontroller or GameControllerOptions()
        self.gc_params = load_gamecontroller_params()  # raises ConfigError before any thread starts
        from sim.referee import load_referee_params

        # the automatic referee judges (goals, ball out, penalties); the operator runs the game's flow
        # from the GameController panel, as at a real game (headless `touchline game` lets it run it)
        self.referee_params = load_referee_params().model_copy(update={"flow": "operator"})
        self.hub = None          # sim.network.UdpHub, for the whole session (the port stays the same)
        self.scene_listeners: list[Callable[[], None]] = []  # after a scene load or reset (sim thread)
        self._gc_notes: list[tuple[str, str]] = []  # (level, message) said once the world is loaded
        self._render_busy = threading.Event()  # set while the render thread works on a job
        self._render_job = None
        self._snapshot = None  # (generation, model, MjData copy) for the render thread
        self._pause_request: tuple[str, str | None] | None = None  # set inside a tick: pause at its end
        # a recording replayed in place of the simulation (server/replay.py): the sim thread advances its
        # clock instead of physics; `_live_scene` is what closing it loads again
        self.replay = None
        self._live_scene = scene
        self._live_game: tuple[dict[str, Any] | None, dict[str, Any] | None] = (None, None)  # its options, origin
        # how the game now was made: scene, seed, opponent, ... and where it came from (a batch task); /api/game
        self.game_setup: dict[str, Any] | None = None
        self._replay_wall: float | None = None  # wall time the replay clock last started from
        self._replay_t0 = 0
        from server.fsm_debug import FsmDebug

        self.fsm_debug = FsmDebug(self)  # behaviour machines: read, forced, breakpoints (a frame listener)
        from server.timeline import Timeline

        self.timeline = Timeline(self, self.settings.timeline)  # snapshots to jump back to (server/timeline.py)
        self.scene_listeners.append(self.timeline.clear)
        from server.vision_debug import VisionDebug

        self.vision_debug = VisionDebug(self)  # watched robots' vision frames (a frame listener)
        from server.recording import DashboardRecording

        self.recording = DashboardRecording(self, self.settings.recordings.dir)  # the record button
        self._thread = threading.Thread(target=self._main, args=(scene,), name="touchline-sim", daemon=True)
        self._thread.start()
        self._render_thread = threading.Thread(target=self._render_main, name="touchline-render", daemon=True)
        self._render_thread.start()
        self._ready.result(timeout=120)  # raises the scene's ConfigError, if any

    # the game's parts, as the routers and the streams have always read them
    @property
    def world(self) -> World | None:
        return self.game.world if self.game is not None else None

    @property
    def software(self) -> InstalledSoftware | None:
        return self.game.software if self.game is not None else None

    @property
    def gc(self):
        """The built-in GameController (sim.gamecontroller.BuiltinGameController), or None; during a replay
        the logged one (its status at the replay's time), so the panels that read it show the log."""
        if self.replay is not None:
            return _LoggedGameController(self.replay, self.game.gc if self.game is not None else None)
        return self.game.gc if self.game is not None else None

    # ------------------------------------------------------------ thread-side
    def _main(self, scene: str) -> None:
        try:
            self._open_network()
            self._load(scene)
        except BaseException as err:  # noqa: BLE001 - reported to the constructor
            self._close_network()
            self._ready.set_exception(err)
            return
        self._ready.set_result(True)
        wall0, sim0 = time.perf_counter(), self.world.time_s
        meter = SpeedMeter()
        rendered_at: dict[tuple[str, str], tuple[int, float]] = {}
        while not self._stop.is_set():
            ran = self._run_commands()
            if self.replay is not None:
                self._advance_replay(ran)
                self._render_cameras(rendered_at)  # the cameras the recording has no frames of
                continue
            if ran or not self.running:
                wall0, sim0 = time.perf_counter(), self.world.time_s
            if self.running:
                if self.speed is None:
                    self._tick()
                else:
                    behind = (time.perf_counter() - wall0) * self.speed - (self.world.time_s - sim0)
                    if behind >= TICK_S:
                        for _ in range(min(int(behind / TICK_S), 5)):
                            if self._tick():
                                break
                        if behind > 0.25:  # fell far behind (slow machine): do not try to catch up
                            wall0, sim0 = time.perf_counter(), self.world.time_s
                    else:
                        self._wait((TICK_S - behind) / self.speed)
            else:
                self._wait(0.02)
            rtf, warning = meter.update(time.perf_counter(), self._ticks_run, self.running, self.speed,
                                        self.generation)
            if rtf is not None:
                self.rtf = rtf
            if warning:
                self.emit("warning", warning)
            self._render_cameras(rendered_at)
        self._close_world()
        self._close_network()

    # ------------------------------------------------------------ replay (server/replay.py)
    def _advance_replay(self, ran: bool) -> None:
        """One turn of the sim thread while a replay is open: the replay clock follows the wall clock
        times its speed, in whole 10 ms frames; at the end of the file it pauses."""
        p = self.replay
        now = time.perf_counter()
        if not p.playing:
            self._replay_wall = None
            p.show_watched(self)  # a camera or vision panel someone started watching while paused
            self._wait(0.02)
            return
        if ran or self._replay_wall is None:
            self._replay_wall, self._replay_t0 = now, p.t_ns
        target = p.clamp(self._replay_t0 + round((now - self._replay_wall) * p.speed * 1e9))
        from server.replay import TICK_NS

        target -= (target - p.start_ns) % TICK_NS if target < p.end_ns else 0
        if target != p.t_ns:
            p.apply(self, target)
            self._publish_frame()
        if target >= p.end_ns:
            p.playing = False
            self.emit("info", f"replay of {p.name}: the end of the recording ({p.end_s:.2f} s)")
        self._wait(0.01)

    def open_replay(self, player) -> dict[str, Any]:
        """Replace the live simulation by `player` (a server.replay.LogPlayer): load its scene, check the
        robots, put everything at the recording's start."""
        from runtime.config import ConfigError
        from server.replay import ReplayError

        def go(world):
            self.running = False
            was_replay = self.replay is not None
            if not was_replay:
                setup = self.game_setup or {}
                self._live_scene = setup.get("source") or self.scene_name  # a scene file's path, for one
                self._live_game = (setup.get("options"), setup.get("origin"))
            self.replay = None
            try:
                self._load(player.scene)  # a scene that cannot be loaded leaves the current game as it is
            except (ConfigError, FileNotFoundError, KeyError, ValueError) as err:
                if was_replay:
                    self._load(self._live_scene, *self._live_game)
                raise ReplayError(f"{player.name} was recorded on scene {player.scene!r}, which cannot be loaded "
                                  f"here ({str(err).splitlines()[0][:300]})") from None
            have = list(self.world.robot_ids)
            if sorted(have) != sorted(player.robots):
                self._load(self._live_scene, *self._live_game)
                raise ReplayError(f"{player.name} has robots {', '.join(player.robots)}, but scene {player.scene!r} "
                                  f"here has {', '.join(have)}: it was recorded on another version of the scene")
            self.replay = player
            self._replay_wall = None
            self.images = {}
            player.apply(self, player.start_ns, force=True)
            self._publish_frame()
            self.emit("info", f"replay: {player.name} opened ({player.start_s:.2f}-{player.end_s:.2f} s, scene "
                              f"{player.scene!r}); the live simulation is stopped until the replay is closed"
                      + (f"; {player.truncated}" if player.truncated else ""))
            return player.status(channels=True)
        return self.call(go, timeout_s=120, touches=False)

    def close_replay(self) -> None:
        """Back to the live simulation: the scene that was live before the replay, from its start."""
        def go(world):
            if self.replay is None:
                return
            name = self.replay.name
            self.replay = None
            self.running = False
            self._load(self._live_scene, *self._live_game)
            self.emit("info", f"replay of {name} closed: back to the live scene {self._live_scene!r}")
        self.call(go, timeout_s=120, touches=False)

    def replay_do(self, fn: Callable[[Any], Any]) -> Any:
        """Run fn(player) on the sim thread; ReplayError(409) when no replay is open."""
        from server.replay import ReplayError

        def go(world):
            if self.replay is None:
                raise ReplayError("no recording is open for replay (POST /api/replay/open)", 409)
            self._replay_wall = None  # the clock restarts from wherever fn leaves it
            out = fn(self.replay)
            return out
        return self.call(go, touches=False)

    def replay_seek(self, t_ns: int) -> None:
        def go(p):
            p.apply(self, t_ns)
            self._publish_frame()
        self.replay_do(go)

    def show_images(self, frames: dict[tuple[str, str], tuple[int, float, np.ndarray]]) -> None:
        """Camera frames from elsewhere than the renderer (a replay's logged ones): (robot, camera) ->
        (tick, time, YUYV) become the session's images, and the streams are told."""
        from sim.camera import yuyv_to_rgb

        images = dict(self.images)
        now = time.time()
        for key, (tick, time_s, yuyv) in frames.items():
            images[key] = CameraImage(key[0], key[1], tick, time_s, now, yuyv_to_rgb(yuyv), now, yuyv)
        self.images = images
        for key in frames:
            for listener in list(self.image_listeners):
                listener(key)

    def _no_replay(self, what: str) -> None:
        if self.replay is not None:
            from server.replay import ReplayActive

            raise ReplayActive(f"{what}: a recording ({self.replay.name}) is replayed in place of the live "
                               f"simulation; close the replay first (POST /api/replay/close)")

    # ------------------------------------------------------------ the GameController
    def _open_network(self) -> None:
        """The robots' UDP hub on the GameController port and, for the built-in GameController in protocol
        18, on the return port 3939 (the hub hands the return packets to the GameController). Builtin: a
        busy port falls back to a free one (said in the events; `hub.gc_port` / `hub.return_port` are the
        numbers the robots use); external: a busy port is an error (the GameController could not reach us)."""
        o = self.gc_options
        if o.mode == "none":
            return
        from runtime.gamecontroller.packets import RETURN_PORT
        from sim.network import PortInUse, UdpHub

        gc_port = o.port
        ret = RETURN_PORT[18] if o.mode == "builtin" and o.protocol == 18 else None
        for _ in range(3):
            try:
                self.hub = UdpHub(bind_host=o.bind, gc_port=gc_port, return_port=ret)
                break
            except PortInUse as err:
                if o.mode == "external":
                    raise GcPortBusy(f"UDP port {gc_port} on {o.bind} is already in use (another touchline serve "
                                     f"or GameController receiver?): stop it or choose another with --gc-port") from None
                if err.port == gc_port and gc_port != 0:
                    gc_port = 0
                elif ret and err.port == ret:
                    ret = 0
                else:
                    raise
        else:
            raise GcPortBusy(f"no free UDP ports on {o.bind} for the GameController")
        h = self.hub
        if h.gc_port != o.port:
            self._gc_notes.append(("warning", f"GameController port {o.port} on {o.bind} is busy (another touchline "
                                              f"serve?): the built-in GameController and the robots use UDP port "
                                              f"{h.gc_port} instead"))
        if ret is not None and h.return_port != RETURN_PORT[18]:
            self._gc_notes.append(("warning", f"GameController return port {RETURN_PORT[18]} on {o.bind} is busy "
                                              f"(another GameController or touchline serve?): the robots' return "
                                              f"packets go to UDP {h.return_port} instead"))
        if o.mode != "builtin":
            self._gc_notes.append(("info", f"GameController: external; the robots listen on UDP {o.bind}:"
                                           f"{h.gc_port} (start the GameController on this machine)"))

    def _close_network(self) -> None:
        if self.hub is not None:
            self.hub.close()
            self.hub = None

    def _game_event(self, ev: GameEvent) -> None:
        """The game's GameController messages go into the session's event log, as they always did."""
        if ev.kind == "gamecontroller":
            self.emit(ev.data.get("level", "info"), ev.message, robot=ev.robot)

    def gc_status(self) -> dict[str, Any]:
        """The GameController as the dashboard shows it (safe from any thread)."""
        o, hub, gc = self.gc_options, self.hub, self.gc
        if self.replay is not None:
            return {"mode": o.mode, "protocol": o.protocol if o.mode == "builtin" else None,
                    "port": hub.gc_port if hub is not None else None, "port_asked": o.port, "bind": o.bind,
                    "return_port": None, "game": gc.status(),
                    "message": f"replay of {self.replay.name}: the GameController as recorded (read-only)"}
        out = {"mode": o.mode, "protocol": o.protocol if o.mode == "builtin" else None,
               "port": hub.gc_port if hub is not None else None, "port_asked": o.port, "bind": o.bind,
               "return_port": None, "message": None, "game": None}
        if o.mode == "builtin" and gc is not None:
            out["return_port"] = gc.return_port
            out["game"] = gc.status()
        elif o.mode == "external":
            out["message"] = (f"an external GameController runs the game; the robots listen on UDP "
                              f"{o.bind}:{out['port']}")
        elif o.mode == "none":
            out["message"] = "no GameController (--gamecontroller none): the robots play on their chest buttons"
        return out

    def _wait(self, seconds: float) -> None:
        """Sleep until a command arrives or `seconds` pass."""
        try:
            fn, fut, touches = self._commands.get(timeout=max(seconds, 0.0))
        except queue.Empty:
            return
        self._run_one(fn, fut, touches)

    def _run_commands(self) -> bool:
        ran = False
        while True:
            try:
                fn, fut, touches = self._commands.get_nowait()
            except queue.Empty:
                return ran
            self._run_one(fn, fut, touches)
            ran = True

    def _run_one(self, fn: Callable[[], Any], fut: concurrent.futures.Future, touches: bool = True) -> None:
        if not fut.set_running_or_notify_cancel():
            return
        if touches:  # it may change the game: a timeline replay from the past is no longer the held future
            self.timeline.touched()
        try:
            fut.set_result(fn())
        except BaseException as err:  # noqa: BLE001 - handed to the caller
            fut.set_exception(err)

    def _load(self, scene: str, options: dict[str, Any] | None = None, origin: dict[str, Any] | None = None) -> None:
        """Load a scene; `options`: Game keywords (seed, opponent, halves, half_s, ready_s, half_time_s,
        perception, message_budget) for a game made as a batch task made it; `origin` says where from
        (a batch task): such a game runs its own flow (the referee starts it), as it did in its batch."""
        # check the new scene before dropping the old game, so a bad scene changes nothing; the shm
        # namespace is per game, so the old one must close first
        from sim.game import game_scene, parse_opponent
        from sim.scene import load_scene

        options = dict(options or {})
        config = load_scene(scene)  # raises ConfigError before we touch the running game
        kind, _ = parse_opponent(options.get("opponent", "ours"))  # a bad opponent raises here, too
        game_scene(config, opponent=kind, perception=options.get("perception"), seed=options.get("seed"))
        self._close_world()
        o = self.gc_options
        referee = self.referee_params if origin is None else self.referee_params.model_copy(update={"flow": "auto"})
        try:
            self.game = Game(config, self.shm_namespace, hub=self.hub, protocol=o.protocol,
                             gamecontroller=o.mode == "builtin", gc_params=self.gc_params,
                             on_event=self._game_event, network=self.hub is not None,
                             referee=referee, **options)
        except BaseException:
            if not options:
                raise
            # the old game is closed already: never leave the session without one
            self.game = None
            self._load(scene)
            raise
        world = self.game.world
        gcp = self.game.gc.params if self.game.gc is not None else self.gc_params
        self.game_setup = {"scene": world.scene.scene.name, "seed": world.scene.scene.seed,
                           "opponent": self.game.opponent, "halves": self.game.halves, "half_s": gcp.half_s,
                           "ready_s": gcp.ready_s, "perception": world.scene.scene.perception,
                           "message_budget": getattr(gcp, "message_budget", None), "referee_flow": referee.flow,
                           "options": options or None, "origin": origin, "source": scene}
        try:
            self.publisher = ShmPublisher(world, self.shm_namespace)
        except BaseException:
            self._close_world()
            raise
        if self.gc is not None:
            self._gc_notes.append(("info", f"GameController: built-in, protocol {o.protocol}, teams "
                                           f"{world.scene.teams.blue} (blue) and {world.scene.teams.red} (red), "
                                           f"packets at 2 Hz to UDP {self.hub.gc_port}, return packets on UDP "
                                           f"{self.gc.return_port}"))
        self.scene_name = world.scene.scene.name
        self.bodies = self._moving_bodies(world.model)
        self._faults_seen = 0
        self.generation += 1
        self.images = {}
        self._publish_frame()
        self.emit("info", f"scene {self.scene_name!r} loaded: {len(world.robot_ids)} robots")
        notes, self._gc_notes = self._gc_notes, []
        for level, message in notes:
            self.emit(level, message)
        for listener in list(self.scene_listeners):
            listener()

    def _close_world(self) -> None:
        self.recording.end("the game ended (a scene was loaded or the server stopped)")
        if self.publisher is not None:
            self.publisher.close()
            self.publisher = None
        if self.game is not None:
            self.game.close()  # GameController, software, world; the session's hub stays open
            self.game = None

    def _tick(self) -> bool:
        """One tick; True when something in it (an FSM breakpoint) paused the simulation at its end."""
        self.timeline.before_tick()  # from the past after a change: the old future is cut
        self.game.step(1)  # GameController, the robots' network, the robots, physics
        self._ticks_run += 1
        self._put_ball_back()
        self.timeline.after_tick()  # a snapshot every interval
        self._publish_frame()
        if len(self.world.faults) > self._faults_seen:
            for t, rid, err, tb in self.world.faults[self._faults_seen:]:
                self.emit("error", f"{rid} stopped: {err}", robot=rid, detail=tb, time_s=t)
            self._faults_seen = len(self.world.faults)
        if self._pause_request is None:
            return False
        message, robot = self._pause_request
        self._pause_request = None
        self.running = False
        self.emit("warning", message, robot=robot)
        return True

    def after_restore(self) -> None:
        """The game went back or forward in time (the timeline): show where it is now."""
        self.recording.end("the timeline jumped in time (a recording is one stretch of the game)")
        self._faults_seen = len(self.world.faults)
        self._publish_frame()

    def request_pause(self, message: str, robot: str | None = None) -> None:
        """Pause at the end of the current tick and say why (simulation thread, inside a tick: the FSM
        breakpoints); the first request of a tick wins."""
        if self._pause_request is None:
            self._pause_request = (message, robot)

    def _put_ball_back(self) -> None:
        """A ball whose centre left the carpet goes back onto the field, at rest (until a referee does it)."""
        out = self.settings.ball_out
        if not out.put_back:
            return
        w = self.world
        x, y, _ = w.ball_position()
        f = w.field.field
        to = put_back_point(float(x), float(y), f.length_m / 2, f.width_m / 2, f.border_m, out.inset_m)
        if to is None:
            return
        w.move_ball(*to)
        self.emit("info", f"the ball left the carpet at ({x:.2f}, {y:.2f}) m: put back at "
                          f"({to[0]:.2f}, {to[1]:.2f}) m, at rest")

    def _publish_frame(self) -> None:
        d = self.world.data
        frame = Frame(self.world.tick, self.world.time_s, time.time(), self.generation,
                      d.xpos[self.bodies].copy(), d.xmat[self.bodies].copy())
        self.frame = frame
        for listener in self.frame_listeners:
            listener(frame)

    def _render_cameras(self, rendered_at: dict[tuple[str, str], tuple[int, float]]) -> None:
        """Hand a copy of the state to the render thread for the cameras that are due."""
        demand = self.camera_demand
        if self.replay is not None:  # a replay shows the logged frames; the replayed world only where it has none
            demand = {k: hz for k, hz in demand.items() if not self.replay.has_frames(*k)}
        if not demand or self._render_busy.is_set():
            return
        now = time.perf_counter()
        w = self.world
        due = []
        for key, hz in demand.items():
            if key[0] not in w.robots:
                continue
            last_tick, last_wall = rendered_at.get(key, (-1, 0.0))
            if (last_tick == w.tick and key in self.images) or now - last_wall < 1.0 / hz:
                continue
            due.append(key)
            rendered_at[key] = (w.tick, now)
        if not due:
            return
        if self._snapshot is None or self._snapshot[0] != self.generation:
            self._snapshot = (self.generation, w.model, mujoco.MjData(w.model))
        mujoco.mj_copyData(self._snapshot[2], w.model, w.data)  # ~0.1 ms; physics goes on meanwhile
        f = self.frame
        tick_wall_s = f.wall_s if f is not None and f.tick == w.tick else time.time()
        self._render_job = (self.generation, w.tick, w.time_s, tick_wall_s, due,
                            {key: w.camera_ids[key] for key in due}, self._camera_sizes(w),
                            {key: w.camera_models[key] for key in due})
        self._render_busy.set()

    @staticmethod
    def _camera_sizes(w: World) -> dict[str, tuple[int, int]]:
        c = w.robot_config.cameras
        return {"top": (c.top_width, c.top_height), "bottom": (c.bottom_width, c.bottom_height)}

    def _render_main(self) -> None:
        """The render thread: its own EGL renderers (created and used only here), drawing the
        snapshot the simulation thread copied, so a camera frame costs the physics ~0.1 ms, not ~10 ms."""
        from sim.camera import Renderers, yuyv_to_rgb

        renderers: Renderers | None = None
        model = None
        while not self._stop.is_set():
            if not self._render_busy.wait(timeout=0.1):
                continue
            generation, tick, time_s, tick_wall_s, due, camera_ids, sizes, models = self._render_job
            gen, snap_model, snap = self._snapshot
            try:
                if snap_model is not model:
                    if renderers is not None:
                        renderers.close()
                    renderers, model = Renderers(snap_model), snap_model
                images = dict(self.images)
                for key in due:
                    w_px, h_px = sizes[key[1]]
                    yuyv = models[key].capture(renderers.render(snap, camera_ids[key], w_px, h_px), tick)
                    images[key] = CameraImage(key[0], key[1], tick, time_s, time.time(), yuyv_to_rgb(yuyv),
                                              tick_wall_s, yuyv)
                if generation == self.generation:
                    self.images = images
                    for key in due:
                        for listener in list(self.image_listeners):
                            listener(key)
            except Exception as err:  # noqa: BLE001 - a rendering problem must not stop the simulation
                self.emit("error", f"camera rendering failed: {err}")
                self.camera_demand = {}
            finally:
                self._render_busy.clear()
        if renderers is not None:
            renderers.close()

    # ------------------------------------------------------------ caller-side
    def call(self, fn: Callable[[World], Any], timeout_s: float = 60.0, touches: bool = True) -> Any:
        """Run `fn(world)` on the simulation thread between two ticks and return its result.
        `touches=False` says it changes nothing in the game (a read; play, pause, speed, the
        timeline's own moves): the timeline then keeps its held future (server/timeline.py)."""
        if self._stop.is_set() or not self._thread.is_alive():
            raise RuntimeError("the simulation thread has stopped")
        if touches:  # it may change the game: not while the world shows a recording
            self._no_replay("the simulation cannot be changed now")
        fut: concurrent.futures.Future = concurrent.futures.Future()
        self._commands.put((lambda: fn(self.world), fut, touches))
        return fut.result(timeout=timeout_s)

    def emit(self, level: str, message: str, robot: str | None = None, detail: str | None = None,
             time_s: float | None = None) -> Event:
        t = time_s if time_s is not None else (self.world.time_s if self.world is not None else 0.0)
        ev = Event(level, message, t, time.time(), robot, detail)
        self.events.append(ev)
        for listener in list(self.event_listeners):
            try:
                listener(ev)
            except Exception:  # noqa: BLE001 - a listener must not break the emitter
                traceback.print_exc()
        return ev

    # commands (all run on the simulation thread)
    def play(self) -> None:
        self._no_replay("play")

        def go(world):
            self.running = True
        self.call(go, touches=False)

    def pause(self) -> int:
        def stop(world):
            self.running = False
            return world.tick
        return self.call(stop, touches=False)

    def step(self, ticks: int = 1) -> int:
        """Pause and advance exactly `ticks` 10 ms ticks; returns the tick reached."""
        self._no_replay("step")

        def run(world):
            self.running = False
            for _ in range(ticks):
                if self._tick():  # a breakpoint stops a step of many ticks too
                    break
            return world.tick
        return self.call(run, timeout_s=600, touches=False)

    def set_speed(self, factor: float | None) -> None:
        def go(world):
            self.speed = factor
        self.call(go, touches=False)

    def reset(self) -> None:
        def go(world):
            self.recording.end("the game ended (the scene was reset)")
            if self.gc is not None:
                self.gc.reset()  # first: it puts penalised robots back, then the world puts everyone at the start
            world.reset()
            world.faults.clear()
            self._faults_seen = 0
            self._publish_frame()
            self.emit("info", "scene reset")
            for listener in list(self.scene_listeners):
                listener()
        self.call(go)

    def load_scene(self, name: str) -> None:
        self._no_replay(f"load scene {name!r}")

        def go(world):
            self._load(name)
        self.call(go, timeout_s=120)

    def load_game(self, scene: str, options: dict[str, Any], origin: dict[str, Any] | None = None) -> None:
        """Load `scene` as a game with these Game options (a batch task's seed and parameters)."""
        self._no_replay(f"open a game on scene {scene!r}")

        def go(world):
            self.running = False
            self._load(scene, options, origin)
        self.call(go, timeout_s=120)

    def status(self) -> dict[str, Any]:
        f = self.frame
        return {"scene": self.scene_name, "running": self.running, "speed": self.speed,
                "tick": f.tick if f else 0, "sim_time_s": round(f.time_s, 6) if f else 0.0,
                "real_time_factor": self.rtf, "generation": self.generation,
                "robots": list(self.world.robot_ids) if self.world else [],
                "shm_namespace": self.shm_namespace,
                "recording": self.recording.recorder.path.name if self.recording.active else None,
                "replay": None if self.replay is None else {"file": self.replay.name, "t_s": self.replay.t_s,
                                                            "playing": self.replay.playing}}

    def close(self) -> None:
        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join(timeout=30)
        self._render_thread.join(timeout=30)
        self.frame_listeners.clear()
        self.event_listeners.clear()


class _LoggedGameController:
    """What the panels read of the GameController (`status()`, `return_port`) during a replay: the
    logged /game/gamecontroller status at the replay's time (the live one's, if the log has none)."""

    def __init__(self, player, live):
        self._player, self._live = player, live
        self.return_port = None

    def status(self) -> dict[str, Any] | None:
        logged = self._player.gamecontroller()
        if logged is not None:
            return logged
        return self._live.status() if self._live is not None else None
