"""/api/health: is the server well, and what does it hold (for monitoring, the soak and the leak tests)."""
from __future__ import annotations

import asyncio
import os
import threading

from fastapi import APIRouter, Request
from pydantic import BaseModel, Field

router = APIRouter(prefix="/api/health", tags=["health"])


class Health(BaseModel):
    ok: bool = Field(description="the simulation thread is alive")
    clients: int = Field(description="connected websocket clients (tabs)")
    subscriptions: int = Field(description="their channels in all")
    tasks: int = Field(description="asyncio tasks of the server's event loop")
    threads: int = Field(description="threads of the server process")
    fds: int = Field(description="open file descriptors of the server process")
    rss_kb: int = Field(description="resident memory of the server process", json_schema_extra={"unit": "kB"})


def process_stats() -> dict[str, int]:
    rss = 0
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    rss = int(line.split()[1])
        fds = len(os.listdir("/proc/self/fd"))
    except OSError:  # not Linux
        fds = -1
    return {"threads": threading.active_count(), "fds": fds, "rss_kb": rss}


@router.get("", response_model=Health, summary="Simulation alive, websocket clients, tasks, threads, fds, memory")
async def health(request: Request):
    hub = request.app.state.hub
    session = request.app.state.session
    thread = getattr(session, "_thread", None)
    return {"ok": thread.is_alive() if isinstance(thread, threading.Thread) else True,
            "clients": len(hub.clients), "subscriptions": sum(len(c.subs) for c in hub.clients),
            "tasks": len(asyncio.all_tasks()), **process_stats()}
