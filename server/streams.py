"""Streams to the browser: one websocket per tab, channels subscribed by name, latest-wins.

Client -> server (JSON text):
    {"op": "subscribe", "channel": "shm/blue1/dcm.sensor", "rate_hz": 10}
    {"op": "unsubscribe", "channel": "shm/blue1/dcm.sensor"}
    {"op": "ping", "id": 7}
Server -> client:
    JSON text {"channel": ..., "type": ..., ...} for status, shm, events, replies and errors;
    binary    [u32 LE header length][header JSON][payload] for camera JPEGs and the 3D scene
              (payload = meshcat msgpack commands, each prefixed by its u32 LE length).
    `wall_s` (time.time()) is when the tick finished for status, shm and scene3d messages, and
    when rendering finished for camera images, whose `tick_wall_s` is when the rendered tick did.

Channels: `status`, `events`, `scene3d`, `gamecontroller` (the GameController's status, as
GET /api/gamecontroller), `shm/<robot>/<module.table>`, `camera/<robot>/<top|bottom>`,
`field` and `field/<robot>` (the 2D field view: every robot's true pose, estimate, ball estimate and
percepts; with a robot, also its particles and filter status; message format in server/field_view.py),
`fsm/<robot>` (its behaviour machines: current states, time in state and in each state, the last
transitions with their sequence numbers, breakpoints and the last hit; server/fsm_debug.py),
`vision/<robot>/<top|bottom|any>` (binary: each new frame its vision processed on that camera, with
its labels, percepts and rejected candidates; server/vision_debug.py; frames are kept only while watched),
`game` (the game viewer: scoreboard, roles, team-mate views, events, as GET /api/game; sent only
when it changed; server/game_view.py).
Each client has one slot per channel: a new message replaces an unsent one, so a slow tab only
sees fewer frames, and the simulation thread never waits for anyone.

Limits (what one client can make the server hold, whatever it sends): a message from the client is
at most 64 KiB (server.security.MAX_WS_MESSAGE_BYTES; uvicorn closes the connection with 1009 beyond),
at most MAX_SUBSCRIPTIONS channels per client, at most MAX_QUEUED_REPLIES unsent replies (the oldest
are dropped: a client that sends without reading holds no more), EVENT_BACKLOG unsent events.
Anything not understood gets an error reply and the connection stays open.
"""
from __future__ import annotations

import asyncio
import collections
import io
import json
import time
from typing import TYPE_CHECKING, Any

from server import scene3d
from server.field_view import FieldFeed
from server.game_view import GameView
from server.shm_view import NotFound, ShmView

if TYPE_CHECKING:
    from fastapi import WebSocket

    from server.session import Event, Session

RATES_HZ = {"status": (10.0, 1.0, 30.0), "gamecontroller": (5.0, 1.0, 30.0), "scene3d": (30.0, 1.0, 60.0),
            "shm": (10.0, 0.5, 100.0), "camera": (10.0, 0.5, 30.0), "field": (30.0, 1.0, 60.0),
            "fsm": (10.0, 1.0, 30.0)}  # default, min, max
RATES_HZ["game"] = (5.0, 1.0, 30.0)
RATES_HZ["vision"] = (5.0, 0.5, 30.0)
EVENT_BACKLOG = 50
MAX_SUBSCRIPTIONS = 64
MAX_QUEUED_REPLIES = 32
JPEG_QUALITY = 80


class ProtocolError(ValueError):
    pass


def binary_frame(header: dict[str, Any], payload: bytes) -> bytes:
    h = json.dumps(header, separators=(",", ":")).encode()
    return len(h).to_bytes(4, "little") + h + payload


def encode_jpeg(rgb) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(rgb).save(buf, format="JPEG", quality=JPEG_QUALITY)
    return buf.getvalue()


