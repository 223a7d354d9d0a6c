"""/ws: the one websocket of a tab (protocol in server/streams.py)."""
from __future__ import annotations

import asyncio
import contextlib

from fastapi import APIRouter, WebSocket, WebSocketDisconnect

from server.streams import Client

router = APIRouter(tags=["stream"])


@router.websocket("/ws")
async def stream(ws: WebSocket):
    await ws.accept()
    hub = ws.app.state.hub
    client = Client(hub, ws)
    hub.clients.add(client)
    sender = asyncio.ensure_future(client.sender())
    try:
        while True:  # receiving also tells us promptly when the tab goes away
            msg = await ws.receive()
            if msg["type"] == "websocket.disconnect":
                break
            if msg.get("text") is not None:
                try:
                    client.handle(msg["text"])
                except Exception as err:  # noqa: BLE001 - whatever a client sends, the connection survives
                    client.reply({"type": "error", "message": f"message not understood: {type(err).__name__}"})
            else:
                client.reply({"type": "error", "message": "binary messages are not understood; send JSON text"})
            if sender.done():
                break
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        hub.clients.discard(client)
        client.close()
        sender.cancel()
        with contextlib.suppress(BaseException):
            await sender
