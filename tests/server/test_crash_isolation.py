"""Crash isolation: a fault injected into each kind of module a robot runs (found from the robot's
software, so modules added later are covered: motion, walk, cognition and vision today) stops only
that robot; the fault is an error event with its traceback (REST /api/events and the websocket
events channel); the world and the other robot go on; restarting revives the robot. Real app,
real MuJoCo world with vision (scene `vision`: two robots with their cognition loop)."""
import dataclasses
import json
import uuid

import pytest
from fastapi.testclient import TestClient

from server.app import create_app

SKIP_FIELDS = {"runtime", "blackboard", "controller", "perception"}


def fault_points(software) -> list[tuple[str, object, str]]:
    """(kind, object, method) for every module of a robot's software that runs every tick or frame."""
    points, seen = [], set()

    def add(_where, obj):
        kind = type(obj).__name__.lower()  # the module's class: motion, walk, cognition, vision, ...
        for method in ("update", "tick", "process"):
            if callable(getattr(obj, method, None)) and id(obj) not in seen:
                seen.add(id(obj))
                points.append((kind, obj, method))
                return

    for module in software.runtime.modules:
        add(type(module).__name__.lower(), module)
    for f in dataclasses.fields(software):
        value = getattr(software, f.name)
        if f.name not in SKIP_FIELDS and value is not None:
            add(f.name, value)
            for name, inner in vars(value).items():  # e.g. the cognition loop's vision pipeline
                if type(inner).__module__.startswith("runtime.") and not isinstance(inner, type):
                    if any(callable(getattr(inner, m, None)) for m in ("update", "process")) and \
                            type(inner).__name__ not in ("Blackboard", "SimRobot"):
                        add(f"{f.name}.{name}", inner)
    return points


@pytest.fixture(scope="module")
def client():
    app = create_app("vision", shm_namespace=f"t{uuid.uuid4().hex[:8]}")
    with TestClient(app) as c:
        c.post("/api/sim/pause")
        yield c


def test_a_fault_in_each_kind_of_module_isolates_that_robot(client):
    s = client.app.state.session
    victim, other = s.world.robot_ids[0], s.world.robot_ids[1]
    kinds = s.call(lambda w: [k for k, _, _ in fault_points(s.software[victim])])
    assert {"motion", "walk", "cognition", "vision"} <= set(kinds), kinds
    with client.websocket_connect("/ws") as ws:
        ws.send_text(json.dumps({"op": "subscribe", "channel": "events"}))
        for kind in kinds:
            marker = f"injected fault in {kind} {uuid.uuid4().hex[:6]}"

            def inject(w, kind=kind, marker=marker):
                software = s.software.restart(victim)  # fresh software (revives the previous fault)
                _, obj, method = next(p for p in fault_points(software) if p[0] == kind)

                def boom(*a, **k):
                    raise RuntimeError(marker)
                setattr(obj, method, boom)
                # walking, so that every module runs (the walk only while walking; cognition every 3rd tick)
                software.motion.request("walk")
                software.motion.set_velocity(0.1, 0.0, 0.0)
            s.call(inject)
            t0 = client.get("/api/sim").json()["tick"]
            for _ in range(20):  # until the module runs (a fresh motion stands up before it walks)
                client.post("/api/sim/step", json={"ticks": 30})
                if not s.call(lambda w: s.software.running(victim)):
                    break
            client.post("/api/sim/step", json={"ticks": 30})
            assert client.get("/api/sim").json()["tick"] > t0 + 30  # the world went on
            assert s.call(lambda w: (s.software.running(victim), s.software.running(other))) == (False, True), kind
            events = client.get("/api/events").json()
            ev = next((e for e in events if marker in (e.get("detail") or "") or marker in e["message"]), None)
            assert ev is not None, (kind, events[-3:])
            assert ev["level"] == "error" and ev["robot"] == victim and f"{victim} stopped" in ev["message"]
            assert "Traceback" in ev["detail"] and "boom" in ev["detail"]
            while True:  # the same event, live, in the dashboard's events channel
                msg = json.loads(ws.receive_text())
                if msg.get("type") == "event" and marker in msg.get("message", ""):
                    break
    s.call(lambda w: s.software.restart(victim))
    client.post("/api/sim/step", json={"ticks": 5})
    assert s.call(lambda w: s.software.running(victim)) and client.get("/api/health").json()["ok"]
