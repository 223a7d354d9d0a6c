"""The walk tuner API against the real app: real MuJoCo walking robot, real shm, presets in a temp folder."""
import shutil
import tomllib
import uuid

import pytest
from fastapi.testclient import TestClient

from runtime.motion.walk_params import DEFAULT_WALK_CONFIG, field_index
from runtime.shm import attach
from server.app import create_app

NS = f"t{uuid.uuid4().hex[:8]}"
R = "/api/walk/blue1"
DEFAULT_T_STEP_S = tomllib.loads(DEFAULT_WALK_CONFIG.read_text())["timing"]["tStep"]


@pytest.fixture(scope="module")
def presets(tmp_path_factory):
    folder = tmp_path_factory.mktemp("walk")
    shutil.copy(DEFAULT_WALK_CONFIG, folder / "default.toml")
    return folder


@pytest.fixture(scope="module")
def client(presets):
    app = create_app("single", shm_namespace=NS)
    app.state.walk_presets_dir = presets
    with TestClient(app) as c:
        c.post("/api/sim/pause")
        yield c


def step(c, ticks):
    assert c.post("/api/sim/step", json={"ticks": ticks}).status_code == 200


def shm_walk(field):
    reader = attach("blue1", "mcm.walk", NS)
    try:
        return float(reader.read()[field])
    finally:
        reader.close()


@pytest.fixture(scope="module")
def walking(client):
    """blue1 walking forward (the stand motion first, then the walk)."""
    r = client.post(f"{R}/drive", json={"vx_m_s": 0.12})
    assert r.status_code == 200 and r.json()["command"][0] == pytest.approx(0.12)
    step(client, 250)
    assert client.get(f"{R}/metrics").json()["walking"]
    return client


def test_schema_lists_every_parameter_with_group_unit_range_and_description(client):
    s = client.get("/api/walk/schema").json()
    keys = {p["key"] for p in s["params"]}
    assert keys == {f"{g}.{n}" for n, (g, _) in field_index().items()}
    assert [g["id"] for g in s["groups"]] == ["timing", "geometry", "limits", "support", "imu", "compensation"]
    t = next(p for p in s["params"] if p["key"] == "timing.tStep")
    assert (t["min"], t["max"], t["unit"], t["type"]) == (0.15, 1.0, "s", "float") and "step period" in t["description"]
    assert next(p for p in s["params"] if p["name"] == "standImuFeedback")["type"] == "bool"


def test_a_standing_robot_has_no_step_period_and_no_odometry_drift(client):
    """Before the first step there is nothing to measure: None (the panel shows "—"), with the reason."""
    step(client, 100)
    m = client.get(f"{R}/metrics").json()
    assert not m["walking"] and not m["fallen"]
    assert m["step_period_s"] is None
    o = m["odometry"]
    assert o["error_m"] is None and o["error_pct"] is None and o["heading_error_deg"] is None
    assert "no step" in o["void"]


def test_a_change_reaches_the_walking_robot_at_its_next_step(walking):
    c = walking
    before = shm_walk("stepHeight")
    r = c.post(f"{R}/params", json={"changes": {"geometry.stepHeight": 0.03}})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["pending"] and "next step" in body["message"] and body["values"]["geometry.stepHeight"] == 0.03
    assert body["changed"] == ["geometry.stepHeight"]
    assert shm_walk("stepHeight") == pytest.approx(before)  # not in the middle of a step
    step(c, 50)  # > one step period
    assert shm_walk("stepHeight") == pytest.approx(0.03)
    p = c.get(f"{R}/params").json()
    assert not p["pending"] and p["active"]["geometry.stepHeight"] == 0.03
    s = c.get(f"{R}/samples").json()
    assert any("stepHeight=0.03" in m["text"] for m in s["markers"]), s["markers"]
    # revert one parameter to the file's value
    r = c.post(f"{R}/revert", json={"keys": ["geometry.stepHeight"]}).json()
    assert r["values"]["geometry.stepHeight"] == 0.022 and r["changed"] == []


