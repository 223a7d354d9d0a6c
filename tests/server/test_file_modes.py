"""Saved files keep the usual permissions (runtime.config.write_atomic): a motion or walk preset
saved over a file keeps that file's mode (and so does its .bak), and a new file gets
0666 & ~umask like any file a program creates, not the temp file's 0600. Real app, real files."""
import contextlib
import os
import shutil
import stat
import uuid

import pytest
from fastapi.testclient import TestClient

from runtime.motion.keyframes import KEYFRAMES_DIR
from runtime.motion.walk_params import DEFAULT_WALK_CONFIG
from server.app import create_app

NS = f"t{uuid.uuid4().hex[:8]}"


def mode(p) -> int:
    return stat.S_IMODE(os.stat(p).st_mode)


@contextlib.contextmanager
def umask(mask: int):
    old = os.umask(mask)
    try:
        yield
    finally:
        os.umask(old)


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    k, w = tmp_path_factory.mktemp("keyframes"), tmp_path_factory.mktemp("walk")
    shutil.copy(KEYFRAMES_DIR / "stand.toml", k)
    shutil.copy(DEFAULT_WALK_CONFIG, w / "default.toml")
    return k, w


@pytest.fixture(scope="module")
def client(folders):
    app = create_app("single", shm_namespace=NS)
    app.state.keyframe_dir, app.state.walk_presets_dir = folders
    with TestClient(app) as c:
        c.post("/api/sim/pause")
        yield c


def save_motion(c, name, create):
    motion = c.get("/api/keyframes/stand").json()["motion"] | {"name": name}
    r = c.put(f"/api/keyframes/{name}", json={"motion": motion, "create": create})
    assert r.status_code == 200, r.text


def save_preset(c, name, overwrite):
    r = c.post("/api/walk/blue1/save", json={"name": name, "overwrite": overwrite})
    assert r.status_code == 200, r.text


@pytest.mark.parametrize("kind", ["motion", "preset"])
@pytest.mark.parametrize("old_mode", [0o644, 0o640])
def test_saving_over_a_file_keeps_its_mode_and_the_backup_keeps_it_too(client, folders, kind, old_mode):
    folder = folders[0] if kind == "motion" else folders[1]
    name = f"over_{kind}_{old_mode:o}"
    with umask(0o077):  # the first version is written under a strict umask, then opened up by hand
        (save_motion if kind == "motion" else save_preset)(client, name, True if kind == "motion" else False)
    p = folder / f"{name}.toml"
    assert mode(p) == 0o600
    os.chmod(p, old_mode)
    with umask(0o022):
        if kind == "motion":
            save_motion(client, name, create=False)
        else:
            save_preset(client, name, overwrite=True)
    assert mode(p) == old_mode, f"{p.name}: {mode(p):o}"
    assert mode(p.with_name(p.name + ".bak")) == old_mode


@pytest.mark.parametrize("kind", ["motion", "preset"])
def test_a_new_file_gets_0666_less_the_umask(client, folders, kind):
    folder = folders[0] if kind == "motion" else folders[1]
    for mask, expected in ((0o022, 0o644), (0o027, 0o640)):
        name = f"new_{kind}_{mask:o}"
        with umask(mask):
            if kind == "motion":
                save_motion(client, name, create=True)
            else:
                save_preset(client, name, overwrite=False)
        p = folder / f"{name}.toml"
        assert mode(p) == expected, f"{p.name} under umask {mask:03o}: {mode(p):o}"
        assert not p.with_name(p.name + ".bak").exists()
