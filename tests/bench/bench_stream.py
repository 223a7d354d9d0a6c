"""Streaming to browsers: tick-to-client latency, frames delivered and the simulation's speed
with 0, 1 and 8 websocket clients, each subscribed to state (shm dcm.sensor at 30 Hz + status),
images (blue1's top camera, 10 Hz) and the 3D scene (30 Hz).

The server is a real `touchline serve` process (started through tests/bench/stream_server.py,
so that TOUCHLINE_BENCH_FAULT reaches its robots) running the default scene (10 robots, each with
its software) at each speed asked, with the ball rolling so the 3D view has motion; the clients
are websocket clients in this process. Latency = receive time - the wall time at which the
simulation tick that produced the message finished: for images the tick whose state was
rendered (the header's `tick_wall_s`), so rendering and JPEG encoding are included. Per kind
(state = status 10 Hz + dcm.sensor 30 Hz, images = 10 Hz, 3d = 30 Hz asked), fps = messages
delivered per second per client. The robots' faults are read from the server's /api/events.

Summary, per speed S (1, max) and client count C (1 and `clients`):
`stream p95_ms_C@S=<p95 latency, all kinds> rtf_0@S=<real-time factor without clients>
rtf_drop_C@S=<% lost to C clients> <kind>_p95_ms_C@S=<p95 latency of the kind> <kind>_fps_C@S=<fps
per client of the kind>` with kind in state, images, 3d.
"""
import asyncio
import json
import os
import time

import numpy as np

from served import collect_faults, http, served

QUICK = {"seconds": 0.5, "clients": 1, "rounds": 1, "speeds": "max"}  # tests/server/test_bench_faults.py
READY_TIMEOUT_S = 60.0  # for the server to answer, and for a client to be told to start measuring
CHANNELS = {"state": [("status", None), ("shm/blue1/dcm.sensor", 30)], "images": [("camera/blue1/top", 10)],
            "3d": [("scene3d", 30)]}


async def _client(url: str, seconds: float, lat: dict, counts: dict, ready: asyncio.Event, channels: list):
    import websockets

    async with websockets.connect(url, max_size=None) as ws:
        for ch, rate in channels:
            await ws.send(json.dumps({"op": "subscribe", "channel": ch, "rate_hz": rate}))
        end = None
        give_up = time.time() + READY_TIMEOUT_S
        while end is None or end - time.time() > 0:
            if end is None and ready.is_set():
                end = time.time() + seconds
            if end is None and time.time() > give_up:
                raise RuntimeError(f"the measurement did not start within {READY_TIMEOUT_S:g} s")
            left = 0.5 if end is None else end - time.time()
            try:
                m = await asyncio.wait_for(ws.recv(), timeout=left)
            except asyncio.TimeoutError:
                if end is None:
                    continue
                break
            now = time.time()
            if end is None:
                continue  # before the measurement: read and drop (nothing piles up in the socket)
            if isinstance(m, bytes):
                n = int.from_bytes(m[:4], "little")
                h = json.loads(m[4:4 + n])
                kind = "images" if h["channel"].startswith("camera") else "3d"
                if h.get("full"):
                    continue  # the one-off geometry
            else:
                h = json.loads(m)
                if "wall_s" not in h or h.get("type") not in ("shm", "status"):
                    continue
                kind = "state"
            # images: from the tick that was rendered; the rest: wall_s is their tick's
            lat.setdefault(kind, []).append(now - h.get("tick_wall_s", h["wall_s"]))
            counts[kind] = counts.get(kind, 0) + 1


