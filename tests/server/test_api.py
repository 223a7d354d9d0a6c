"""The REST API and the websocket, against the real app (real MuJoCo world, real shm, real websocket)."""
import json
import time
import uuid

import pytest
from fastapi.testclient import TestClient

from runtime.shm import list_segments
from server.app import create_app

NS = f"t{uuid.uuid4().hex[:8]}"


@pytest.fixture(scope="module")
def client():
    app = create_app("default", shm_namespace=NS)
    with TestClient(app) as c:
        yield c
    assert list_segments(NS) == [], "the server must remove its shared-memory segments when it stops"


@pytest.fixture(autouse=True)
def paused(client):
    client.post("/api/sim/pause")
    yield


def status(client):
    r = client.get("/api/sim")
    assert r.status_code == 200
    return r.json()


def test_default_scene_is_loaded(client):
    s = status(client)
    assert s["scene"] == "default" and len(s["robots"]) == 10 and s["shm_namespace"] == NS
    ball = client.get("/api/ball").json()
    assert abs(ball["x_m"]) < 1e-6 and abs(ball["y_m"]) < 1e-6
    robots = client.get("/api/robots").json()
    assert {r["team"] for r in robots} == {"blue", "red"} and all(r["upright"] > 0.99 for r in robots)


def test_step_is_exactly_one_tick_and_step_n_is_n(client):
    t0 = status(client)
    s1 = client.post("/api/sim/step").json()
    assert s1["tick"] == t0["tick"] + 1
    assert s1["sim_time_s"] == pytest.approx(t0["sim_time_s"] + 0.01, abs=1e-9)
    s2 = client.post("/api/sim/step", json={"ticks": 37}).json()
    assert s2["tick"] == s1["tick"] + 37 and not s2["running"]


def test_pause_holds_time_and_play_advances(client):
    client.post("/api/sim/speed", json={"factor": "max"})
    t0 = client.post("/api/sim/play").json()["tick"]
    deadline = time.time() + 20
    while status(client)["tick"] < t0 + 20 and time.time() < deadline:
        time.sleep(0.02)
    held = client.post("/api/sim/pause").json()["tick"]
    assert held >= t0 + 20
    time.sleep(0.2)
    assert status(client)["tick"] == held
    client.post("/api/sim/speed", json={"factor": 1.0})


def test_speed_range_and_errors(client):
    assert client.post("/api/sim/speed", json={"factor": 0.1}).json()["speed"] == 0.1
    assert client.post("/api/sim/speed", json={"factor": "max"}).json()["speed"] is None
    r = client.post("/api/sim/speed", json={"factor": 0.05})
    assert r.status_code == 422 and "0.1" in r.json()["detail"]
    r = client.post("/api/sim/speed", json={"factor": "fast"})
    assert r.status_code == 422 and "factor" in r.json()["detail"]
    r = client.post("/api/sim/step", json={"ticks": 0})
    assert r.status_code == 422 and "ticks" in r.json()["detail"]
    r = client.post("/api/sim/step", json={"ticks": 6001})  # more than a minute of game blocks too long
    assert r.status_code == 422 and "6000" in r.json()["detail"]
    r = client.post("/api/sim/step", content=b"{not json", headers={"content-type": "application/json"})
    assert r.status_code == 422
    r = client.post("/api/sim/step", json={"tick": 3})
    assert r.status_code == 422 and "tick" in r.json()["detail"]
    client.post("/api/sim/speed", json={"factor": 1.0})


def test_reset_goes_back_to_tick_zero(client):
    client.post("/api/sim/step", json={"ticks": 5})
    assert client.post("/api/sim/reset").json()["tick"] == 0


def test_place_and_push_robot_and_ball(client):
    r = client.post("/api/robots/blue3/place", json={"x_m": 1.0, "y_m": -0.5, "yaw_deg": 90})
    assert r.status_code == 200
    info = r.json()
    assert info["x_m"] == pytest.approx(1.0, abs=0.05) and info["yaw_deg"] == pytest.approx(90, abs=2)
    client.post("/api/robots/blue3/place", json={"x_m": 1.0, "y_m": -0.5, "posture": "back"})
    assert client.get("/api/robots/blue3").json()["upright"] < 0.3
    b = client.post("/api/ball/place", json={"x_m": 0.5, "y_m": 0.2}).json()
    assert b["x_m"] == pytest.approx(0.5) and b["y_m"] == pytest.approx(0.2)
    client.post("/api/ball/push", json={"impulse_n_s": [0.1, 0.0, 0.0]})
    client.post("/api/sim/step", json={"ticks": 20})
    assert client.get("/api/ball").json()["x_m"] > 0.52
    x0 = client.get("/api/robots/red2").json()["x_m"]
    assert client.post("/api/robots/red2/push", json={"impulse_n_s": [-15.0, 0, 0]}).status_code == 200
    client.post("/api/sim/step", json={"ticks": 30})
    assert client.get("/api/robots/red2").json()["x_m"] < x0 - 0.02
    r = client.post("/api/robots/red2/push", json={"impulse_n_s": [1, 0, 0], "body": "NoSuchBody"})
    assert r.status_code == 404 and "NoSuchBody" in r.json()["detail"]
    r = client.post("/api/robots/blue3/place", json={"x_m": 99, "y_m": 0})
    assert r.status_code == 422 and "x_m" in r.json()["detail"]
    client.post("/api/sim/reset")


