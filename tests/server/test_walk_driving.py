"""Driving from the walk tuner (server/walk_tuner/driving.py) against the real app: the robot walks
at the command it is given, also after a fall in a pattern and after a stop with a drive at once."""
import shutil
import uuid

import pytest
from fastapi.testclient import TestClient

from runtime.motion.walk_params import DEFAULT_WALK_CONFIG
from server.app import create_app

R = "/api/walk/blue1"


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    folder = tmp_path_factory.mktemp("walk")
    shutil.copy(DEFAULT_WALK_CONFIG, folder / "default.toml")
    app = create_app("single", shm_namespace=f"t{uuid.uuid4().hex[:8]}")
    app.state.walk_presets_dir = folder
    with TestClient(app) as c:
        c.post("/api/sim/pause")
        yield c


def step(c, ticks):
    assert c.post("/api/sim/step", json={"ticks": ticks}).status_code == 200


def metrics(c):
    return c.get(f"{R}/metrics").json()


def test_a_pattern_walks_on_at_its_command_after_a_fall(client):
    c = client
    r = c.post(f"{R}/pattern", json={"name": "forward", "seconds": 60, "scale": 0.6}).json()
    command = r["command"][0]
    step(c, 300)
    assert c.post(f"{R}/push", json={"impulse_n_s": 12, "direction_deg": 0}).status_code == 200
    for _ in range(60):  # fall, get up, stand, walk on
        step(c, 50)
        m = metrics(c)
        if m["falls"] and m["state"] == "walk" and m["steps"] > 4:
            break
    assert m["falls"] == 1 and m["pattern"]["falls"] == 1 and m["state"] == "walk", m
    step(c, 300)
    m = metrics(c)
    assert m["command"][0] == pytest.approx(command) and m["achieved"][0] > 0.5 * command, m
    c.post(f"{R}/stop")
    step(c, 200)


def test_stop_and_drive_at_once_walks_at_the_command(client):
    c = client
    c.post(f"{R}/reset", json={})
    c.post(f"{R}/drive", json={"vx_m_s": 0.12})
    step(c, 600)  # the stand motion, then the walk
    assert metrics(c)["achieved"][0] > 0.06
    c.post(f"{R}/stop")
    step(c, 5)  # the walk is finishing its step with the feet together
    c.post(f"{R}/drive", json={"vx_m_s": 0.12})
    step(c, 400)
    m = metrics(c)
    assert m["state"] == "walk" and m["walking"] and m["command"][0] == pytest.approx(0.12)
    assert m["achieved"][0] > 0.06, m  # walks on, not in place
    c.post(f"{R}/stop")
