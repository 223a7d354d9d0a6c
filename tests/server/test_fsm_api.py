"""The FSM REST API and the fsm/<robot> stream against the real app (real MuJoCo world, real websocket), on
robots whose software runs the stand-in behaviour of tests/server/fsm_demo.py (real runtime.fsm machines
with UPenn's 2013 graphs, ticked inside the simulation tick; its script says when each transition comes)."""
import json
import uuid

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from tests.server.fsm_demo import BODY_TRANSITIONS, attach

NS = f"t{uuid.uuid4().hex[:8]}"


@pytest.fixture(scope="module")
def client():
    app = create_app("single", shm_namespace=NS)
    with TestClient(app) as c:
        c.app_session = app.state.session
        attach(c.app_session)
        yield c


@pytest.fixture(autouse=True)
def clean(client):
    client.post("/api/sim/pause")
    client.delete("/api/fsm/breakpoints")
    yield
    client.delete("/api/fsm/breakpoints")


def fsm(client, robot="blue1"):
    r = client.get(f"/api/robots/{robot}/fsm")
    assert r.status_code == 200, r.text
    return r.json()


def state(client, machine):
    return fsm(client)["machines"][machine]["status"]["state"]


def run_until(client, machine, target, max_ticks=800):
    """Step until `machine` is in `target` (a few ticks at a time)."""
    for _ in range(max_ticks // 10):
        if state(client, machine) == target:
            return
        client.post("/api/sim/step", json={"ticks": 10})
    raise AssertionError(f"{machine} never reached {target}; it is in {state(client, machine)}")


def test_graphs_are_the_declared_machines_with_their_live_state(client):
    f = fsm(client)
    assert f["order"] == ["game", "body", "head"]
    body = f["machines"]["body"]["graph"]
    assert body["initial"] == "bodyIdle"
    assert {(t["from"], t["event"], t["to"]) for t in body["transitions"]} == set(BODY_TRANSITIONS)
    assert "bodyObstacleAvoid" in body["states"] and "walkKick" in body["events"]
    run_until(client, "game", "gamePlaying")
    f = fsm(client)
    game = f["machines"]["game"]["status"]
    assert [(h["from"], h["event"], h["to"]) for h in game["history"]] == [
        ("gameInitial", "ready", "gameReady"), ("gameReady", "set", "gameSet"), ("gameSet", "playing", "gamePlaying")]
    assert [h["seq"] for h in game["history"]] == [1, 2, 3] and game["count"] == 3
    assert game["time_in"]["gameReady"] == pytest.approx(1.0, abs=0.011)
    assert game["time_in_state"] == pytest.approx(f["time_s"] - game["since"], abs=1e-6)
    # the Game FSM forced Body: recorded as set_state
    body_hist = f["machines"]["body"]["status"]["history"]
    assert ("bodyStop", "set_state", "bodyStart") in [(h["from"], h["event"], h["to"]) for h in body_hist]
    since = body_hist[-2]["seq"]
    part = client.get("/api/robots/blue1/fsm", params={"since": since}).json()["machines"]["body"]["status"]["history"]
    assert [h["seq"] for h in part] == [since + 1]


def test_trigger_values_are_kept_with_the_transition(client):
    run_until(client, "body", "bodyKick")
    kick = fsm(client)["machines"]["body"]["status"]["history"][-1]
    assert (kick["from"], kick["event"], kick["to"]) == ("bodyApproach", "kick", "bodyKick")
    assert kick["values"] == {"ball_x": 0.16, "ball_y": -0.04}


def test_forcing_a_state_applies_on_the_next_tick(client):
    r = client.post("/api/robots/blue1/fsm/head/state", json={"state": "headSweep"})
    assert r.status_code == 200, r.text
    assert r.json()["pending"] == "headSweep"
    assert fsm(client)["machines"]["head"]["status"]["pending"] == "headSweep"
    client.post("/api/sim/step")
    st = fsm(client)["machines"]["head"]["status"]
    assert st["state"] == "headSweep" and st["pending"] is None
    assert st["history"][-1]["event"] == "set_state"


def test_sending_an_event_takes_its_transition(client):
    client.post("/api/robots/blue1/fsm/head/state", json={"state": "headScan"})
    client.post("/api/sim/step")
    r = client.post("/api/robots/blue1/fsm/head/event", json={"event": "ball", "values": {"ball_r": 1.5}}).json()
    assert r["leads_to"] == "headTrack"
    client.post("/api/sim/step")
    last = fsm(client)["machines"]["head"]["status"]["history"][-1]
    assert (last["from"], last["event"], last["to"], last["values"]) == ("headScan", "ball", "headTrack", {"ball_r": 1.5})
    # an event the current state has no transition on is accepted, said to go nowhere, and dropped
    r = client.post("/api/robots/blue1/fsm/head/event", json={"event": "done"}).json()
    assert r["leads_to"] is None and "dropped" in r["message"]


@pytest.mark.parametrize("path, body, status, valid_has", [
    ("/api/robots/blue1/fsm/body/state", {"state": "bodyFly"}, 422, "bodyKick"),
    ("/api/robots/blue1/fsm/body/event", {"event": "jump"}, 422, "kick"),
    ("/api/robots/blue1/fsm/legs/state", {"state": "bodyKick"}, 404, "body"),
    ("/api/robots/blue1/fsm/legs/event", {"event": "kick"}, 404, "head"),
])
def test_bad_input_is_refused_with_the_valid_values(client, path, body, status, valid_has):
    r = client.post(path, json=body)
    assert r.status_code == status, r.text
    detail = r.json()["detail"]
    assert valid_has in detail["valid"] and valid_has in detail["message"]
    assert (body.get("state") or body.get("event")) in detail["message"] or "legs" in detail["message"]


def test_unknown_robot_and_robot_without_behaviour(client):
    r = client.get("/api/robots/red9/fsm")
    assert r.status_code == 404 and "blue1" in r.json()["detail"]
    s = client.app_session
    sw = s.software["blue1"]
    saved = sw.behaviour
    s.call(lambda w: setattr(sw, "behaviour", None))
    try:
        for r in (client.get("/api/robots/blue1/fsm"),
                  client.post("/api/robots/blue1/fsm/body/state", json={"state": "bodyKick"}),
                  client.post("/api/fsm/breakpoints", json={"robot": "blue1", "machine": "body", "state": "bodyKick"})):
            assert r.status_code == 409, r.text
            assert "runs no behaviour" in json.dumps(r.json()["detail"])
    finally:
        s.call(lambda w: setattr(sw, "behaviour", saved))
    assert fsm(client)["version"] > 1  # the behaviour came back: a new version, graphs to fetch again


@pytest.mark.parametrize("body, where", [
    ({"machine": "body"}, "either state"),
    ({"machine": "body", "state": "bodyKick", "event": "kick"}, "not both"),
    ({"machine": "legs", "state": "bodyKick"}, "machines: game, body, head"),
    ({"machine": "body", "state": "bodyFly"}, "bodyPosition"),
    ({"machine": "body", "event": "jump"}, "walkKick"),
    ({"robot": "red9", "machine": "body", "state": "bodyKick"}, "blue1"),
])
def test_bad_breakpoints_are_refused_saying_what_is_valid(client, body, where):
    r = client.post("/api/fsm/breakpoints", json=body)
    assert r.status_code == 422, r.text
    assert where in json.dumps(r.json()["detail"])
    assert client.get("/api/fsm/breakpoints").json()["breakpoints"] == []


def test_a_breakpoint_on_entering_a_state_pauses_at_the_end_of_that_tick(client):
    bp = client.post("/api/fsm/breakpoints", json={"robot": "blue1", "machine": "body", "state": "bodyKick"}).json()
    assert client.post("/api/fsm/breakpoints", json={"robot": "blue1", "machine": "body", "state": "bodyKick"}).json()["id"] == bp["id"]
    client.post("/api/sim/speed", json={"factor": "max"})
    client.post("/api/sim/play")
    try:
        import time
        deadline = time.time() + 60
        while client.get("/api/sim").json()["running"] and time.time() < deadline:
            time.sleep(0.02)
    finally:
        client.post("/api/sim/pause")
        client.post("/api/sim/speed", json={"factor": 1})
    status = client.get("/api/sim").json()
    f = fsm(client)
    assert f["machines"]["body"]["status"]["state"] == "bodyKick"
    assert f["machines"]["body"]["status"]["time_in_state"] == pytest.approx(0.01, abs=1e-6)  # paused in the tick it entered
    hit = client.get("/api/fsm/breakpoints").json()["last_hit"]
    assert hit["breakpoint"]["id"] == bp["id"] and hit["breakpoint"]["hits"] >= 1
    assert hit["tick"] == status["tick"] and hit["robot"] == "blue1" and hit["machine"] == "body"
    assert (hit["transition"]["from"], hit["transition"]["to"]) == ("bodyApproach", "bodyKick")
    ev = client.get("/api/events").json()[-1]
    assert ev["message"] == hit["message"] and "bodyKick" in ev["message"] and ev["robot"] == "blue1"


def test_a_breakpoint_on_an_event_stops_a_long_step(client):
    client.post("/api/fsm/breakpoints", json={"robot": "any", "machine": "head", "event": "timeout"})
    t0 = client.get("/api/sim").json()["tick"]
    reached = client.post("/api/sim/step", json={"ticks": 2000}).json()["tick"]
    assert t0 < reached < t0 + 2000, "the step did not stop at the breakpoint"
    hit = client.get("/api/fsm/breakpoints").json()["last_hit"]
    assert hit["tick"] == reached and hit["transition"]["event"] == "timeout" and hit["machine"] == "head"
    # removed: the same step now runs its whole length
    bps = client.get("/api/fsm/breakpoints").json()["breakpoints"]
    assert client.delete(f"/api/fsm/breakpoints/{bps[0]['id']}").status_code == 200
    assert client.delete(f"/api/fsm/breakpoints/{bps[0]['id']}").status_code == 404
    t1 = client.post("/api/sim/step", json={"ticks": 300}).json()["tick"]
    assert t1 == reached + 300


def test_the_stream_sends_states_and_numbered_transitions(client):
    with client.websocket_connect("/ws") as ws:
        ws.send_text(json.dumps({"op": "subscribe", "channel": "fsm/blue1", "rate_hz": 30}))
        assert json.loads(ws.receive_text())["type"] == "subscribed"
        first = json.loads(ws.receive_text())  # at once, though paused
        assert first["type"] == "fsm" and first["behaviour"] and set(first["machines"]) == {"game", "body", "head"}
        seqs = {m: [t["seq"] for t in st["recent"]] for m, st in first["machines"].items()}
        for m, s in seqs.items():
            assert s == list(range(s[0], s[0] + len(s))) and s[-1] == first["machines"][m]["count"]
        before = first["machines"]["body"]["count"]
        client.post("/api/sim/step", json={"ticks": 150})
        for _ in range(50):
            msg = json.loads(ws.receive_text())
            if msg.get("type") == "fsm" and msg["machines"]["body"]["count"] > before:
                break
        else:
            raise AssertionError("no frame with the new transitions")
        recent = msg["machines"]["body"]["recent"]
        assert recent[-1]["seq"] == msg["machines"]["body"]["count"]
        assert any(t["seq"] == before + 1 for t in recent)
        ws.send_text(json.dumps({"op": "subscribe", "channel": "fsm/nobody"}))
        for _ in range(50):
            err = json.loads(ws.receive_text())
            if err["type"] == "error":
                break
        assert "unknown robot 'nobody'" in err["message"] and "blue1" in err["message"]
