"""Two tabs saving the same motion or walk preset: the second save, made from the version both opened,
is refused with 409 unless forced; a save the file system refuses (a read-only folder) leaves the
old file intact and says why. Real app, real files."""
import os
import subprocess
import uuid

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from tests.server.live import data_folders


@pytest.fixture(scope="module")
def ctx(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("edits")
    env = data_folders(tmp)
    app = create_app("single", shm_namespace=f"t{uuid.uuid4().hex[:8]}")
    app.state.keyframe_dir = env["TOUCHLINE_KEYFRAMES_DIR"]
    app.state.walk_presets_dir = env["TOUCHLINE_WALK_PRESETS_DIR"]
    with TestClient(app) as c:
        yield c, tmp


def test_second_motion_save_from_the_same_version_is_a_conflict(ctx):
    c, tmp = ctx
    a = c.get("/api/keyframes/stand").json()   # tab A opens
    b = c.get("/api/keyframes/stand").json()   # tab B opens the same version
    assert a["version"] == b["version"] and c.get("/api/keyframes/stand").headers["etag"] == f'"{a["version"]}"'
    ma, mb = a["motion"], b["motion"]
    ma["description"], mb["description"] = "from tab A", "from tab B"
    ra = c.put("/api/keyframes/stand", json={"motion": ma, "base_version": a["version"]})
    assert ra.status_code == 200 and ra.json()["version"] != a["version"]
    rb = c.put("/api/keyframes/stand", json={"motion": mb, "base_version": b["version"]})
    assert rb.status_code == 409, rb.text
    detail = rb.json()["detail"]
    assert detail["conflict"] is True and "changed since you opened it" in detail["message"]
    assert detail["version"] == ra.json()["version"]
    assert c.get("/api/keyframes/stand").json()["motion"]["description"] == "from tab A"
    # the same with If-Match
    assert c.put("/api/keyframes/stand", json={"motion": mb}, headers={"If-Match": f'"{b["version"]}"'}).status_code == 409
    forced = c.put("/api/keyframes/stand", json={"motion": mb, "base_version": b["version"], "force": True})
    assert forced.status_code == 200
    assert c.get("/api/keyframes/stand").json()["motion"]["description"] == "from tab B"


def test_a_change_on_disk_is_a_conflict_too(ctx):
    c, tmp = ctx
    a = c.get("/api/keyframes/stand").json()
    p = tmp / "keyframes" / "stand.toml"
    p.write_text(p.read_text() + "\n# edited by hand\n")
    r = c.put("/api/keyframes/stand", json={"motion": a["motion"], "base_version": a["version"]})
    assert r.status_code == 409 and "edited by hand" in p.read_text()


def test_second_preset_save_from_the_same_version_is_a_conflict(ctx):
    c, tmp = ctx
    v = c.get("/api/walk/presets/default").json()["version"]
    assert v and any(p["version"] == v for p in c.get("/api/walk/presets").json()["presets"])
    c.post("/api/walk/blue1/params", json={"changes": {"timing.tStep": 0.31}})
    first = c.post("/api/walk/blue1/save", json={"name": "default", "overwrite": True, "base_version": v})
    assert first.status_code == 200, first.text
    c.post("/api/walk/blue1/params", json={"changes": {"timing.tStep": 0.33}})
    second = c.post("/api/walk/blue1/save", json={"name": "default", "overwrite": True, "base_version": v})
    assert second.status_code == 409 and "changed since you loaded it" in second.json()["detail"]
    assert "0.31" in (tmp / "walk" / "default.toml").read_text()
    forced = c.post("/api/walk/blue1/save", json={"name": "default", "overwrite": True, "base_version": v,
                                                   "force": True})
    assert forced.status_code == 200 and "0.33" in (tmp / "walk" / "default.toml").read_text()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder_keeps_the_old_file_and_says_why(ctx):
    _read_only(ctx)


def _read_only(ctx):
    c, tmp = ctx
    k, w = tmp / "keyframes", tmp / "walk"
    before_k, before_w = (k / "stand.toml").read_bytes(), (w / "default.toml").read_bytes()
    motion = c.get("/api/keyframes/stand").json()["motion"]
    motion["description"] = "never written"
    os.chmod(k, 0o555)
    os.chmod(w, 0o555)
    try:
        r = c.put("/api/keyframes/stand", json={"motion": motion})
        assert r.status_code == 403, r.text
        assert "not saved" in r.json()["detail"] and "previous version is unchanged" in r.json()["detail"]
        r = c.post("/api/walk/blue1/save", json={"name": "default", "overwrite": True})
        assert r.status_code == 403 and "cannot write" in r.json()["detail"]
    finally:
        os.chmod(k, 0o755)
        os.chmod(w, 0o755)
    assert (k / "stand.toml").read_bytes() == before_k and (w / "default.toml").read_bytes() == before_w
    assert not [p for p in list(k.iterdir()) + list(w.iterdir()) if p.name.endswith(".tmp")]


@pytest.fixture
def small_disk(tmp_path):
    """A real 2 MB tmpfs holding copies of the data folders (needs root: mount)."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mnt)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        env = data_folders(mnt)
        app = create_app("single", shm_namespace=f"t{uuid.uuid4().hex[:8]}")
        app.state.keyframe_dir = env["TOUCHLINE_KEYFRAMES_DIR"]
        app.state.walk_presets_dir = env["TOUCHLINE_WALK_PRESETS_DIR"]
        with TestClient(app) as c:
            yield c, mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def _fill(mnt):
    fd = os.open(mnt / "filler", os.O_WRONLY | os.O_CREAT)
    try:
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError:
        pass  # ENOSPC: full
    finally:
        os.close(fd)


def test_disk_full_and_read_only_file_system_keep_the_old_files(small_disk):
    c, mnt = small_disk
    k, w = mnt / "keyframes", mnt / "walk"
    before_k, before_w = (k / "stand.toml").read_bytes(), (w / "default.toml").read_bytes()
    motion = c.get("/api/keyframes/stand").json()["motion"]
    motion["description"] = "never written " + "x" * 2000
    c.post("/api/walk/blue1/params", json={"changes": {"timing.tStep": 0.32}})
    _fill(mnt)  # the disk is full
    r = c.put("/api/keyframes/stand", json={"motion": motion})
    assert r.status_code == 507, r.text
    assert "no space left" in r.json()["detail"] and "previous version is unchanged" in r.json()["detail"]
    r = c.post("/api/walk/blue1/save", json={"name": "default", "overwrite": True})
    assert r.status_code == 507 and "no space left" in r.json()["detail"], r.text
    os.unlink(mnt / "filler")
    subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True)  # now read-only
    r = c.put("/api/keyframes/stand", json={"motion": motion})
    assert r.status_code == 403 and "Read-only file system" in r.json()["detail"], r.text
    r = c.post("/api/walk/blue1/save", json={"name": "default", "overwrite": True})
    assert r.status_code == 403 and "Read-only file system" in r.json()["detail"], r.text
    assert (k / "stand.toml").read_bytes() == before_k and (w / "default.toml").read_bytes() == before_w
    assert not [p for p in list(k.iterdir()) + list(w.iterdir()) if p.name.endswith(".tmp")]