def test_out_of_range_and_unknown_values_are_refused_and_the_robot_walks_on(walking):
    c = walking
    before = c.get(f"{R}/params").json()["values"]
    r = c.post(f"{R}/params", json={"changes": {"timing.tStep": 5.0}})
    assert r.status_code == 422
    assert "timing.tStep" in r.json()["detail"] and "allowed range [0.15, 1.0]" in r.json()["detail"]
    r = c.post(f"{R}/params", json={"changes": {"timing.tStepp": 0.3}})
    assert r.status_code == 422 and "unknown walk parameter" in r.json()["detail"]
    assert c.get(f"{R}/params").json()["values"] == before
    steps = c.get(f"{R}/metrics").json()["steps"]
    step(c, 100)
    m = c.get(f"{R}/metrics").json()
    assert m["steps"] > steps and m["params"]["rejected"] >= 2, "a refused change must not stop the robot"


def test_save_as_save_over_with_backup_load_and_diff(walking, presets):
    c = walking
    assert c.post(f"{R}/params", json={"changes": {"geometry.bodyHeight": 0.30}}).status_code == 200
    r = c.post(f"{R}/save", json={"name": "carpet"})
    assert r.status_code == 200 and r.json()["source"] == "carpet"
    saved = tomllib.loads((presets / "carpet.toml").read_text())
    assert saved["geometry"]["bodyHeight"] == 0.30 and saved["timing"]["tStep"] == DEFAULT_T_STEP_S
    assert c.post(f"{R}/save", json={"name": "carpet"}).status_code == 409  # exists: not without overwrite
    assert c.post(f"{R}/params", json={"changes": {"geometry.bodyHeight": 0.29}}).json()["changed"] == ["geometry.bodyHeight"]
    d = c.get(f"{R}/diff").json()
    assert d["file"] == "carpet" and d["differences"] == [{"key": "geometry.bodyHeight", "active": 0.29, "file": 0.30}]
    assert c.post(f"{R}/save", json={"name": "carpet", "overwrite": True}).status_code == 200
    assert tomllib.loads((presets / "carpet.toml").read_text())["geometry"]["bodyHeight"] == 0.29
    assert tomllib.loads((presets / "carpet.toml.bak").read_text())["geometry"]["bodyHeight"] == 0.30
    assert "# Walk parameters" in (presets / "carpet.toml").read_text()  # the file's comments are kept
    names = [p["name"] for p in c.get("/api/walk/presets").json()["presets"]]
    assert names == ["carpet", "default"]
    r = c.post(f"{R}/load", json={"name": "default"}).json()
    assert r["source"] == "default" and r["values"]["geometry.bodyHeight"] == 0.313 and r["changed"] == []


def test_preset_names_cannot_leave_the_folder(client, presets):
    for bad in ("../evil", "..", "a/b", "/etc/passwd", ".hidden", "x" * 65):
        assert client.post(f"{R}/save", json={"name": bad}).status_code == 422, bad
        assert client.post(f"{R}/load", json={"name": bad}).status_code == 422, bad
    assert client.get("/api/walk/presets/..%2F..%2Fpyproject").status_code in (400, 404, 422)  # 400: server/security.py
    assert client.get("/api/walk/presets/nope").status_code == 404
    assert not (presets.parent / "evil.toml").exists() and sorted(p.name for p in presets.iterdir()
                                                                    if p.suffix == ".toml") <= ["carpet.toml", "default.toml"]


def test_ab_switch_swaps_the_active_parameters(walking, presets):
    c = walking
    text = (presets / "default.toml").read_text().replace("stepHeight = 0.022", "stepHeight = 0.035")
    (presets / "high.toml").write_text(text)
    assert c.post(f"{R}/ab", json={"a": "default", "b": "high"}).json() == {"a": "default", "b": "high", "active": None}
    r = c.post(f"{R}/ab/switch", json={"to": "b"}).json()
    assert r["ab"]["active"] == "b" and r["source"] == "high" and r["values"]["geometry.stepHeight"] == 0.035
    assert r["message"] == "B: accepted geometry.stepHeight; applies at the next step"  # only what changed
    step(c, 50)
    assert shm_walk("stepHeight") == pytest.approx(0.035)
    r = c.post(f"{R}/ab/switch", json={}).json()  # toggles back
    assert r["ab"]["active"] == "a" and r["values"]["geometry.stepHeight"] == 0.022
    assert r["message"] == "A: accepted geometry.stepHeight; applies at the next step"
    r = c.post(f"{R}/revert", json={}).json()  # "↺ all" with nothing changed
    assert r["message"].startswith("no parameter changed")
    step(c, 50)
    assert shm_walk("stepHeight") == pytest.approx(0.022)
    assert c.post(f"{R}/ab", json={"a": "default", "b": "missing"}).status_code == 404


