"""The 2D field view's server side against the real app: GET /api/field and the `field` websocket channels
(real MuJoCo world, real shared memory: the world-model and percept tables of one robot are written here
by a blackboard of the test's own, as the robot's cognition loop would)."""
import json
import math
import uuid
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from runtime.shm import Blackboard
from server.app import create_app

NS = f"f{uuid.uuid4().hex[:8]}"


@pytest.fixture(scope="module")
def client():
    app = create_app("default", shm_namespace=NS)
    with TestClient(app) as c:
        c.post("/api/sim/pause")
        yield c


@pytest.fixture(scope="module")
def blue2_tables(client):
    """blue2's wcm and vcm tables, as its world model and oracle would write them."""
    tables = ["wcm.robot", "wcm.ball", "wcm.particle", "wcm.status", "vcm.ball", "vcm.goal", "vcm.corner",
              "vcm.line", "vcm.spot"]
    with Blackboard("blue2", NS, tables, reclaim=False) as bb:
        bb["wcm.robot"].write_many({"pose": [-0.4, 0.1, 0.05], "poseStd": [0.1, 0.08, 0.04],
                                    "poseCov": [0.01, 0.0064, 0.001], "time": 1.5})
        bb["wcm.ball"].write_many({"x": 0.45, "y": -0.02, "p": 0.9, "age": 0.1, "field": [0.06, 0.08]})
        n = 200
        rng = np.random.default_rng(1)
        x, y, a = np.zeros(1000), np.zeros(1000), np.zeros(1000)
        x[:n], y[:n], a[:n] = rng.normal(-0.4, 0.1, n), rng.normal(0.1, 0.1, n), rng.normal(0, 0.05, n)
        x[n:] = 99.0  # beyond n: never sent
        bb["wcm.particle"].write_many({"n": n, "x": x, "y": y, "a": a, "w": -rng.random(1000)})
        bb["wcm.status"].write_many({"mode": "tracking", "filter": "particle", "ess": 0.7, "agreement": 0.9,
                                     "resets": 1, "lastReset": "initial at 0.0 s", "injections": 2})
        bb["vcm.ball"].write_many({"detect": 1, "v": [0.5, 0.0, 0.03, 1.0]})
        bb["vcm.goal"].write_many({"detect": 1, "type": 3, "v1": [4.0, 0.8, 0, 1], "v2": [4.0, -0.8, 0, 1]})
        bb["vcm.corner"].write_many({"detect": 0, "type": 1, "v": [1.0, 1.0, 0, 1]})
        v1x, v1y, v2x, v2y = (np.zeros(12) for _ in range(4))
        v1x[:2], v1y[:2], v2x[:2], v2y[:2] = [0.5, 1.0], [3.0, -1.0], [0.5, 2.0], [-3.0, -1.0]
        bb["vcm.line"].write_many({"detect": 1, "nLines": 2, "v1x": v1x, "v1y": v1y, "v2x": v2x, "v2y": v2y})
        bb["vcm.spot"].write_many({"detect": 0})
        yield bb


def receive(ws, pred, limit=300):
    for _ in range(limit):
        msg = json.loads(ws.receive_text())
        if pred(msg):
            return msg
    raise AssertionError("expected message did not arrive")


def test_field_geometry_endpoint_matches_the_2013_field(client):
    g = client.get("/api/field").json()
    assert (g["length_m"], g["width_m"], g["name"]) == (9.0, 6.0, "SPL 2013")
    lines = {ln["name"]: ln for ln in g["lines"]}
    assert lines["sideline_pos_y"]["p1"] == [-4.5, 3.0] and lines["sideline_pos_y"]["p2"] == [4.5, 3.0]
    assert lines["penalty_area_pos_x_front"]["p1"] == [3.9, -1.1]  # 0.6 m deep, 2.2 m wide
    assert not any(n.startswith("goal_area") for n in lines)  # none in 2013
    assert g["centre_circle"]["radius_m"] == 0.75
    posts = sorted((p["x"], p["y"]) for p in g["goal_posts"])
    assert np.allclose(posts, [(-4.53, -0.8), (-4.53, 0.8), (4.53, -0.8), (4.53, 0.8)])
    assert sorted(m["x"] for m in g["penalty_marks"]) == pytest.approx([-2.7, 2.7])
    kinds = {lm["kind"] for lm in g["landmarks"]}
    assert {"post", "L", "T", "X", "penalty_mark", "centre"} <= kinds
    assert g["colors"]["goal"] == "#ffd900"  # yellow goals
    api = client.get("/openapi.json").json()
    assert "/api/field" in api["paths"] and "FieldGeometry" in api["components"]["schemas"]