class Hub:
    """All connected clients of one server, and what they need from the session."""

    def __init__(self, session: "Session", loop: asyncio.AbstractEventLoop):
        self.session = session
        self.loop = loop
        self.shm = ShmView(session.shm_namespace)
        self.field = FieldFeed(session, self.shm)
        self.game = GameView(session, self.shm)
        self.clients: set[Client] = set()
        self._jpeg_cache: dict[tuple[str, str], tuple[int, bytes]] = {}
        self._geometry: tuple[int, bytes] | None = None
        self._shm_cache: dict[tuple[str, str], tuple[tuple[int, int], str]] = {}
        self._frame_pack: tuple[tuple[int, int], scene3d.FramePack] | None = None
        self._image_ready: dict[tuple[str, str], asyncio.Event] = {}
        session.event_listeners.append(self._on_event)
        session.image_listeners.append(self._on_image)

    def _on_image(self, key: tuple[str, str]) -> None:  # render thread
        try:
            self.loop.call_soon_threadsafe(self._wake_image, key)
        except RuntimeError:
            pass

    def _wake_image(self, key: tuple[str, str]) -> None:
        ev = self._image_ready.pop(key, None)
        if ev is not None:
            ev.set()

    async def wait_image(self, key: tuple[str, str], timeout_s: float) -> None:
        """Until the render thread delivers a new image for `key` (or the timeout)."""
        ev = self._image_ready.setdefault(key, asyncio.Event())
        try:
            await asyncio.wait_for(ev.wait(), timeout_s)
        except asyncio.TimeoutError:
            pass

    def _on_event(self, ev: "Event") -> None:  # any thread
        try:
            self.loop.call_soon_threadsafe(self._broadcast_event, ev)
        except RuntimeError:
            pass  # loop closed: server shutting down

    def _broadcast_event(self, ev: "Event") -> None:
        for c in self.clients:
            c.push_event(ev)

    def update_camera_demand(self) -> None:
        demand: dict[tuple[str, str], float] = {}
        for c in self.clients:
            for sub in c.subs.values():
                if sub.kind == "camera":
                    demand[sub.key] = max(demand.get(sub.key, 0.0), sub.rate_hz)
        self.session.camera_demand = demand

    async def jpeg(self, key: tuple[str, str], image) -> bytes:
        cached = self._jpeg_cache.get(key)
        if cached and cached[0] == image.tick and cached[1]:
            return cached[1]
        data = await self.loop.run_in_executor(None, encode_jpeg, image.rgb)
        self._jpeg_cache[key] = (image.tick, data)
        return data

    def shm_message(self, key: tuple[str, str], frame) -> str:
        """The shm message (JSON text) of a table at this frame, read and encoded once for every client."""
        stamp = (frame.generation, frame.tick)
        cached = self._shm_cache.get(key)
        if cached is not None and cached[0] == stamp:
            return cached[1]
        try:
            body = self.shm.read(*key)
        except NotFound as err:
            body = {"type": "error", "message": str(err)}
        msg = {"channel": f"shm/{key[0]}/{key[1]}", "type": "shm", "tick": frame.tick, "sim_time_s": frame.time_s,
               "wall_s": frame.wall_s, **body}
        text = json.dumps(msg, separators=(",", ":"))
        self._shm_cache[key] = (stamp, text)
        return text

    def frame_pack(self, frame, paths: list[str]) -> scene3d.FramePack:
        # by identity: a robot or the ball placed while paused is a new Frame of the same tick
        if self._frame_pack is None or self._frame_pack[0] is not frame:
            self._frame_pack = (frame, scene3d.FramePack(paths, frame.tick, frame.xpos, frame.xmat))
        return self._frame_pack[1]

    async def geometry(self) -> tuple[int, bytes]:
        """The current scene's set_object commands (built once per scene generation)."""
        gen = self.session.generation
        if self._geometry is None or self._geometry[0] != gen:
            model = self.session.world.model
            cmds = await self.loop.run_in_executor(None, scene3d.geometry_commands, model)
            self._geometry = (gen, scene3d.batch(cmds))
        return self._geometry

    def close(self) -> None:
        if self._on_event in self.session.event_listeners:
            self.session.event_listeners.remove(self._on_event)
        if self._on_image in self.session.image_listeners:
            self.session.image_listeners.remove(self._on_image)
        self.shm.close()


