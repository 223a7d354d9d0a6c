"""Pushes are bounded (configs/server/dashboard.toml: clamped or refused, said which) and a ball that
leaves the carpet is put back on the field, against the real app (real MuJoCo world)."""
import json
import math
import time
import uuid

import msgpack
import numpy as np
import pytest
from fastapi.testclient import TestClient

from runtime.config import ConfigError
from server.app import create_app
from server.limits import load_dashboard_config, put_back_point

NS = f"t{uuid.uuid4().hex[:8]}"


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app("default", shm_namespace=NS)) as c:
        yield c


@pytest.fixture(autouse=True)
def paused(client):
    client.post("/api/sim/pause")
    client.post("/api/sim/reset")
    yield


def events(client):
    return [e["message"] for e in client.get("/api/events").json()]


def test_limits_come_from_the_config_file(client):
    cfg = load_dashboard_config()
    lim = client.get("/api/limits").json()
    assert lim["ball_max_n_s"] == cfg.push.ball_max_n_s == 0.45
    assert lim["robot_max_n_s"] == cfg.push.robot_max_n_s == 6.0
    assert lim["over_limit"] == "clamp" and lim["ball_put_back"] is True
    assert lim["ball_mass_kg"] == pytest.approx(0.055) and lim["robot_mass_kg"] == pytest.approx(5.3, abs=0.1)
    assert lim["carpet_half_extent_m"] == pytest.approx([5.2, 3.7])


def test_a_ball_push_over_the_limit_is_clamped_and_says_so(client):
    r = client.post("/api/ball/push", json={"impulse_n_s": [7.4, 0.0, 0.0]})  # the 150 px drag of the issue
    assert r.status_code == 200
    push = r.json()["push"]
    assert push["clamped"] is True and push["applied_n_s"] == pytest.approx([0.45, 0, 0])
    assert push["requested_n_s"] == pytest.approx([7.4, 0, 0]) and push["limit_n_s"] == 0.45
    assert "clamped to the limit of 0.45 N·s" in push["message"] and "push.ball_max_n_s" in push["message"]
    assert any("clamped" in m for m in events(client)[-3:])
    client.post("/api/sim/step", json={"ticks": 3})
    speed = math.hypot(*[client.get("/api/ball").json()[k] for k in ("vx_m_s", "vy_m_s")])
    assert 6.0 < speed <= 0.45 / 0.055 * 1.02  # ~8 m/s, a strong kick, not 160 m/s


def test_a_push_within_the_limit_is_applied_as_asked(client):
    push = client.post("/api/ball/push", json={"impulse_n_s": [0.0, 0.2, 0.0]}).json()["push"]
    assert push["clamped"] is False and push["applied_n_s"] == pytest.approx([0, 0.2, 0])
    push = client.post("/api/robots/red2/push", json={"impulse_n_s": [-3.0, 4.0, 0]}).json()["push"]
    assert push["clamped"] is False and push["magnitude_n_s"] == pytest.approx(5.0)


def test_a_robot_push_over_the_limit_is_clamped_keeping_its_direction(client):
    r = client.post("/api/robots/red2/push", json={"impulse_n_s": [-30.0, 40.0, 0.0]})
    push = r.json()["push"]
    assert r.status_code == 200 and push["clamped"] and push["applied_n_s"] == pytest.approx([-3.6, 4.8, 0])
    assert "push.robot_max_n_s" in push["message"] and r.json()["id"] == "red2"


def test_refuse_mode_rejects_with_the_limit_and_applies_nothing(client):
    b0 = client.get("/api/ball").json()
    r = client.post("/api/ball/push", json={"impulse_n_s": [1.0, 0, 0], "over_limit": "refuse"})
    assert r.status_code == 422
    assert "over the limit of 0.45 N·s" in r.json()["detail"] and "push.ball_max_n_s" in r.json()["detail"]
    r = client.post("/api/robots/blue2/push", json={"impulse_n_s": [0, 0, 7.0], "over_limit": "refuse"})
    assert r.status_code == 422 and "blue2 push of 7.00 N·s" in r.json()["detail"]
    client.post("/api/sim/step", json={"ticks": 5})
    b1 = client.get("/api/ball").json()
    assert b1["x_m"] == pytest.approx(b0["x_m"], abs=1e-6)
    r = client.post("/api/ball/push", json={"impulse_n_s": [0.1, 0, 0], "over_limit": "sometimes"})
    assert r.status_code == 422 and "over_limit" in r.json()["detail"]


