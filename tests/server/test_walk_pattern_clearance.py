"""A scripted walk pattern that would walk into another robot is refused first (409) with the robot
it would hit and a free start; `force` runs it anyway, `start_at` runs it from the free start.
Real app, scene `default` (blue1 the goalkeeper at x=-4.3 facing +x, blue2 at x=-0.5 on its line)."""
import math
import uuid

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.walk_tuner.driving import CLEARANCE_M, first_contact, pattern_path

R = "/api/walk/blue1"


@pytest.fixture(scope="module")
def client():
    app = create_app("default", shm_namespace=f"t{uuid.uuid4().hex[:8]}")
    with TestClient(app) as c:
        c.post("/api/sim/pause")
        yield c


def test_pattern_path_integrates_the_commands_in_the_robot_frame():
    path = pattern_path((1.0, 2.0, math.pi / 2), [(0.0, (0.2, 0.0, 0.0))], 5.0)
    t, x, y, _ = path[-1]
    assert t == pytest.approx(5.0) and x == pytest.approx(1.0) and y == pytest.approx(3.0)
    assert first_contact(path, {"red1": (1.0, 2.9)})[0] == "red1"
    assert first_contact(path, {"red1": (1.0 + CLEARANCE_M + 0.01, 2.9)}) is None


def test_a_pattern_into_another_robot_warns_first_and_offers_free_space(client):
    r = client.post(f"{R}/pattern", json={"name": "forward", "seconds": 20})
    assert r.status_code == 409, r.text
    w = r.json()["detail"]
    assert w["robot"] == "blue2" and "walk blue1 into blue2" in w["message"] and 10 < w["after_s"] < 20
    assert client.get(f"{R}/metrics").json()["pattern"] is None  # nothing started
    x, y, yaw = w["free_pose"]
    others = {o["id"]: (o["x_m"], o["y_m"]) for o in client.get("/api/robots").json() if o["id"] != "blue1"}
    assert first_contact(pattern_path((x, y, math.radians(yaw)), [(0.0, (0.22, 0, 0))], 20), others) is None
    # a short pattern is clear
    assert client.post(f"{R}/pattern", json={"name": "forward", "seconds": 3}).status_code == 200
    client.post(f"{R}/stop")
    # from the free start: the robot is put there and the pattern runs
    r = client.post(f"{R}/pattern", json={"name": "forward", "seconds": 20, "start_at": w["free_pose"]})
    assert r.status_code == 200 and r.json()["name"] == "forward"
    b1 = client.get("/api/robots/blue1").json()
    assert math.hypot(b1["x_m"] - x, b1["y_m"] - y) < 0.05
    client.post(f"{R}/stop")
    # or anyway
    client.post(f"{R}/reset", json={"to_start": True})
    assert client.post(f"{R}/pattern", json={"name": "forward", "seconds": 20}).status_code == 409
    assert client.post(f"{R}/pattern", json={"name": "forward", "seconds": 20, "force": True}).status_code == 200
    client.post(f"{R}/stop")