class Subscription:
    def __init__(self, client: "Client", channel: str, rate_hz: float | None):
        self.client = client
        self.channel = channel
        parts = channel.split("/")
        self.kind = parts[0]
        self.key: Any = None
        session = client.hub.session
        if self.kind in ("status", "events", "scene3d", "gamecontroller", "game") and len(parts) == 1:
            pass
        elif self.kind == "shm" and len(parts) == 3:
            self.key = (parts[1], parts[2])
            client.hub.shm.reader(*self.key)  # NotFound -> error reply
        elif self.kind == "field" and len(parts) <= 2:
            if len(parts) == 2:
                client.hub.field.check_robot(parts[1])  # NotFound -> error reply
                self.key = parts[1]
        elif self.kind == "fsm" and len(parts) == 2:
            if parts[1] not in session.world.robots:
                raise NotFound(f"unknown robot {parts[1]!r}; robots: {', '.join(session.world.robot_ids)}")
            self.key = parts[1]
        elif self.kind == "vision" and len(parts) == 3:
            session.vision_debug.check(parts[1], parts[2])  # VisionNotFound (a LookupError) -> error reply
            self.key = (parts[1], parts[2])
        elif self.kind == "camera" and len(parts) == 3:
            if parts[1] not in session.world.robots:
                raise NotFound(f"unknown robot {parts[1]!r}; robots: {', '.join(session.world.robot_ids)}")
            if parts[2] not in ("top", "bottom"):
                raise NotFound(f"unknown camera {parts[2]!r}; cameras: top, bottom")
            self.key = (parts[1], parts[2])
        else:
            raise NotFound(f"unknown channel {channel!r}; channels: status, events, scene3d, gamecontroller, "
                           f"shm/<robot>/<module.table>, camera/<robot>/<top|bottom>, field, field/<robot>, "
                           f"fsm/<robot>, game, vision/<robot>/<top|bottom|any>")
        default, lo, hi = RATES_HZ.get(self.kind, (1.0, 1.0, 1.0))
        if rate_hz is None:
            rate_hz = default
        if not isinstance(rate_hz, (int, float)) or not lo <= rate_hz <= hi:
            raise ProtocolError(f"rate_hz for {self.kind} channels must be a number from {lo} to {hi}, got {rate_hz!r}")
        self.rate_hz = float(rate_hz)
        self.task: asyncio.Task | None = None

    def start(self) -> None:
        if self.kind == "fsm":
            self.client.hub.session.fsm_debug.watch(self.key, +1)
        if self.kind == "vision":
            self.client.hub.session.vision_debug.watch(self.key[0], +1)
        if self.kind != "events":
            self.task = asyncio.ensure_future(self._run())
        else:
            for ev in list(self.client.hub.session.events)[-EVENT_BACKLOG:]:
                self.client.push_event(ev)

    def stop(self) -> None:
        if self.task is not None:
            self.task.cancel()
            if self.kind == "fsm":
                self.client.hub.session.fsm_debug.watch(self.key, -1)
            if self.kind == "vision":
                self.client.hub.session.vision_debug.watch(self.key[0], -1)

    async def _run(self) -> None:
        hub, client = self.client.hub, self.client
        session = hub.session
        period = 1.0 / self.rate_hz
        last_tick, last_gen = None, None
        last_frame = None
        poses = None
        last_snap: Any = None  # fsm: the snapshot sent last
        try:
            while True:
                t0 = time.perf_counter()
                frame = session.frame
                if frame is None:
                    await asyncio.sleep(period)
                    continue
                if self.kind == "status":
                    client.offer(self.channel, {"channel": "status", "type": "status", "wall_s": frame.wall_s,
                                                **session.status()})
                elif self.kind == "gamecontroller":
                    client.offer(self.channel, {"channel": "gamecontroller", "type": "gamecontroller",
                                                "wall_s": frame.wall_s, **session.gc_status()})
                elif self.kind == "game":
                    state = hub.game.state()
                    text = json.dumps(state, separators=(",", ":"), allow_nan=False) if state is not None else None
                    if text is not None and text != last_snap:  # only when something changed
                        last_snap = text
                        client.offer(self.channel, '{"channel":"game","type":"game",' + text[1:])
                elif self.kind == "shm":
                    if frame.tick != last_tick or frame.generation != last_gen:
                        client.offer(self.channel, hub.shm_message(self.key, frame))
                        last_tick, last_gen = frame.tick, frame.generation
                elif self.kind == "field":
                    if frame is not last_frame:  # every new frame, also a placement while paused
                        text = hub.field.message(frame, self.key)
                        if text is not None:  # None: the scene is being replaced; the next frame is the new one
                            client.offer(self.channel, text)
                            last_frame = frame
                elif self.kind == "fsm":
                    snap = session.fsm_debug.take(self.key)
                    behind = snap is None or (snap["tick"], snap["generation"]) != (frame.tick, frame.generation)
                    if behind and frame is last_frame:
                        # built at the stream's rate by the ticks; the simulation stands still (paused) and the
                        # last one is older than its frame (a new viewer, the last ticks before the pause): now
                        snap = await hub.loop.run_in_executor(
                            None, lambda: session.call(lambda w: session.fsm_debug.refresh(self.key)))
                    last_frame = frame
                    if snap is not None and snap is not last_snap:
                        last_snap = snap
                        client.offer(self.channel, json.dumps({"channel": self.channel, "type": "fsm",
                                                               "wall_s": frame.wall_s, **snap},
                                                              separators=(",", ":"), allow_nan=False))
                elif self.kind == "camera":
                    image = session.images.get(self.key)
                    if image is not None and (image.tick, frame.generation) != (last_tick, last_gen):
                        last_tick, last_gen = image.tick, frame.generation
                        jpeg = await hub.jpeg(self.key, image)
                        client.offer(self.channel, binary_frame(
                            {"channel": self.channel, "type": "jpeg", "tick": image.tick,
                             "sim_time_s": image.time_s, "wall_s": image.wall_s, "tick_wall_s": image.tick_wall_s,
                             "width": int(image.rgb.shape[1]), "height": int(image.rgb.shape[0])}, jpeg))
                elif self.kind == "vision":
                    rec = session.vision_debug.latest(*self.key)
                    if rec is not None and (rec.seq, frame.generation) != (last_tick, last_gen):
                        last_tick, last_gen = rec.seq, frame.generation
                        client.offer(self.channel, await hub.loop.run_in_executor(None, rec.message, self.channel))
                elif self.kind == "scene3d":
                    if frame.generation != last_gen:
                        gen, geometry = await hub.geometry()
                        poses = scene3d.Poses(session.world.model, session.bodies)
                        client.offer("scene3d/geometry", binary_frame(
                            {"channel": "scene3d", "type": "meshcat", "full": True, "generation": gen,
                             "tick": frame.tick, "sim_time_s": frame.time_s, "wall_s": frame.wall_s}, geometry))
                        last_gen, last_frame = gen, None
                    if frame is not last_frame and frame.generation == last_gen:  # also placed while paused
                        cmds = poses.select(hub.frame_pack(frame, poses.paths))
                        last_frame = frame
                        if cmds:
                            client.offer(self.channel, binary_frame(
                                {"channel": "scene3d", "type": "meshcat", "full": False, "generation": last_gen,
                                 "tick": frame.tick, "sim_time_s": frame.time_s, "wall_s": frame.wall_s},
                                scene3d.batch(cmds)))
                if self.kind == "camera":
                    # cameras are rate-limited where they are rendered: send each image as it arrives
                    await hub.wait_image(self.key, 0.5)
                else:
                    await asyncio.sleep(max(0.0, period - (time.perf_counter() - t0)))
        except asyncio.CancelledError:
            raise
        except Exception as err:  # noqa: BLE001 - one broken channel must not kill the connection
            client.offer(f"error/{self.channel}", {"type": "error", "channel": self.channel,
                                                   "message": f"channel {self.channel} stopped: {err}"})


