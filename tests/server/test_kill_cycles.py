"""Kill cycles: `touchline serve` killed with SIGKILL at random moments (while starting, while
running, in the middle of saving motions and walk presets), with and without a `touchline shm
watch` reader attached. The next start leaves no shared-memory segment of a killed server behind
(the reader may still hold them mapped), every saved file is whole, and a reader follows the
new server. `make test` runs KILL_CYCLES per variant; the full 100: TOUCHLINE_KILL_CYCLES=100
(or `pytest -m long`)."""
import json
import os
import random
import subprocess
import sys
import threading
import time
import tomllib
import urllib.request
import uuid

import pytest

from runtime.motion.keyframes import load_motion
from runtime.motion.walk_params import load_walk_params
from runtime.shm import list_segments
from tests.server.live import ROOT, Serve

KILL_CYCLES = int(os.environ.get("TOUCHLINE_KILL_CYCLES", "3"))
SHM = [sys.executable, "-c", "from server.cli import main; main()", "shm"]


def saver(s: Serve, stop: threading.Event) -> None:
    """Save a motion and a walk preset over and over (what a user does when the server dies)."""
    n = 0
    while not stop.is_set():
        n += 1
        try:
            m = json.loads(s.get("/api/keyframes/stand", timeout=5))["motion"]
            m["description"] = f"save {n} " + "x" * (n % 500)
            body = json.dumps({"motion": m}).encode()
            urllib.request.urlopen(urllib.request.Request(s.url + "/api/keyframes/stand", data=body, method="PUT",
                                   headers={"Content-Type": "application/json"}), timeout=5).read()
            body = json.dumps({"name": "default", "overwrite": True}).encode()
            urllib.request.urlopen(urllib.request.Request(s.url + "/api/walk/blue1/save", data=body, method="POST",
                                   headers={"Content-Type": "application/json"}), timeout=5).read()
        except Exception:  # noqa: BLE001 - the server is being killed: refused, reset or cut-off answers
            time.sleep(0.01)


def check_files(tmp) -> int:
    n = 0
    for p in (tmp / "keyframes").glob("*.toml"):
        load_motion(p)  # raises on a torn or invalid file
        n += 1
    for p in (tmp / "walk").glob("*.toml"):
        tomllib.loads(p.read_text())
        if p.stem in ("default", "urdf"):
            load_walk_params(p)
        n += 1
    return n


def cycles(tmp, n: int, with_reader: bool, seed: int) -> None:
    rng = random.Random(seed)
    ns = f"k{uuid.uuid4().hex[:8]}"
    reader = None
    try:
        for i in range(n):
            s = Serve(tmp, scene="single", ns=ns, wait=False)
            stop = threading.Event()
            moment = rng.choice(["starting", "running", "saving"]) if not with_reader else rng.choice(["running", "saving"])
            if moment == "starting":
                time.sleep(rng.uniform(0.0, 3.0))
            else:
                s.wait_ready()
                if with_reader and reader is None:
                    reader = subprocess.Popen(SHM + ["watch", "blue1", "dcm.sensor.time", "--ns", ns, "--hz", "20",
                                                     "--wait", "120"], cwd=ROOT, stdout=subprocess.PIPE,
                                              stderr=subprocess.STDOUT, text=True,
                                              env=dict(os.environ, PYTHONPATH=str(ROOT)))
                if moment == "saving":
                    threading.Thread(target=saver, args=(s, stop), daemon=True).start()
                time.sleep(rng.uniform(0.0, 1.5))
            s.kill()
            stop.set()
            assert s.proc.returncode == -9
        # the next start: every segment of the namespace is the new server's
        s = Serve(tmp, scene="single", ns=ns)
        try:
            segs = list_segments(ns)
            assert segs, "the new server has its segments"
            stale = [x.name for x in segs if x.owner_pid != s.pid or not x.alive or not x.complete]
            assert not stale, f"left behind by killed servers: {stale}"
            assert check_files(tmp) >= 2  # every motion and preset whole (atomic writes)
            if reader is not None:
                assert reader.poll() is None, reader.stdout.read()  # the reader outlived every server
        finally:
            s.stop()
        assert list_segments(ns) == [], "a stopped server removes its segments"
    finally:
        if reader is not None:
            reader.terminate()
            reader.wait(timeout=10)


def test_kill_cycles(tmp_path):
    cycles(tmp_path, KILL_CYCLES, with_reader=False, seed=1)


def test_kill_cycles_with_a_shm_watch_reader(tmp_path):
    cycles(tmp_path, KILL_CYCLES, with_reader=True, seed=2)


@pytest.mark.long
def test_a_hundred_kill_cycles(tmp_path):
    cycles(tmp_path / "a", 100, with_reader=False, seed=11)
    cycles(tmp_path / "b", 100, with_reader=True, seed=12)
