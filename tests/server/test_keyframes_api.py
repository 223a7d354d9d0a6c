"""The keyframe editor's API against the real app: files in a temporary keyframes folder, a real
MuJoCo world (scene `single`), live trials stepped with the session, the ghost's kinematics."""
import shutil
import time
import tomllib
import uuid
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from runtime.motion.keyframes import KEYFRAMES_DIR, load_motion, mirror_motion, motion_from_dict
from runtime.nao import JOINT_NAMES, JOINTS
from server.app import create_app

NS = f"t{uuid.uuid4().hex[:8]}"


@pytest.fixture(scope="module")
def kdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("keyframes")
    for name in ("stand", "getup_front", "kick_front_left"):
        shutil.copy(KEYFRAMES_DIR / f"{name}.toml", d)
    return d


@pytest.fixture(scope="module")
def client(kdir):
    app = create_app("single", shm_namespace=NS)
    app.state.keyframe_dir = kdir
    with TestClient(app) as c:
        c.post("/api/sim/pause")
        yield c


def motion_with(angles_deg: dict, name="t_edit", duration_s=0.5):
    return {"name": name, "description": "test", "frames": [
        {"duration_s": duration_s, "interpolation": "cosine", "angles_deg": angles_deg}]}


def test_list_and_get(client):
    names = [m["name"] for m in client.get("/api/keyframes").json()]
    assert names == ["getup_front", "kick_front_left", "stand"]
    r = client.get("/api/keyframes/stand").json()
    assert r["motion"]["frames"][0]["angles_deg"]["LKneePitch"] == 40.0 and r["problems"] == []
    assert client.get("/api/keyframes/nope").status_code == 404


@pytest.mark.parametrize("bad", ["..%2F..%2Fetc%2Fpasswd", "..", "a.b", "x%00y", "%2Ftmp%2Fx"])
def test_names_cannot_reach_outside_the_folder(client, kdir, bad):
    before = sorted(p.name for p in kdir.iterdir())
    for method, path, body in [("GET", f"/api/keyframes/{bad}", None),
                               ("PUT", f"/api/keyframes/{bad}", {"motion": motion_with({}, name="x")}),
                               ("DELETE", f"/api/keyframes/{bad}", None),
                               ("POST", f"/api/keyframes/stand/rename", {"new_name": bad.replace("%2F", "/")}),
                               ("POST", f"/api/keyframes/stand/duplicate", {"new_name": "../../evil"})]:
        r = client.request(method, path, json=body)
        assert r.status_code in (400, 404, 405, 409, 422), (method, path, r.status_code, r.text)  # 400: server/security.py
    assert sorted(p.name for p in kdir.iterdir()) == before
    assert not (kdir.parent / "evil.toml").exists()


def test_save_load_rename_duplicate_delete(client, kdir):
    m = motion_with({"LKneePitch": 50.0, "LShoulderRoll": 20.0}, name="t_save")
    r = client.put("/api/keyframes/t_save", json={"motion": m, "create": True})
    assert r.status_code == 200, r.text
    assert load_motion(kdir / "t_save.toml").frames[0].angles_deg == {"LShoulderRoll": 20.0, "LKneePitch": 50.0}
    assert client.put("/api/keyframes/t_save", json={"motion": m, "create": True}).status_code == 409
    assert client.post("/api/keyframes/t_save/duplicate", json={"new_name": "t_copy"}).status_code == 200
    assert load_motion(kdir / "t_copy.toml").name == "t_copy"
    assert client.post("/api/keyframes/t_copy/rename", json={"new_name": "t_moved"}).status_code == 200
    assert not (kdir / "t_copy.toml").exists() and load_motion(kdir / "t_moved.toml").name == "t_moved"
    assert client.post("/api/keyframes/t_moved/rename", json={"new_name": "t_save"}).status_code == 409
    assert client.delete("/api/keyframes/t_moved").json()["deleted"]
    assert not (kdir / "t_moved.toml").exists() and (kdir / "t_moved.toml.bak").exists()
    # a name in the body that differs from the URL is refused
    assert client.put("/api/keyframes/other", json={"motion": m}).status_code == 422


def test_invalid_motion_is_refused_with_frame_and_joint(client, kdir):
    m = motion_with({"LKneePitch": 200.0}, name="t_bad")
    m["frames"].append({"duration_s": -1, "angles_deg": {"HeadYaw": 0.0}})
    r = client.post("/api/keyframes/validate", json={"motion": m}).json()
    assert not r["ok"]
    where = {(p["frame"], p["joint"], p["key"]) for p in r["problems"]}
    assert (1, "LKneePitch", "angles_deg") in where or (1, "LKneePitch", None) in where
    assert any(p["frame"] == 2 and p["key"] == "duration_s" for p in r["problems"])
    r = client.put("/api/keyframes/t_bad", json={"motion": m})
    assert r.status_code == 422 and not (kdir / "t_bad.toml").exists()
    assert "[-5.29, 121.04]" in r.json()["detail"]["problems"][0]["message"]


def test_mirror_table_matches_the_runtime(client):
    table = {j["name"]: (j["mirror"], j["mirror_sign"]) for j in client.get("/api/keyframes/joints").json()["joints"]}
    rng = np.random.default_rng(3)
    angles = {j.name: float(np.round(rng.uniform(j.min_deg, j.max_deg), 2)) for j in JOINTS}
    # mirror by the table (as the browser does), compare with the runtime's mirror_motion
    by_table = {table[n][0]: table[n][1] * v for n, v in angles.items()}
    ref = mirror_motion(motion_from_dict(motion_with(angles)), "m").frames[0].angles_deg
    assert by_table == ref


