"""A real `touchline serve` for the benches that measure the server (stream, soak): started as a
process through tests/bench/stream_server.py (so TOUCHLINE_BENCH_FAULT reaches its robots) on a
free port and a namespace of its own, waited for, stopped at the end; and the server's robot
faults (its error events "<robot> stopped: <error>") moved into the benches' fault log.

    with served("soak", ready_timeout_s=90) as srv:
        status = srv.status                      # GET /api/sim, once it answered
        http(srv.base, "/api/sim/play", {})
    other_errors = collect_faults(http(base, "/api/events?limit=200"))
"""
import json
import os
import socket
import subprocess
import sys
import time
import urllib.request
import uuid
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from harness import LOG

ROOT = Path(__file__).resolve().parents[2]
SERVER = Path(__file__).resolve().parent / "stream_server.py"


def http(base: str, path: str, body=None):
    """GET (no body) or POST (a JSON body) and the decoded JSON answer."""
    req = urllib.request.Request(base + path, data=None if body is None else json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"}, method="GET" if body is None else "POST")
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


@dataclass
class Served:
    proc: subprocess.Popen
    base: str
    ws_url: str
    status: dict


@contextmanager
def served(ns_prefix: str, ready_timeout_s: float):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="egl")  # TOUCHLINE_BENCH_FAULT passes on
    proc = subprocess.Popen([sys.executable, str(SERVER), "serve", "--port", str(port),
                             "--ns", f"{ns_prefix}{uuid.uuid4().hex[:6]}"], env=env, cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.time() + ready_timeout_s
        while True:
            try:
                status = http(base, "/api/sim")
                break
            except OSError:
                if proc.poll() is not None or time.time() > deadline:
                    raise RuntimeError(f"server did not start: {proc.stderr.read().decode()[-1000:]}")
                time.sleep(0.2)
        yield Served(proc, base, f"ws://127.0.0.1:{port}/ws", status)
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def collect_faults(events: list[dict]) -> int:
    """The robot faults among the server's events into the benches' log; the number of other
    error events."""
    others = 0
    for ev in events:
        if ev["level"] == "error" and ev.get("robot") and " stopped: " in ev["message"]:
            LOG.add(ev["time_s"], ev["robot"], ev["message"].split(" stopped: ", 1)[1])
        elif ev["level"] == "error":
            others += 1
    return others