def test_field_channel_sends_truth_for_every_robot_and_estimates_where_tables_exist(client, blue2_tables):
    with client.websocket_connect("/ws") as ws:
        ws.send_text(json.dumps({"op": "subscribe", "channel": "field", "rate_hz": 30}))
        assert receive(ws, lambda m: m["type"] == "subscribed")["rate_hz"] == 30
        msg = receive(ws, lambda m: m["type"] == "field")
    robots = {r["id"]: r for r in msg["robots"]}
    assert len(robots) == 10 and msg["channel"] == "field" and "particles" not in msg
    truth = {r["id"]: r for r in client.get("/api/robots").json()}
    for rid, r in robots.items():
        assert r["pose"][:2] == pytest.approx([truth[rid]["x_m"], truth[rid]["y_m"]], abs=2e-3)
        assert math.degrees(r["pose"][2]) == pytest.approx(truth[rid]["yaw_deg"], abs=0.2)
        assert r["team"] == rid[:-1] and r["number"] == int(rid[-1])
    ball = client.get("/api/ball").json()
    assert msg["ball"] == pytest.approx([ball["x_m"], ball["y_m"]], abs=2e-3)
    b2 = robots["blue2"]
    assert b2["est"]["pose"] == pytest.approx([-0.4, 0.1, 0.05]) and b2["est"]["std"] == pytest.approx([0.1, 0.08, 0.04])
    assert b2["ball"]["field"] == pytest.approx([0.06, 0.08]) and b2["ball"]["p"] == pytest.approx(0.9)
    sees = b2["sees"]
    assert sees["ball"] == pytest.approx([0.5, 0.0])
    assert sees["posts"] == [pytest.approx([4.0, 0.8]), pytest.approx([4.0, -0.8])] and sees["postType"] == 3
    assert "corner" not in sees and "spot" not in sees  # detect = 0: not seen now
    assert sees["lines"] == [pytest.approx([0.5, 3.0, 0.5, -3.0]), pytest.approx([1.0, -1.0, 2.0, -1.0])]
    for rid in ("blue1", "red3"):  # perception off: truth only
        assert not {"est", "ball", "sees"} & set(robots[rid]), robots[rid]


def test_selected_robot_channel_adds_its_particles_and_status(client, blue2_tables):
    with client.websocket_connect("/ws") as ws:
        ws.send_text(json.dumps({"op": "subscribe", "channel": "field/blue2"}))
        msg = receive(ws, lambda m: m["type"] == "field")
        ws.send_text(json.dumps({"op": "subscribe", "channel": "field/red4"}))
        other = receive(ws, lambda m: m["type"] == "field" and m["channel"] == "field/red4")
    assert msg["selected"] == "blue2" and msg["channel"] == "field/blue2"
    p = msg["particles"]
    assert p["n"] == 200 and len(p["x"]) == len(p["y"]) == len(p["a"]) == len(p["w"]) == 200
    assert max(p["x"]) < 10  # the unused entries are not sent
    assert np.mean(p["x"]) == pytest.approx(-0.4, abs=0.05)
    assert msg["status"]["mode"] == "tracking" and msg["status"]["ess"] == pytest.approx(0.7)
    assert msg["status"]["injections"] == 2 and msg["status"]["lastReset"] == "initial at 0.0 s"
    assert other["selected"] == "red4" and "particles" not in other  # red4 has no world model
    assert len(json.dumps(msg)) < 12_000, "one robot's 200 particles and 10 robots must stay a small message"


def test_a_robot_placed_while_paused_moves_in_the_next_message(client):
    with client.websocket_connect("/ws") as ws:
        ws.send_text(json.dumps({"op": "subscribe", "channel": "field"}))
        receive(ws, lambda m: m["type"] == "field")
        client.post("/api/robots/red4/place", json={"x_m": 2.5, "y_m": -1.5, "yaw_deg": 90})
        msg = receive(ws, lambda m: m["type"] == "field" and
                      next(r for r in m["robots"] if r["id"] == "red4")["pose"][0] == pytest.approx(2.5, abs=0.01))
    red4 = next(r for r in msg["robots"] if r["id"] == "red4")
    assert red4["pose"][1] == pytest.approx(-1.5, abs=0.01) and red4["pose"][2] == pytest.approx(math.pi / 2, abs=0.01)
    assert red4["upright"] > 0.99


