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

This is sim code, not robot software: it reads and writes no blackboard table.
"""
from __future__ import annotations

import dataclasses
import socket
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


class Game:
    def __init__(self, scene: str | Path | SceneConfig = "game", namespace: str | None = None, *,
                 protocol: int = 18, hub: UdpHub | None = None, gamecontroller: bool = True,
                 gc_params=None, on_event: Callable[[GameEvent], None] | None = None):
        """`hub`: an existing UdpHub to use (the dashboard keeps one for its whole session: the ports
        stay the same across scene loads); without one the game opens its own on free ports
        (so many headless games can run side by side) and closes it at the end."""
        from sim.gamecontroller import BuiltinGameController

        config = scene if isinstance(scene, SceneConfig) else load_scene(scene)
        self.events: list[GameEvent] = []
        self.event_listeners: list[Callable[[GameEvent], None]] = [on_event] if on_event else []
        self.protocol = protocol
        self._own_hub = hub is None
        self.hub: UdpHub | None = None
        self.world: World | None = None
        self.software: InstalledSoftware | None = None
        self.gc: BuiltinGameController | None = None
        self._tx: socket.socket | None = None
        try:
            self.hub = hub if hub is not None else UdpHub(
                gc_port=0, return_port=0 if protocol == 18 else None)
            self.world = World(config)
            teams = {"blue": self.world.scene.teams.blue, "red": self.world.scene.teams.red}
            self.teams = teams
            self.software = install_software(self.world, namespace, network=self.hub, teams=teams)
            if gamecontroller:
                self._tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                self.gc = BuiltinGameController(
                    teams=teams, protocol=protocol, send=self._gc_send, world=self.world, params=gc_params,
                    on_event=self._gc_event,
                    return_port=self.hub.return_port if protocol == 18 else self.hub.gc_port,
                    listen_returns=False)
                self.hub.on_return.append(self._gc_return)
            self.world.before_tick.insert(0, self._before_tick)
        except BaseException:
            self.close()
            raise

    # ---- the GameController on the wire -----------------------------------------------------------
    def _gc_send(self, data: bytes) -> None:
        host = "127.0.0.1" if self.hub.bind_host in ("0.0.0.0", "") else self.hub.bind_host
        self._tx.sendto(data, (host, self.hub.gc_port))
        self.hub.expect(1)  # the hub waits for it in this tick's poll: a seeded game is the same every run

    def _gc_return(self, data: bytes, address) -> None:
        if self.gc is not None:
            self.gc.on_return(data, address)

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

    # ---- snapshots (the timeline) -----------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        """Everything needed to continue exactly from now (world, every robot's software, the
        GameController, the network's queued datagrams, the events so far)."""
        raise NotImplementedError("Game.snapshot: the timeline (issue #16 item 6) fills this in")

    def restore(self, snap: dict[str, Any]) -> None:
        """Back (or forward) to a snapshot of this game; refuses one of another scene (SceneMismatch)."""
        raise NotImplementedError("Game.restore: the timeline (issue #16 item 6) fills this in")

    # ---- the end ----------------------------------------------------------------------------------
    def close(self) -> None:
        if self.gc is not None:
            self.gc.close()
            self.gc = None
        if self.hub is not None and self._gc_return in self.hub.on_return:
            self.hub.on_return.remove(self._gc_return)
        if self._tx is not None:
            self._tx.close()
            self._tx = None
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