def test_unknown_robot_is_404_with_the_robot_list(client):
    for method, path, body in [("GET", "/api/robots/blue9", None),
                               ("POST", "/api/robots/blue9/place", {"x_m": 0, "y_m": 0}),
                               ("POST", "/api/robots/blue9/push", {"impulse_n_s": [1, 0, 0]}),
                               ("GET", "/api/robots/blue9/cameras/top.jpg", None)]:
        r = client.request(method, path, json=body)
        assert r.status_code == 404, path
        assert "blue9" in r.json()["detail"] and "blue1" in r.json()["detail"]


def test_camera_jpeg(client):
    r = client.get("/api/robots/blue2/cameras/top.jpg")
    assert r.status_code == 200 and r.headers["content-type"] == "image/jpeg"
    assert r.content[:2] == b"\xff\xd8" and len(r.content) > 2000
    assert client.get("/api/robots/blue2/cameras/side.jpg").status_code == 404


def test_shared_memory_tables_are_generic_with_units(client):
    segs = client.get("/api/shm").json()
    assert segs["namespace"] == NS and set(segs["robots"]["blue1"]) >= {"dcm.sensor", "dcm.actuator", "dcm.gps"}
    tables = client.get("/api/shm/blue1").json()["tables"]
    sensor = next(t for t in tables if t["table"] == "dcm.sensor")
    fsr = next(f for f in sensor["fields"] if f["name"] == "fsrLeft")
    assert fsr["unit"] == "kg" and fsr["shape"] == [4] and fsr["labels"] == []
    position = next(f for f in sensor["fields"] if f["name"] == "position")
    assert len(position["labels"]) == 22 and position["labels"][:2] == ["HeadYaw", "HeadPitch"]
    before = client.get("/api/shm/blue1/dcm.sensor").json()
    client.post("/api/sim/step", json={"ticks": 3})
    after = client.get("/api/shm/blue1/dcm.sensor").json()
    assert after["values"]["count"] == before["values"]["count"] + 3
    assert len(after["values"]["position"]) == 22
    r = client.get("/api/shm/blue1/nosuch.table")
    assert r.status_code == 404 and "dcm.sensor" in r.json()["detail"]
    r = client.get("/api/shm/nobody")
    assert r.status_code == 404 and "blue1" in r.json()["detail"]


def test_no_request_reaches_files_outside_the_data_folders(client):
    r = client.post("/api/scenes/load", json={"name": "../../../../etc/passwd"})
    assert r.status_code == 422 and "name" in r.json()["detail"]
    r = client.post("/api/scenes/load", json={"name": "nosuchscene"})
    assert r.status_code == 404 and "default" in r.json()["detail"]
    for path in ["/../pyproject.toml", "/%2e%2e/pyproject.toml", "/assets/..%2F..%2Fpyproject.toml",
                 "/api/shm/..%2F..%2Fetc/passwd", "/meshcat/..%2F..%2F..%2Fsetup.py"]:
        r = client.get(path)
        assert r.status_code in (400, 404), path  # 400: names with '..' under /api/ (server/security.py)
        assert "touchline" not in r.text.lower() or "detail" in r.text, path


def test_load_another_scene_and_back(client):
    s = client.post("/api/scenes/load", json={"name": "single"}).json()
    assert s["scene"] == "single" and s["robots"] == ["blue1"] and s["tick"] == 0
    assert list(client.get("/api/shm").json()["robots"]) == ["blue1"]
    s = client.post("/api/scenes/load", json={"name": "default"}).json()
    assert len(s["robots"]) == 10
    assert client.get("/api/scenes").json()["scenes"] == sorted(client.get("/api/scenes").json()["scenes"])


def test_robot_software_exception_becomes_an_error_event(client):
    session = client.app.state.session

    def broken():
        raise ZeroDivisionError("boom in the behaviour")

    session.call(lambda w: w.controllers.__setitem__("red4", broken))
    client.post("/api/sim/step", json={"ticks": 2})
    events = client.get("/api/events").json()
    err = [e for e in events if e["level"] == "error" and e["robot"] == "red4"]
    assert err and "boom in the behaviour" in err[-1]["message"] and "ZeroDivisionError" in err[-1]["detail"]
    assert status(client)["tick"] > 0  # the server is still there


def test_openapi_lists_every_endpoint(client):
    paths = client.get("/openapi.json").json()["paths"]
    for p in ["/api/sim", "/api/sim/play", "/api/sim/pause", "/api/sim/step", "/api/sim/speed", "/api/sim/reset",
              "/api/scenes", "/api/scenes/load", "/api/robots", "/api/robots/{robot_id}/place",
              "/api/robots/{robot_id}/push", "/api/ball/place", "/api/ball/push", "/api/shm/{robot}/{table}",
              "/api/robots/{robot_id}/cameras/{camera}.jpg", "/api/events", "/api/panels"]:
        assert p in paths, p
    assert client.get("/docs").status_code == 200
    assert client.get("/meshcat/main.min.js").status_code == 200