def test_new_from_stand_and_capture(client, kdir):
    r = client.get("/api/keyframes/new", params={"name": "t_new", "source": "stand"}).json()
    assert r["motion"]["frames"][0]["angles_deg"]["RElbowYaw"] == 85.0
    assert client.get("/api/keyframes/new", params={"name": "stand"}).status_code == 409
    cap = client.get("/api/keyframes/capture/blue1").json()["angles_deg"]
    assert set(cap) == set(JOINT_NAMES) and 30 < cap["LKneePitch"] < 50  # standing: about 40
    assert client.get("/api/keyframes/capture/red9").status_code == 404


def test_ghost_follows_the_angles_without_physics(client):
    tick0 = client.get("/api/sim").json()["tick"]
    straight = client.post("/api/keyframes/ghost", json={"angles_deg": {}}).json()["bodies"]
    bent = client.post("/api/keyframes/ghost", json={"angles_deg": {"LKneePitch": 90, "RKneePitch": 90,
                                                                     "LHipPitch": -45, "RHipPitch": -45,
                                                                     "LAnklePitch": -45, "RAnklePitch": -45}}).json()["bodies"]
    z = lambda b, n: b[n][14]  # column-major: translation in 12..14
    assert z(bent, "torso") < z(straight, "torso") - 0.03  # a crouch lowers the torso
    assert abs(z(bent, "LFoot") - z(straight, "LFoot")) < 0.01  # the feet stay on the carpet
    lying = client.post("/api/keyframes/ghost", json={"angles_deg": {"LShoulderPitch": 90, "RShoulderPitch": 90}, "base": "front"}).json()["bodies"]
    assert z(lying, "torso") < 0.15
    beside = client.post("/api/keyframes/ghost", json={"angles_deg": {}, "robot": "blue1"}).json()
    x, y, yaw = beside["anchor"]
    rb = client.get("/api/robots/blue1").json()
    assert abs(np.hypot(rb["x_m"] - x, rb["y_m"] - y) - 0.45) < 1e-6  # 0.45 m beside the robot
    assert abs(beside["bodies"]["torso"][12] - x) < 0.05
    assert client.get("/api/sim").json()["tick"] == tick0  # no physics ran


def wait_trial(client, state="done", ticks=400):
    for _ in range(ticks // 20):
        client.post("/api/sim/step", json={"ticks": 20})
        t = client.get("/api/keyframes/trial/status").json()["trial"]
        if t["state"] == state:
            return t
    raise AssertionError(f"trial not {state}: {t}")


def test_trial_verdict_and_exact_rerun(client, kdir):
    stand = tomllib.loads((kdir / "stand.toml").read_text())
    r = client.post("/api/keyframes/trial", json={"robot": "blue1", "start": "standing", "motion": stand,
                                                  "hold_s": 0.5})
    assert r.status_code == 200, r.text
    client.post("/api/sim/pause")
    first = wait_trial(client)
    v = first["verdict"]
    assert v["upright_end"] and not v["fell"] and v["max_tilt_deg"] < 15
    assert v["duration_s"] == pytest.approx(sum(f["duration_s"] for f in stand["frames"]))
    client.post("/api/keyframes/trial/rerun", json={})
    client.post("/api/sim/pause")
    second = wait_trial(client)
    assert second["run"] == 2 and second["verdict"] == v  # bit for bit the same start and physics
    # an edited motion that throws the arms back and bends one knee hard behaves differently
    edited = motion_with({"LKneePitch": 110.0, "LHipPitch": -80.0, "LShoulderPitch": -110.0,
                          "RShoulderPitch": -110.0}, duration_s=0.3)
    client.post("/api/keyframes/trial/rerun", json={"motion": edited})
    client.post("/api/sim/pause")
    third = wait_trial(client)
    assert third["verdict"]["max_tilt_deg"] != v["max_tilt_deg"]
    # the robot goes back to its software
    stopped = client.post("/api/keyframes/trial/stop").json()["trial"]
    assert stopped["state"] == "done"
    assert client.get("/api/robots/blue1").json()["running_software"]
    assert client.post("/api/keyframes/trial/rerun", json={}).status_code == 409


def test_trial_refuses_an_invalid_motion(client):
    r = client.post("/api/keyframes/trial", json={"motion": motion_with({"HeadYaw": 500.0})})
    assert r.status_code == 422 and r.json()["detail"]["problems"][0]["joint"] == "HeadYaw"


def test_a_trial_leaves_the_simulation_paused_or_playing_as_it_found_it(client, kdir):
    stand = tomllib.loads((kdir / "stand.toml").read_text())
    body = {"robot": "blue1", "start": "standing", "motion": stand, "hold_s": 0.2}
    running = lambda: client.get("/api/sim").json()["running"]  # noqa: E731

    def live_until_done():
        for _ in range(600):
            t = client.get("/api/keyframes/trial/status").json()["trial"]
            if t["state"] == "done":
                return t
            time.sleep(0.05)
        raise AssertionError(f"trial not done: {t}")

    client.post("/api/sim/speed", json={"factor": "max"})
    try:
        for before in (False, True):
            client.post("/api/sim/play" if before else "/api/sim/pause")
            assert client.post("/api/keyframes/trial", json=body).status_code == 200
            assert running()  # the trial plays live
            live_until_done()
            assert running() == before, "done: as the trial found it"
            client.post("/api/keyframes/trial/rerun", json={})
            assert running()
            client.post("/api/keyframes/trial/stop")
            assert running() == before, "stopped: as the trial found it"
        # paused during the trial: stays paused
        client.post("/api/keyframes/trial", json=body)
        client.post("/api/sim/pause")
        client.post("/api/keyframes/trial/stop")
        assert not running()
    finally:
        client.post("/api/sim/pause")
        client.post("/api/sim/speed", json={"factor": 1})
        client.post("/api/keyframes/trial/stop")
