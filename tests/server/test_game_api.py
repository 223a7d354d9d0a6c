"""GET /api/game and the websocket channel `game` through a real `touchline serve` (its own process): the
OpenAPI model, a goal through the GameController API in the next message, and nothing resent while
nothing changes (the simulation paused)."""
from __future__ import annotations

import asyncio
import json

import pytest
import websockets

from tests.server.live import Serve, run_async
from tests.server.test_gamecontroller_api import call


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    s = Serve(tmp_path_factory.mktemp("game"), scene="default", args=("--gc-port", "0"))
    yield s
    s.stop()


def test_rest_view_and_its_openapi_model(served):
    code, g = call(served, "GET", "/api/game?events=5")
    assert code == 200
    assert g["scoreboard"]["source"] == "gamecontroller" and g["scoreboard"]["state"] == "initial"
    assert [r["id"] for r in g["robots"]] == sorted(r["id"] for r in g["robots"]) and len(g["events"]) <= 5
    assert g["team_play"] is False and all(r["team_view"] is None for r in g["robots"])
    code, err = call(served, "GET", "/api/game?events=100000")
    assert code == 422 and "events" in json.dumps(err)
    _, spec = call(served, "GET", "/openapi.json")
    assert "GameState" in spec["components"]["schemas"] and "/api/game" in spec["paths"]


def test_the_channel_sends_changes_only_and_a_goal_arrives(served):
    call(served, "POST", "/api/sim/pause")
    for state in ("ready", "set", "playing"):
        call(served, "POST", "/api/gamecontroller/state", {"state": state})

    async def session():
        async with websockets.connect(served.url.replace("http", "ws") + "/ws") as ws:
            await ws.send(json.dumps({"op": "subscribe", "channel": "game", "rate_hz": 20}))

            async def next_of(types):
                while True:
                    msg = json.loads(await asyncio.wait_for(ws.recv(), 30))
                    if msg.get("type") in types:
                        return msg
            first = await next_of({"game"})
            # paused: nothing changes, so nothing is resent; the pong is the next message
            await asyncio.sleep(0.6)  # 12 periods at 20 Hz
            await ws.send(json.dumps({"op": "ping", "id": 1}))
            after = await next_of({"game", "pong"})
            await asyncio.get_running_loop().run_in_executor(
                None, lambda: call(served, "POST", "/api/gamecontroller/goal", {"team": "red"}))
            scored = await next_of({"game"})
            return first, after, scored
    first, after, scored = run_async(session())
    assert first["channel"] == "game" and first["scoreboard"]["state"] == "playing"
    assert after["type"] == "pong"
    assert [t["score"] for t in scored["scoreboard"]["teams"]] == [0, 1]
    assert scored["events"][-1]["kind"] == "goal" and scored["events"][-1]["team"] == "red"