# ---------------------------------------------------------------- websocket

SEEN: dict[int, list] = {}


def recv_until(ws, pred, limit=400):
    """The first message (seen earlier on this socket or arriving now) that matches `pred`."""
    seen = SEEN.setdefault(id(ws), [])
    for i, (msg, payload) in enumerate(seen):
        if pred(msg):
            del seen[i]
            return msg, payload
    for _ in range(limit):
        m = ws.receive()
        if m.get("bytes") is not None:
            b = m["bytes"]
            n = int.from_bytes(b[:4], "little")
            msg, payload = json.loads(b[4:4 + n]), b[4 + n:]
        else:
            msg, payload = json.loads(m["text"]), None
        if pred(msg):
            return msg, payload
        seen.append((msg, payload))
        del seen[:-200]
    raise AssertionError("expected message did not arrive")


def test_websocket_bad_messages_get_errors_and_the_connection_stays(client):
    with client.websocket_connect("/ws") as ws:
        for bad, word in [("not json", "JSON"), ("[1, 2]", "op"), ('{"op": "fly"}', "fly"),
                          ('{"op": "subscribe"}', "channel"),
                          ('{"op": "subscribe", "channel": "radio/1"}', "radio"),
                          ('{"op": "subscribe", "channel": "shm/blue1/nope.x"}', "nope"),
                          ('{"op": "subscribe", "channel": "camera/blue9/top"}', "blue9"),
                          ('{"op": "subscribe", "channel": "status", "rate_hz": 1000}', "rate_hz"),
                          ('{"op": "unsubscribe", "channel": "events"}', "not subscribed")]:
            ws.send_text(bad)
            msg, _ = recv_until(ws, lambda m: m["type"] in ("error", "pong"))
            assert msg["type"] == "error" and word in msg["message"], (bad, msg)
        ws.send_bytes(b"\x00\x01")
        msg, _ = recv_until(ws, lambda m: m["type"] == "error")
        assert "binary" in msg["message"]
        ws.send_text('{"op": "ping", "id": 5}')
        msg, _ = recv_until(ws, lambda m: m["type"] == "pong")
        assert msg["id"] == 5


def test_websocket_streams_state_images_and_3d_to_several_tabs(client):
    with client.websocket_connect("/ws") as a, client.websocket_connect("/ws") as b:
        for ws in (a, b):
            ws.send_text(json.dumps({"op": "subscribe", "channel": "status"}))
            ws.send_text(json.dumps({"op": "subscribe", "channel": "shm/blue2/dcm.sensor", "rate_hz": 50}))
        a.send_text(json.dumps({"op": "subscribe", "channel": "camera/blue2/bottom"}))
        a.send_text(json.dumps({"op": "subscribe", "channel": "scene3d"}))
        client.post("/api/sim/step", json={"ticks": 2})
        for ws in (a, b):
            first, _ = recv_until(ws, lambda m: m.get("channel") == "shm/blue2/dcm.sensor" and m["type"] == "shm")
            client.post("/api/sim/step", json={"ticks": 4})
            later, _ = recv_until(ws, lambda m: m.get("channel") == "shm/blue2/dcm.sensor" and m["type"] == "shm"
                                  and m["tick"] > first["tick"])
            assert later["values"]["time"] > first["values"]["time"]
        img, jpeg = recv_until(a, lambda m: m.get("channel") == "camera/blue2/bottom" and m["type"] == "jpeg")
        assert img["type"] == "jpeg" and (img["width"], img["height"]) == (320, 240) and jpeg[:2] == b"\xff\xd8"
        assert 0 < img["tick_wall_s"] <= img["wall_s"]  # the rendered tick's wall time, then rendering's
        geo, payload = recv_until(a, lambda m: m.get("channel") == "scene3d" and m.get("full"))
        import msgpack
        n = int.from_bytes(payload[:4], "little")
        assert msgpack.unpackb(payload[4:4 + n])["type"] == "delete"
        kinds = set()
        at = 0
        while at < len(payload):
            n = int.from_bytes(payload[at:at + 4], "little")
            kinds.add(msgpack.unpackb(payload[at + 4:at + 4 + n])["type"])
            at += 4 + n
        assert kinds == {"delete", "set_object", "set_transform"}
        a.send_text(json.dumps({"op": "unsubscribe", "channel": "camera/blue2/bottom"}))
        recv_until(a, lambda m: m["type"] == "unsubscribed")
        assert client.app.state.session.camera_demand == {}


def test_favicon_is_served_and_linked(client):
    r = client.get("/favicon.svg")
    assert r.status_code == 200 and r.headers["content-type"].startswith("image/svg+xml")
    assert r.text.lstrip().startswith("<svg") and "</svg>" in r.text
    page = client.get("/").text
    assert '<link rel="icon" type="image/svg+xml" href="/favicon.svg"' in page