def test_drive_metrics_samples_and_a_scripted_pattern(walking):
    c = walking
    c.post(f"{R}/drive", json={"vx_m_s": 0.15})
    c.post(f"{R}/metrics/reset")
    c.get(f"{R}/samples")  # someone looks: samples are recorded from now on
    step(c, 300)
    m = c.get(f"{R}/metrics").json()
    assert m["command"][0] == pytest.approx(0.15) and m["achieved"][0] > 0.05 and m["falls"] == 0
    assert m["step_period_s"] == pytest.approx(DEFAULT_T_STEP_S, abs=1e-6)
    assert m["odometry"]["distance_m"] > 0.15 and m["odometry"]["error_m"] < 0.5 * m["odometry"]["distance_m"]
    s = c.get(f"{R}/samples").json()
    cols = s["columns"]
    assert len(cols["t"]) >= 250 and set(cols) == {f["name"] for f in s["fields"]}
    assert max(cols["zLeft"]) > 0.01 and max(cols["zRight"]) > 0.01  # both feet swing
    assert any(v > 0.05 for v in cols["achX"])
    later = c.get(f"{R}/samples", params={"since_tick": s["last_tick"]}).json()
    assert later["columns"]["t"] == []  # nothing new while paused
    r = c.post(f"{R}/pattern", json={"name": "random", "seconds": 4, "seed": 7}).json()
    assert r["name"] == "random"
    first = r["command"]
    step(c, 250)
    m = c.get(f"{R}/metrics").json()
    assert m["pattern"]["command"] != first  # a new random command after 2 s
    step(c, 200)
    assert c.get(f"{R}/metrics").json()["pattern"] is None  # done after 4 s
    assert c.post(f"{R}/pattern", json={"name": "moonwalk"}).status_code == 422


def test_push_makes_it_fall_and_reset_stands_it_up(walking):
    c = walking
    c.post(f"{R}/metrics/reset")
    assert c.post(f"{R}/push", json={"impulse_n_s": 12, "direction_deg": 0}).status_code == 200
    step(c, 150)
    m = c.get(f"{R}/metrics").json()
    assert m["falls"] == 1 and m["fallen"] and m["since_last_fall_s"] > 0
    # fallen: no step period (not a negative one) and no drift (the torso moved in the fall, not by walking)
    assert m["step_period_s"] is None
    assert m["odometry"]["error_m"] is None and m["odometry"]["error_pct"] is None and "fallen" in m["odometry"]["void"]
    for _ in range(4):  # through the get-up: never a negative period, never a drift
        step(c, 100)
        m = c.get(f"{R}/metrics").json()
        assert m["step_period_s"] is None or m["step_period_s"] > 0, m
        assert m["walking"] or m["odometry"]["error_pct"] is None, m
    assert c.post(f"{R}/reset", json={}).status_code == 200
    step(c, 200)
    m = c.get(f"{R}/metrics").json()
    assert m["state"] == "stance" and not m["fallen"]
    assert c.get("/api/robots/blue1").json()["upright"] > 0.95
    # the reset robot walks again when driven; stop and drive at once: it keeps walking
    c.post(f"{R}/drive", json={"vx_m_s": 0.1})
    step(c, 250)
    m = c.get(f"{R}/metrics").json()
    assert m["walking"] and m["steps"] > 2 and m["falls"] == 0
    assert m["step_period_s"] == pytest.approx(DEFAULT_T_STEP_S, abs=1e-6) and m["odometry"]["error_m"] is not None
    c.post(f"{R}/stop")
    step(c, 5)
    c.post(f"{R}/drive", json={"vx_m_s": 0.1})
    step(c, 150)
    steps = c.get(f"{R}/metrics").json()["steps"]
    step(c, 100)
    m = c.get(f"{R}/metrics").json()
    assert m["state"] == "walk" and m["walking"] and m["steps"] > steps
    c.post(f"{R}/stop")