def test_a_ball_that_leaves_the_carpet_is_put_back_at_rest(client):
    # rolling out over the sideline near the red half (carpet edge y = 3.7 m)
    client.post("/api/ball/place", json={"x_m": 2.0, "y_m": 3.5, "vx_m_s": 0.0, "vy_m_s": 3.0})
    client.post("/api/sim/step", json={"ticks": 30})
    b = client.get("/api/ball").json()
    assert b["x_m"] == pytest.approx(2.0, abs=0.05) and b["y_m"] == pytest.approx(2.9, abs=0.01)
    assert math.hypot(b["vx_m_s"], b["vy_m_s"]) < 0.05
    msg = [m for m in events(client) if "left the carpet" in m]
    assert msg and "put back at (2.00, 2.90) m" in msg[-1]


def test_a_ball_on_the_border_strip_stays_where_it_is(client):
    client.post("/api/ball/place", json={"x_m": 4.9, "y_m": 2.0})  # behind the goal line, on the carpet
    client.post("/api/sim/step", json={"ticks": 10})
    assert client.get("/api/ball").json()["x_m"] == pytest.approx(4.9, abs=0.01)


def test_put_back_point_is_the_nearest_point_inside_the_lines():
    assert put_back_point(0.0, 0.0, 4.5, 3.0, 0.7, 0.1) is None
    assert put_back_point(5.19, 3.69, 4.5, 3.0, 0.7, 0.1) is None
    assert put_back_point(5.3, 0.2, 4.5, 3.0, 0.7, 0.1) == pytest.approx((4.4, 0.2))
    assert put_back_point(-40.0, -9.0, 4.5, 3.0, 0.7, 0.1) == pytest.approx((-4.4, -2.9))


def test_a_bad_dashboard_config_names_the_key_and_range(tmp_path):
    bad = tmp_path / "dashboard.toml"
    bad.write_text('[push]\nball_max_n_s = -1\nrobot_max_n_s = 6\nover_limit = "clamp"\n'
                   '[ball_out]\nput_back = true\ninset_m = 0.1\n')
    with pytest.raises(ConfigError, match=r"push\.ball_max_n_s") as err:
        load_dashboard_config(bad)
    assert str(bad) in str(err.value)


def test_a_robot_placed_while_paused_moves_in_the_3d_stream(client):
    """Placing a robot (or putting the ball back) while paused shows at once, not at the next tick."""

    def receive(ws, pred):
        for _ in range(300):
            m = ws.receive()
            if m.get("bytes") is None:
                continue  # text: acknowledgements
            b = m["bytes"]
            n = int.from_bytes(b[:4], "little")
            msg, payload = json.loads(b[4:4 + n]), b[4 + n:]
            if pred(msg):
                return msg, payload
        raise AssertionError("no such scene3d message")

    def commands(payload):
        out, at = {}, 0
        while at < len(payload):
            n = int.from_bytes(payload[at:at + 4], "little")
            cmd = msgpack.unpackb(payload[at + 4:at + 4 + n])
            out[cmd["path"]] = cmd
            at += 4 + n
        return out

    with client.websocket_connect("/ws") as ws:
        ws.send_text(json.dumps({"op": "subscribe", "channel": "scene3d", "rate_hz": 30}))
        receive(ws, lambda m: m.get("channel") == "scene3d" and m.get("full"))
        tick = client.get("/api/sim").json()["tick"]
        client.post("/api/robots/blue5/place", json={"x_m": 1.5, "y_m": -2.5})

        def blue5_at(payload):
            cmd = commands(payload).get("/touchline/robots/blue5/torso")
            if cmd is None:
                return None
            m = cmd["matrix"]  # column-major 4x4 float32 (meshcat's typed array)
            return tuple(np.frombuffer(m.data if isinstance(m, msgpack.ExtType) else m, "<f4")[12:14])

        time.sleep(0.5)  # the stream polls at 30 Hz
        client.post("/api/sim/step")  # then something arrives in any case (the test cannot hang)
        for _ in range(20):
            msg, payload = receive(ws, lambda m: m.get("channel") == "scene3d" and not m.get("full"))
            xy = blue5_at(payload)
            if xy is not None and math.dist(xy, (1.5, -2.5)) < 0.05:
                break
        else:
            raise AssertionError("the placed robot never moved in the 3D stream")
        assert msg["tick"] == tick  # shown before the step, as placed