def _cpu_s(pid: int) -> float:
    """CPU time (user + system, all threads) of a process so far."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


async def _phase(base: str, ws_url: str, clients: int, seconds: float, channels: list, kinds: list,
                 pid: int) -> dict:
    lat: dict = {}
    counts: dict = {}
    ready = asyncio.Event()
    tasks = [asyncio.ensure_future(_client(ws_url, seconds, lat, counts, ready, channels)) for _ in range(clients)]
    await asyncio.sleep(1.5 if clients else 0.0)  # connect, get the geometry, let the camera start
    loop = asyncio.get_running_loop()
    await loop.run_in_executor(None, http, base, "/api/ball/place", {"x_m": -2.0, "y_m": 0.3, "vx_m_s": 1.2, "vy_m_s": 0.0})
    s0, w0, c0 = await loop.run_in_executor(None, http, base, "/api/sim"), time.perf_counter(), _cpu_s(pid)
    ready.set()
    if tasks:
        await asyncio.gather(*tasks)
    else:
        await asyncio.sleep(seconds)
    s1, w1, c1 = await loop.run_in_executor(None, http, base, "/api/sim"), time.perf_counter(), _cpu_s(pid)
    rtf = (s1["tick"] - s0["tick"]) * 0.01 / (w1 - w0)
    all_lat = np.concatenate([np.asarray(v) for v in lat.values()]) * 1000 if lat else np.full(1, np.nan)
    by_kind = {}
    for k in kinds:
        v = np.asarray(lat.get(k, [np.nan])) * 1000
        by_kind[k] = (float(np.percentile(v, 50)), float(np.percentile(v, 95)), counts.get(k, 0) / seconds / max(clients, 1))
    return {"rtf": rtf, "cpu": (c1 - c0) / (w1 - w0), "p50": float(np.percentile(all_lat, 50)),
            "p95": float(np.percentile(all_lat, 95)), "by_kind": by_kind}


def _measure(base: str, ws_url: str, pid: int, clients: int, rounds: int, seconds: float, channels: list,
             kinds: list, factor) -> dict:
    """Median figures over `rounds` of alternating 0, 1 and N-client phases at one sim speed."""
    http(base, "/api/sim/speed", {"factor": factor})
    http(base, "/api/sim/play", {})
    time.sleep(1.0)
    # the phases alternate (0, 1, N, 0, 1, N, ...) so that load from other processes on the
    # machine affects all of them alike; each figure is the median over the rounds
    runs: dict[int, list] = {0: [], 1: [], clients: []}
    for _ in range(rounds):
        for n in runs:
            runs[n].append(asyncio.run(_phase(base, ws_url, n, seconds, channels, kinds, pid)))
    http(base, "/api/sim/pause", {})
    results = {}
    for n, rs in runs.items():
        results[n] = r = {"rtf": float(np.median([x["rtf"] for x in rs])),
                          "cpu": float(np.median([x["cpu"] for x in rs])),
                          "p50": float(np.median([x["p50"] for x in rs])),
                          "p95": float(np.median([x["p95"] for x in rs])),
                          "by_kind": {k: tuple(np.median([x["by_kind"][k] for x in rs], axis=0))
                                      for k in rs[0]["by_kind"]}}
        line = f"speed {factor}: clients={n}: real-time factor {r['rtf']:.2f}, server CPU {r['cpu'] * 100:.0f}% of a core"
        if n:
            line += f", latency p50 {r['p50']:.1f} ms p95 {r['p95']:.1f} ms"
            for kind, (p50, p95, fps) in sorted(r["by_kind"].items()):
                line += f"; {kind} {fps:.1f} fps/client (p50 {p50:.1f} p95 {p95:.1f} ms)"
        print(line, flush=True)
    return results


def run(seconds: float = 3.0, clients: int = 8, rounds: int = 4, streams: str = "state,images,3d",
        speeds: str = "1,max") -> str:
    """Latency p50/p95, fps per client and real-time factor with 0, 1 and N websocket clients
    (`streams`: which of state, images, 3d each client subscribes to), at each sim speed in
    `speeds` (1 = playing at real time, the dashboard's default; max = as fast as possible, where
    every bit of streaming work costs simulation throughput)."""
    kinds = [name.strip() for name in streams.split(",")]
    channels = [c for name in kinds for c in CHANNELS[name]]
    by_speed = {}
    with served("bench", READY_TIMEOUT_S) as srv:
        base, ws_url, proc = srv.base, srv.ws_url, srv.proc
        for speed in speeds.split(","):
            factor = "max" if speed.strip() == "max" else float(speed)
            by_speed[speed.strip()] = _measure(base, ws_url, proc.pid, clients, rounds, seconds, channels, kinds,
                                               factor)
        collect_faults(http(base, "/api/events?limit=200"))
        print(f"load average during the run: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores "
              f"(other processes slow the simulation too)")
    parts = []
    for speed, results in by_speed.items():
        drop = lambda n: (1 - results[n]["rtf"] / results[0]["rtf"]) * 100  # noqa: E731
        parts.append(f"p95_ms_1@{speed}={results[1]['p95']:.1f} p95_ms_{clients}@{speed}={results[clients]['p95']:.1f} "
                     f"rtf_0@{speed}={results[0]['rtf']:.2f} rtf_drop_1@{speed}={drop(1):.1f}% "
                     f"rtf_drop_{clients}@{speed}={drop(clients):.1f}%")
        for n in dict.fromkeys((1, clients)):
            parts += [f"{k}_p95_ms_{n}@{speed}={results[n]['by_kind'][k][1]:.1f}" for k in kinds]
            parts += [f"{k}_fps_{n}@{speed}={results[n]['by_kind'][k][2]:.1f}" for k in kinds]
    return "stream " + " ".join(parts)


if __name__ == "__main__":
    print(run())
