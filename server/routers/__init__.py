"""One router per resource. `ROUTERS` is what the app mounts: add a module here for a new resource."""
from server.routers import (ball, cameras, events, field, fsm, gamecontroller, health, keyframes, limits, robots,
                            scenes, shm, sim, stream, walk)
from server.routers import timeline
from server.routers import game

ROUTERS = [sim.router, scenes.router, robots.router, ball.router, cameras.router, shm.router, events.router,
           stream.router, keyframes.router, walk.router, limits.router, health.router, field.router,
           gamecontroller.router, fsm.router]
ROUTERS.append(timeline.router)
ROUTERS.append(game.router)  # the game viewer (server/game_view.py)

from server.routers import colortables, vision  # noqa: E402 - issue 13: vision frames and the colortable tool

ROUTERS += [vision.router, colortables.router]

from server.routers import record  # noqa: E402 - issue 18: the record button

ROUTERS.append(record.router)

from server.routers import replay  # noqa: E402 - issue 18: recordings replayed in the dashboard

ROUTERS.append(replay.router)

from server.routers import batches  # noqa: E402 - issue 19: the Batches panel

ROUTERS.append(batches.router)