class Client:
    """One browser tab: its subscriptions and its per-channel latest-wins outbox."""

    def __init__(self, hub: Hub, ws: "WebSocket"):
        self.hub = hub
        self.ws = ws
        self.subs: dict[str, Subscription] = {}
        self._outbox: dict[str, Any] = {}
        self._events: list[dict] = []
        self._replies: collections.deque[str] = collections.deque()
        self._wake = asyncio.Event()
        self.sent = 0
        self.replaced = 0

    def offer(self, slot: str, message: Any) -> None:
        if slot in self._outbox:
            self.replaced += 1
        self._outbox[slot] = message
        self._wake.set()

    def push_event(self, ev: "Event") -> None:
        if "events" not in self.subs:
            return
        self._events.append({"channel": "events", "type": "event", **ev.to_dict()})
        del self._events[:-EVENT_BACKLOG]  # a tab that cannot keep up loses the oldest events
        self._wake.set()

    async def sender(self) -> None:
        while True:
            await self._wake.wait()
            self._wake.clear()
            events, self._events = self._events, []
            outbox, self._outbox = self._outbox, {}
            # geometry before transforms: a set_transform on a path that does not exist yet is lost
            ordered = sorted(outbox.items(), key=lambda kv: kv[0] != "scene3d/geometry")
            for msg in events + [m for _, m in ordered]:
                if isinstance(msg, bytes):
                    await self.ws.send_bytes(msg)
                elif isinstance(msg, str):
                    await self.ws.send_text(msg)
                else:
                    await self.ws.send_text(json.dumps(msg, separators=(",", ":")))
                self.sent += 1

    def reply(self, msg: dict) -> None:
        slot = f"reply/{time.perf_counter_ns()}"
        self._replies.append(slot)
        while len(self._replies) > MAX_QUEUED_REPLIES:  # a client that never reads: drop the oldest
            if self._outbox.pop(self._replies.popleft(), None) is not None:
                self.replaced += 1
        self.offer(slot, msg)

    def handle(self, text: str) -> None:
        try:
            msg = json.loads(text)
        except (ValueError, TypeError, RecursionError):  # broken JSON, bad UTF-8, absurd nesting
            self.reply({"type": "error", "message": f"not JSON: {str(text)[:80]!r}; send e.g. "
                                                     '{"op": "subscribe", "channel": "status"}'})
            return
        if not isinstance(msg, dict) or not isinstance(msg.get("op"), str):
            self.reply({"type": "error", "message": "a message must be a JSON object with an \"op\": "
                                                     "subscribe, unsubscribe or ping"})
            return
        op = msg["op"]
        try:
            if op == "subscribe":
                channel = msg.get("channel")
                if not isinstance(channel, str):
                    raise ProtocolError("subscribe needs a \"channel\" string")
                if channel not in self.subs and len(self.subs) >= MAX_SUBSCRIPTIONS:
                    raise ProtocolError(f"at most {MAX_SUBSCRIPTIONS} subscriptions per connection; unsubscribe first")
                sub = Subscription(self, channel, msg.get("rate_hz"))
                old = self.subs.pop(channel, None)
                if old:
                    old.stop()
                self.subs[channel] = sub
                sub.start()
                if sub.kind == "camera":
                    self.hub.update_camera_demand()
                self.reply({"type": "subscribed", "channel": channel, "rate_hz": sub.rate_hz})
            elif op == "unsubscribe":
                channel = msg.get("channel")
                sub = self.subs.pop(channel, None) if isinstance(channel, str) else None
                if sub is None:
                    raise ProtocolError(f"not subscribed to {channel!r}")
                sub.stop()
                self._outbox.pop(channel, None)
                if sub.kind == "camera":
                    self.hub.update_camera_demand()
                self.reply({"type": "unsubscribed", "channel": channel})
            elif op == "ping":
                self.reply({"type": "pong", "id": msg.get("id"), "wall_s": time.time()})
            else:
                raise ProtocolError(f"unknown op {op!r}; ops: subscribe, unsubscribe, ping")
        except (ProtocolError, NotFound, LookupError) as err:
            self.reply({"type": "error", "op": op, "channel": msg.get("channel"), "message": str(err)})

    def close(self) -> None:
        for sub in self.subs.values():
            sub.stop()
        had_camera = any(s.kind == "camera" for s in self.subs.values())
        self.subs.clear()
        if had_camera:
            self.hub.update_camera_demand()