def test_field_channel_errors_are_replies(client):
    with client.websocket_connect("/ws") as ws:
        for bad, words in [({"channel": "field/blue9"}, ["blue9", "blue1"]),
                           ({"channel": "field", "rate_hz": 500}, ["rate_hz", "60"]),
                           ({"channel": "field/blue1/x"}, ["field/<robot>"])]:
            ws.send_text(json.dumps({"op": "subscribe", **bad}))
            msg = receive(ws, lambda m: m["type"] == "error")
            assert all(w in msg["message"] for w in words), (bad, msg)
        ws.send_text(json.dumps({"op": "ping", "id": 1}))
        assert receive(ws, lambda m: m["type"] == "pong")["id"] == 1


def test_oracle_percepts_of_a_real_cognition_loop_land_on_the_field_through_the_true_pose():
    """The localize scene's robots run their cognition loop on oracle percepts: what the field channel says
    they see, put on the field through their true pose (as the browser does), lies where the goal posts are."""
    ns = f"fo{uuid.uuid4().hex[:8]}"
    app = create_app("localize", shm_namespace=ns)
    with TestClient(app) as c:
        c.post("/api/sim/pause")
        c.post("/api/robots/blue2/place", json={"x_m": 2.0, "y_m": 0.0, "yaw_deg": 0.0})  # facing the +x goal
        c.post("/api/sim/step", json={"ticks": 12})
        posts = {(round(p["x"], 2), round(p["y"], 2)) for p in c.get("/api/field").json()["goal_posts"]}
        with c.websocket_connect("/ws") as ws:
            ws.send_text(json.dumps({"op": "subscribe", "channel": "field/blue2"}))
            for _ in range(50):
                msg = receive(ws, lambda m: m["type"] == "field")
                b2 = next(r for r in msg["robots"] if r["id"] == "blue2")
                if b2.get("sees", {}).get("posts"):
                    break
                c.post("/api/sim/step", json={"ticks": 3})
            c.post("/api/scenes/load", json={"name": "single"})  # the channel goes on with the new scene's robots
            after = receive(ws, lambda m: m["type"] == "field" and m["generation"] > msg["generation"])
            assert [r["id"] for r in after["robots"]] == ["blue1"] and "sees" not in after["robots"][0]
    x, y, a = b2["pose"]
    seen = [(x + math.cos(a) * px - math.sin(a) * py, y + math.sin(a) * px + math.cos(a) * py) for px, py in b2["sees"]["posts"]]
    assert seen, b2
    for sx, sy in seen:
        nearest = min(math.hypot(sx - qx, sy - qy) for qx, qy in posts)
        assert nearest < 0.3 and sx > 4, (seen, posts)


def test_the_world_models_estimate_and_particles_reach_the_field_channel():
    """With the world model in the cognition loop (issue 14), an oracle robot's estimate, ball estimate and
    particles arrive on its field channel, and the estimate is near the truth after a few seconds."""
    # by path: the shared venv's editable install would import a missing subpackage from another checkout
    if not (Path(__file__).resolve().parents[2] / "runtime" / "world" / "world_model.py").exists():
        pytest.skip("the world model has not landed on this branch yet")
    ns = f"fw{uuid.uuid4().hex[:8]}"
    app = create_app("localize", shm_namespace=ns)
    with TestClient(app) as c:
        c.post("/api/sim/pause")
        c.post("/api/sim/step", json={"ticks": 400})  # 4 s: from the sidelines initialisation to the robot's pose
        with c.websocket_connect("/ws") as ws:
            ws.send_text(json.dumps({"op": "subscribe", "channel": "field/blue2"}))
            msg = receive(ws, lambda m: m["type"] == "field")
    b2 = next(r for r in msg["robots"] if r["id"] == "blue2")
    assert {"est", "ball", "sees"} <= set(b2), b2
    assert math.dist(b2["est"]["pose"][:2], b2["pose"][:2]) < 0.5, b2
    p = msg["particles"]
    assert p["n"] > 0 and len(p["x"]) == p["n"] and "mode" in msg["status"]


def test_the_papers_filter_sends_each_hypothesis_covariance_and_particles_none():
    from server.field_view import particles

    z = np.zeros(6)
    base = {"n": 3, "x": np.arange(6.0), "y": z, "a": z, "w": z}
    pf = particles({**base, "pxx": z, "pyy": z, "pxy": z})
    assert "pxx" not in pf and pf["x"] == [0.0, 1.0, 2.0]
    rb = particles({**base, "pxx": np.full(6, 0.04), "pyy": np.full(6, 0.01), "pxy": np.full(6, -0.005)})
    assert rb["pxx"] == [0.04] * 3 and rb["pyy"] == [0.01] * 3 and rb["pxy"] == [-0.005] * 3
