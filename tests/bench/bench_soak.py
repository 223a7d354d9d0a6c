"""Soak: a real `touchline serve` (default scene, 10 robots with their software) playing as fast as
possible for `minutes`, with `clients` websocket clients each subscribed to everything a tab shows
(status, events, the 3D scene, blue1's two cameras, and every shared-memory table of one robot:
client k takes the k-th robot) and reading all of it, while the server's resident memory, open
file descriptors, threads and simulation speed are sampled every `sample_s` from /proc and
/api/sim. The server is started through tests/bench/stream_server.py, so TOUCHLINE_BENCH_FAULT
reaches its robots; robot faults are read from /api/events.

Summary: `soak minutes=<run> rss_growth_pct=<RSS at the end vs after the first minute (or the first
third of a shorter run)> fds_delta=<end - baseline> threads_delta=<end - baseline> rtf_min=<lowest
real-time factor over a sample interval after the baseline> errors=<websocket disconnects,
failed requests and server error events other than robot faults>`.
Bars (30 minutes): rss_growth_pct <= 5, fds_delta and threads_delta 0, errors 0.
"""
import asyncio
import json
import os
import threading
import time
from pathlib import Path

from served import collect_faults, http, served

QUICK = {"minutes": 0.25, "clients": 1, "sample_s": 2.0}  # tests/server/test_bench_faults.py
IN_ALL = {"minutes": 1.0}  # `touchline bench all` (make bench): one minute; the figure is --minutes 30
READY_TIMEOUT_S = 90.0


def _proc(pid: int) -> dict:
    status = Path(f"/proc/{pid}/status").read_text()
    field = lambda name: int(next(l for l in status.splitlines() if l.startswith(name)).split()[1])  # noqa: E731
    return {"rss_kb": field("VmRSS:"), "threads": field("Threads:"), "fds": len(os.listdir(f"/proc/{pid}/fd"))}


async def _client(ws_url: str, channels: list[str], stop: threading.Event, stats: dict) -> None:
    import websockets

    while not stop.is_set():
        try:
            async with websockets.connect(ws_url, max_size=None) as ws:
                for ch in channels:
                    await ws.send(json.dumps({"op": "subscribe", "channel": ch}))
                while not stop.is_set():
                    try:
                        msg = await asyncio.wait_for(ws.recv(), 1.0)
                    except asyncio.TimeoutError:
                        continue
                    stats["messages"] += 1
                    if isinstance(msg, str) and '"type":"error"' in msg.replace(" ", ""):
                        stats["errors"] += 1
                        stats["last_error"] = msg[:200]
        except Exception as err:  # noqa: BLE001 - a dropped connection is an error of the soak
            if not stop.is_set():
                stats["errors"] += 1
                stats["last_error"] = f"{type(err).__name__}: {err}"
                await asyncio.sleep(1.0)


def _clients(ws_url: str, plans: list[list[str]], stop: threading.Event, stats: list[dict]) -> None:
    async def all_of_them():
        await asyncio.gather(*(_client(ws_url, plan, stop, st) for plan, st in zip(plans, stats)))
    asyncio.run(all_of_them())


def run(minutes: float = 30.0, clients: int = 4, sample_s: float = 10.0) -> str:
    """Resident memory, file descriptors, threads and speed of `touchline serve` playing the default
    scene as fast as possible for `minutes` with `clients` tabs subscribed to everything."""
    stop = threading.Event()
    stats = [{"messages": 0, "errors": 0, "last_error": ""} for _ in range(clients)]
    samples: list[dict] = []
    request_errors = 0
    with served("soak", READY_TIMEOUT_S) as srv:
        try:
            proc, base, ws_url, status = srv.proc, srv.base, srv.ws_url, srv.status
            robots = status["robots"]
            plans = []
            for k in range(clients):
                rid = robots[k % len(robots)]
                tables = [t.get("table") or t.get("name") for t in http(base, f"/api/shm/{rid}")["tables"]]
                plans.append(["status", "events", "scene3d", "camera/blue1/top", "camera/blue1/bottom"]
                             + [f"shm/{rid}/{t}" for t in tables])
            http(base, "/api/sim/speed", {"factor": "max"})
            http(base, "/api/sim/play", {})
            threading.Thread(target=_clients, args=(ws_url, plans, stop, stats), daemon=True).start()
            t0 = time.time()
            end = t0 + minutes * 60.0
            while True:
                now = time.time()
                try:
                    sim = http(base, "/api/sim")
                    samples.append({"t": now - t0, "sim_s": sim["sim_time_s"], **_proc(proc.pid)})
                except OSError:
                    request_errors += 1
                if now >= end or proc.poll() is not None:
                    break
                time.sleep(min(sample_s, max(0.0, end - now)))
            events = http(base, "/api/events?limit=200")
        finally:
            stop.set()
    server_errors = collect_faults(events)
    if proc.returncode not in (0, -15):
        server_errors += 1
    baseline_t = min(60.0, samples[-1]["t"] / 3)
    base_i = next(i for i, s in enumerate(samples) if s["t"] >= baseline_t)
    b, last = samples[base_i], samples[-1]
    rtfs = [(y["sim_s"] - x["sim_s"]) / (y["t"] - x["t"]) for x, y in zip(samples[base_i:], samples[base_i + 1:])
            if y["t"] > x["t"]]
    growth = (last["rss_kb"] - b["rss_kb"]) / b["rss_kb"] * 100
    errors = sum(s["errors"] for s in stats) + request_errors + server_errors
    for s in samples:
        print(f"t={s['t']:7.1f} s  sim={s['sim_s']:8.1f} s  rss={s['rss_kb'] / 1024:7.1f} MB  fds={s['fds']:4d}  "
              f"threads={s['threads']:3d}")
    print(f"messages per client: {[s['messages'] for s in stats]}; last error: "
          f"{next((s['last_error'] for s in stats if s['last_error']), 'none')}")
    print(f"baseline at t={b['t']:.0f} s; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    return (f"soak minutes={minutes:g} rss_growth_pct={growth:.1f} fds_delta={last['fds'] - b['fds']} "
            f"threads_delta={last['threads'] - b['threads']} rtf_min={min(rtfs) if rtfs else 0.0:.2f} errors={errors}")


if __name__ == "__main__":
    print(run())
