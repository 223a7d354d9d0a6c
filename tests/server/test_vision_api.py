"""The vision frames and the colortable tool over REST and the websocket, on a real session whose robots
run their vision on rendered frames (scene `vision`): frames are kept while watched, a pixel reads as
the frame's bytes say, marking the ball on an empty table makes its pixels orange, a saved and applied
table makes the robot see the ball, and every kind of bad input gets one message and changes nothing."""
import json
import struct
import time
import uuid

import numpy as np
import pytest
from fastapi.testclient import TestClient

from runtime.vision.colortable import LUT_SIZE, Colortable
from runtime.vision.labels import FIELD, ORANGE
from server.app import create_app


@pytest.fixture(scope="module")
def tables_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("colortables")
    Colortable(np.zeros(LUT_SIZE, np.uint8)).write(d / "empty.raw", source="test: no colour")
    (d / "broken.raw").write_bytes(b"\x01" * 1000)  # not a colortable
    return d


@pytest.fixture(scope="module")
def client(tables_dir):
    mp = pytest.MonkeyPatch()
    mp.setenv("TOUCHLINE_COLORTABLE_DIR", str(tables_dir))
    app = create_app("vision", shm_namespace=f"tv{uuid.uuid4().hex[:6]}")
    with TestClient(app) as c:
        yield c
    mp.undo()


def parse(data: bytes):
    n = struct.unpack("<I", data[:4])[0]
    header = json.loads(data[4:4 + n])
    payload = data[4 + n:]
    parts = {p["name"]: payload[p["offset"]:p["offset"] + p["length"]] for p in header["parts"]}
    return header, parts


def ball_pixel(parts, h, bit=ORANGE) -> tuple[int, int]:
    """The image pixel nearest the middle of the `bit` pixels the shipped colortable finds in a frame."""
    from runtime.vision.label import label_a
    from sim.colortable_training import default_colortable

    yuyv = np.frombuffer(parts["yuyv"], np.uint8).reshape(h["height"], 2 * h["width"])
    ys, xs = np.nonzero(label_a(yuyv, default_colortable()) & bit)
    assert len(xs) > 10, f"no {bit!r} in the frame"
    i = np.argsort((xs - np.median(xs)) ** 2 + (ys - np.median(ys)) ** 2)[0]
    return int(xs[i]) * 2, int(ys[i]) * 2


def watch_frames(client, robot="blue1", frames=6, camera="any"):
    """Subscribe to the robot's vision while the simulation runs; the last frame's header and parts."""
    got = []
    with client.websocket_connect("/ws") as ws:
        ws.send_text(json.dumps({"op": "subscribe", "channel": f"vision/{robot}/{camera}", "rate_hz": 30}))
        client.post("/api/sim/play", json={})
        deadline = time.time() + 90
        while len(got) < frames and time.time() < deadline:
            msg = ws.receive()
            if msg.get("bytes"):
                got.append(parse(msg["bytes"]))
        client.post("/api/sim/pause", json={})
    assert len(got) >= frames, f"only {len(got)} vision frames arrived"
    return got


