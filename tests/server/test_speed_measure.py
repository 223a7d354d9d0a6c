"""One measure of achieved speed (server/session.py SpeedMeter): the slow-speed warning quotes the
real-time factor the status reports (the toolbar's RTF), measured only over time spent running at
the speed asked, so a pause or a speed change never produces a false warning. Real app, real MuJoCo."""
import re
import statistics
import time
import uuid

import pytest
from fastapi.testclient import TestClient

from server.app import create_app

NS = f"t{uuid.uuid4().hex[:8]}"
WARNING = re.compile(r"runs at ([0-9.]+)× real time, slower than the ([0-9.]+)× asked")


@pytest.fixture(scope="module")
def client():
    app = create_app("single", shm_namespace=NS)
    with TestClient(app) as c:
        c.post("/api/sim/pause")
        yield c


def warnings(c):
    return [e for e in c.get("/api/events", params={"limit": 200}).json() if WARNING.search(e["message"])]


def sample(c, seconds):
    """(wall time, real_time_factor) from the status every 20 ms."""
    out, end = [], time.time() + seconds
    while time.time() < end:
        out.append((time.time(), c.get("/api/sim").json()["real_time_factor"]))
        time.sleep(0.02)
    return out


def test_starting_and_changing_to_a_reachable_speed_gives_no_warning(client):
    c = client
    for _ in range(3):  # from a pause: the paused time before "play" is not counted as slow running
        time.sleep(0.4)
        c.post("/api/sim/speed", json={"factor": 0.5})
        c.post("/api/sim/play")
        rtf = [r for _, r in sample(c, 1.3)]
        c.post("/api/sim/pause")
        assert rtf[-1] == pytest.approx(0.5, rel=0.2), rtf
    c.post("/api/sim/speed", json={"factor": 0.1})  # and from a slower speed, while running
    c.post("/api/sim/play")
    time.sleep(0.8)
    c.post("/api/sim/speed", json={"factor": 0.5})
    time.sleep(1.3)
    c.post("/api/sim/pause")
    assert warnings(c) == []
    assert c.get("/api/sim").json()["real_time_factor"] == 0.0  # paused


def test_the_warning_quotes_the_real_time_factor_the_status_shows(client):
    c = client
    c.post("/api/sim/speed", json={"factor": 0.1})
    c.post("/api/sim/play")
    time.sleep(1.2)
    c.post("/api/sim/speed", json={"factor": 100})  # more than this machine can do
    samples = sample(c, 3.5)
    c.post("/api/sim/pause")
    found = warnings(c)
    assert len(found) == 1, found
    figure, asked = (float(x) for x in WARNING.search(found[0]["message"]).groups())
    assert asked == 100
    wall = found[0]["wall_s"]
    # the status shows the very figure the warning quotes, from the moment it is emitted ...
    shown = [r for t, r in samples if wall + 0.02 < t < wall + 0.3]
    assert shown and all(f"{r:.2f}" == f"{figure:.2f}" for r in shown), (figure, shown)
    # ... and it is the achieved speed at 100×, not a window that mixes in the 0.1× before (half a
    # window at 0.1× would quote about half the steady speed; a busy machine's own wobble between
    # two 0.5 s windows reaches ~30 %, seen on a clean clone's run)
    steady = statistics.median(r for t, r in samples if t > wall)
    assert figure == pytest.approx(steady, rel=0.35), (figure, steady)
    assert 1.0 < figure < 80