def test_a_watched_robot_streams_its_frames_with_percepts_and_rejections(client):
    got = watch_frames(client, frames=8)
    cams = {h["camera"] for h, _ in got}
    assert cams == {"top", "bottom"}, cams  # the robot alternates (switchFreq 2)
    for h, parts in got:
        assert h["command_name"] == "alternate" and h["switch_freq"] == 2
        assert len(parts["yuyv"]) == 2 * h["width"] * h["height"]
        assert len(parts["labelA"]) == (h["width"] // 2) * (h["height"] // 2)
        assert set(h["percepts"]) == {"ball", "goal", "line", "corner", "spot"}
        for r in h["rejected"]:
            assert r["text"].startswith(r["check"]) and len(r["box"]) == 4
    assert any(h["percepts"]["ball"]["detect"] == 1 for h, _ in got), [  # the ball 0.5 m ahead
        (h["camera"], [r["text"] for r in h["rejected"] if r["detector"] == "ball"]) for h, _ in got]
    status = client.get("/api/robots/blue1/vision").json()
    assert status["colortable"] == "colortable" and len(status["frames"]) >= 8
    # nobody watches any more: after a tick the robot's vision has no hook (nothing is recorded)
    s = client.app.state.session
    vision = s.software["blue1"].cognition.vision
    client.post("/api/sim/step", json={"ticks": 3})
    assert vision.on_result is None and "blue1" not in s.vision_debug.watchers


def test_a_pixel_reads_as_the_frame_bytes_say_and_outside_is_refused(client):
    watch_frames(client, frames=3)
    frames = client.post("/api/robots/blue1/vision/freeze").json()
    seq = frames[-1]["seq"]
    h, parts = parse(client.get(f"/api/robots/blue1/vision/frames/{seq}").content)
    yuyv = np.frombuffer(parts["yuyv"], np.uint8).reshape(h["height"], 2 * h["width"])
    x, y = 101, 37
    p = client.get(f"/api/robots/blue1/vision/frames/{seq}/pixel", params={"x": x, "y": y}).json()
    q = [int(c) for c in yuyv[y, (x // 2) * 4:(x // 2) * 4 + 4]]
    assert (p["Y"], p["U"], p["V"], p["Y0"]) == (q[2], q[1], q[3], q[0])
    assert p["index"] == ((q[0] >> 2) << 12) | ((q[1] >> 2) << 6) | (q[3] >> 2)
    la = np.frombuffer(parts["labelA"], np.uint8).reshape(h["height"] // 2, h["width"] // 2)
    assert p["labelA"] == la[y // 2, x // 2]
    r = client.get(f"/api/robots/blue1/vision/frames/{seq}/pixel", params={"x": h["width"], "y": 0})
    assert r.status_code == 422 and "outside" in r.json()["detail"]
    r = client.get("/api/robots/blue1/vision/frames/1/pixel", params={"x": 0, "y": 0})
    assert r.status_code == 404 and "not kept" in r.json()["detail"]


def test_marking_the_ball_on_an_empty_table_and_applying_it_makes_the_robot_see_it(client):
    assert client.post("/api/colortables/empty/apply", json={"robots": ["blue1"]}).json()["robots"] == {"blue1": "ok"}
    client.post("/api/robots/blue1/vision/camera", json={"command": "bottom"})  # the ball 0.5 m ahead is in it
    got = watch_frames(client, frames=4, camera="bottom")
    h, parts = got[-1]
    assert h["colortable"] == "empty" and h["percepts"]["ball"]["detect"] == 0
    seq = client.post("/api/robots/blue1/vision/freeze").json()[-1]["seq"]
    h, parts = parse(client.get(f"/api/robots/blue1/vision/frames/{seq}").content)
    assert h["camera"] == "bottom"
    # where the ball is (the test's oracle, not the tool's input): the shipped table's orange in label A
    bx, by = ball_pixel(parts, h)
    fx, fy = ball_pixel(parts, h, FIELD)
    state = client.post("/api/colortables/editor/new").json()
    assert state["entries"] == {}
    state = client.post("/api/colortables/editor/region", json={"robot": "blue1", "seq": seq, "x": bx,
                                                                "y": by, "threshold": 14, "label": "orange"}).json()
    assert state["samples"]["orange"] > 20 and state["entries"]["orange"] > 0
    png = client.get(f"/api/colortables/editor/preview/blue1/{seq}.png")
    assert png.status_code == 200 and png.content[:4] == b"\x89PNG"
    state = client.post("/api/colortables/editor/region", json={"robot": "blue1", "seq": seq, "x": fx, "y": fy,
                                                                "threshold": 10, "label": "field"}).json()
    assert state["entries"].get("field", 0) > 0
    assert client.post("/api/colortables/editor/save", json={"name": "mine"}).status_code == 200
    assert client.post("/api/colortables/mine/apply", json={"robots": "all"}).json()["robots"]["blue1"] == "ok"
    got = watch_frames(client, frames=3, camera="bottom")
    assert got[-1][0]["colortable"] == "mine"
    assert got[-1][0]["percepts"]["ball"]["detect"] == 1, [r["text"] for r in got[-1][0]["rejected"]]
    saved = Colortable.read(client.app.state.colortable_tool.store.path("mine"))
    assert saved.entries().get("orange", 0) > 0 and saved.lut[saved.lut != 0].size > 0
    client.post("/api/robots/blue1/vision/camera", json={"command": "alternate"})


def test_undo_redo_and_bad_input_change_nothing(client, tables_dir):
    watch_frames(client, frames=2, camera="any")
    seq = client.post("/api/robots/blue1/vision/freeze").json()[-1]["seq"]
    client.post("/api/colortables/editor/new")
    r = client.post("/api/colortables/editor/undo")
    assert r.status_code == 409 and r.json()["detail"] == "nothing to undo"
    r = client.post("/api/colortables/editor/save", json={"name": "nothing"})
    assert r.status_code == 422 and "training set is empty" in r.json()["detail"]
    assert not (tables_dir / "nothing.raw").exists()
    a = client.post("/api/colortables/editor/rect", json={"robot": "blue1", "seq": seq, "box": [0, 200, 40, 239],
                                                          "label": "field"}).json()
    before = a["version"]
    for body, word in (({"robot": "blue1", "seq": seq, "x": -1, "y": 5, "label": "orange"}, "outside"),
                       ({"robot": "blue1", "seq": seq, "x": 5, "y": 5, "label": "purple"}, "unknown class"),
                       ({"robot": "blue1", "seq": seq, "x": 5, "y": 5, "label": "orange", "threshold": 500}, "threshold"),
                       ({"robot": "blue1", "seq": 10**9, "x": 5, "y": 5, "label": "orange"}, "not kept")):
        r = client.post("/api/colortables/editor/region", json=body)
        assert r.status_code in (404, 422) and word in r.json()["detail"], r.json()
    assert client.get("/api/colortables/editor").json()["version"] == before
    for name in ("../etc/passwd", "a/b", "x.raw", ""):
        r = client.post("/api/colortables/editor/save", json={"name": name})
        assert r.status_code == 422 and "not allowed" in r.json()["detail"], (name, r.json())
    r = client.post("/api/colortables/editor/load", json={"name": "broken"})
    assert r.status_code == 422 and "1000 bytes" in r.json()["detail"] and str(tables_dir) not in r.json()["detail"]
    assert client.get("/api/colortables/editor").json()["version"] == before
    r = client.post("/api/colortables/broken/apply", json={"robots": "all"})
    assert r.status_code == 422
    assert client.get("/api/colortables").json()["robots"]["blue1"] != "broken"
    u = client.post("/api/colortables/editor/undo").json()
    assert u["strokes"] == 0 and u["redo"] == 1 and u["entries"] == {}
    d = client.post("/api/colortables/editor/redo").json()
    assert d["strokes"] == 1 and d["entries"] == a["entries"]
    # save twice: the second keeps the first as .bak
    assert client.post("/api/colortables/editor/save", json={"name": "twice"}).status_code == 200
    client.post("/api/colortables/editor/undo")
    client.post("/api/colortables/editor/region", json={"robot": "blue1", "seq": seq, "x": 5, "y": 5, "label": "white"})
    assert client.post("/api/colortables/editor/save", json={"name": "twice"}).status_code == 200
    bak = tables_dir / "twice.raw.bak"
    assert bak.exists() and bak.read_bytes() != (tables_dir / "twice.raw").read_bytes()
    assert (tables_dir / "twice.toml.bak").exists()


def test_unknown_robots_tables_and_channels_are_told_so(client):
    r = client.get("/api/robots/nobody/vision")
    assert r.status_code == 404 and "unknown robot" in r.json()["detail"]
    r = client.post("/api/colortables/score", json={"table": "no_such_table"})
    assert r.status_code == 404 and "no colortable named" in r.json()["detail"]
    r = client.post("/api/colortables/empty/apply", json={"robots": ["nobody"]})
    assert r.status_code == 404 and "unknown robot" in r.json()["detail"]
    with client.websocket_connect("/ws") as ws:
        ws.send_text(json.dumps({"op": "subscribe", "channel": "vision/blue1/left"}))
        reply = ws.receive_json()
        assert reply["type"] == "error" and "unknown camera 'left'" in reply["message"]
