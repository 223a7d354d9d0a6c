"""`touchline shm` against a real writer in another process."""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from runtime.shm import SHM_DIR, Blackboard, list_segments
from runtime.shm.cli import app

_spec = importlib.util.spec_from_file_location("shm_proc", Path(__file__).with_name("shm_proc.py"))
shm_proc = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(shm_proc)

runner = CliRunner()


@pytest.fixture(scope="module")
def live():
    """One writer process (robot blue1: dcm.sensor, wcm.robot, gcm.fsm) for the whole module."""
    ns = f"c{os.getpid()}-{uuid.uuid4().hex[:8]}"
    proc = shm_proc.spawn("writer", ns, "blue1")
    try:
        shm_proc.wait_ready(proc)
        inodes = {s.name: os.stat(s.path).st_ino for s in list_segments(ns)}
        yield ns, proc, inodes
    finally:
        proc.terminate()
        proc.communicate(timeout=10)
        for f in os.listdir(SHM_DIR):
            if f.startswith(f"tl.{ns}."):
                os.unlink(os.path.join(SHM_DIR, f))


def cli(*args: str, env: dict | None = None):
    return runner.invoke(app, list(args), env=env)


def test_ls(live):
    ns, proc, _ = live
    r = cli("ls", "--ns", ns)
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[0].split() == ["NAMESPACE", "ROBOT", "TABLE", "PID", "ALIVE", "SIZE", "WRITES"]
    rows = {line.split()[2]: line.split() for line in lines[1:]}
    assert set(rows) == {"dcm.sensor", "wcm.robot", "gcm.fsm"}
    assert all(row[:2] == [ns, "blue1"] and row[3] == str(proc.pid) and row[4] == "yes" for row in rows.values())
    assert int(rows["dcm.sensor"][6]) > 0
    docs = json.loads(cli("ls", "--ns", ns, "--json").stdout)
    assert {d["table"] for d in docs} == set(rows) and all(d["alive"] and d["size_bytes"] > 0 for d in docs)
    assert any(line.split()[:3] == [ns, "blue1", "gcm.fsm"] for line in cli("ls").stdout.splitlines())  # all namespaces
    empty = cli("ls", "--ns", f"{ns}-empty")
    assert empty.exit_code == 0 and "no segments" in empty.stdout


def test_get_table_prints_units(live):
    ns, _, _ = live
    r = cli("get", "blue1", "wcm.robot", "--ns", ns)
    assert r.exit_code == 0, r.output
    assert r.stdout.startswith(f"blue1 wcm.robot  (ns {ns}")
    pose = next(line for line in r.stdout.splitlines() if line.strip().startswith("pose[3]"))
    assert "[ 1.   -0.5   0.25]" in pose and pose.endswith("m, m, rad")
    assert any(line.strip().startswith("poseStd[3]") for line in r.stdout.splitlines())


def test_get_field_and_json_are_consistent(live):
    ns, _, _ = live
    r = cli("get", "blue1", "dcm.sensor.position", "--ns", ns)
    assert r.exit_code == 0, r.output
    (line,) = r.stdout.splitlines()
    assert line.strip().startswith("position[22]") and line.endswith("rad")
    doc = json.loads(cli("get", "blue1", "dcm.sensor", "--ns", ns, "--json").stdout)
    assert doc["table"] == "dcm.sensor" and doc["units"]["imuGyr"] == "rad/s" and doc["alive"]
    values = np.concatenate([np.ravel(v) for v in doc["fields"].values()])
    assert values[0] > 0 and (values == values[0]).all()  # the writer's counter, untorn
    one = json.loads(cli("get", "blue1", "dcm.sensor.imuAcc", "--ns", ns, "--json").stdout)
    assert list(one["fields"]) == ["imuAcc"] and len(one["fields"]["imuAcc"]) == 3


def test_namespace_from_environment(live):
    ns, _, _ = live
    r = cli("get", "blue1", "gcm.fsm", env={"TOUCHLINE_SHM_NS": ns})
    assert r.exit_code == 0, r.output
    assert "body_state" in r.stdout and "'bodySearch'" in r.stdout and "'gamePlaying'" in r.stdout


def test_get_without_ns_uses_the_only_active_namespace(monkeypatch, tmp_path):
    """Namespaces are found by listing the segment directory; a private one (real segment files, a
    real writer) makes "only one active namespace" certain while other servers run on the machine."""
    monkeypatch.setattr("runtime.shm.segment.SHM_DIR", str(tmp_path))
    monkeypatch.delenv("TOUCHLINE_SHM_NS", raising=False)
    r = cli("get", "blue1", "gcm.fsm")
    assert r.exit_code == 2 and "no namespace has a running writer" in r.stderr
    with Blackboard("blue1", "serve8123", ["gcm.fsm", "dcm.sensor"]) as bb:
        bb["gcm.fsm"].write(body_state="bodyReady")
        r = cli("get", "blue1", "gcm.fsm")
        assert r.exit_code == 0, r.output
        assert r.stdout.startswith("blue1 gcm.fsm  (ns serve8123") and "'bodyReady'" in r.stdout
        doc = json.loads(cli("get", "blue1", "dcm.sensor.position", "--json").stdout)
        assert doc["namespace"] == "serve8123" and doc["labels"]["position"][:2] == ["HeadYaw", "HeadPitch"]
        w = cli("watch", "blue1", "gcm.fsm.body_state", "-n", "1", "--json")
        assert w.exit_code == 0 and json.loads(w.stdout)["fields"]["body_state"] == "bodyReady"
        with Blackboard("red2", "e2e77", ["gcm.fsm"]):
            r = cli("get", "blue1", "gcm.fsm")
            assert r.exit_code == 2 and r.stdout == ""
            (line,) = r.stderr.splitlines()
            assert line == ("error: 2 namespaces have running writers: e2e77 (robots red2); serve8123 (robots blue1); "
                            "choose one with --ns NAME or $TOUCHLINE_SHM_NS")
            assert cli("get", "blue1", "gcm.fsm", "--ns", "serve8123").exit_code == 0  # naming one still works


def test_watch_count(live):
    ns, _, _ = live
    r = cli("watch", "blue1", "dcm.sensor.count", "--ns", ns, "--hz", "20", "--count", "2")
    assert r.exit_code == 0, r.output
    blocks = [b for b in r.stdout.split("\n\n") if b.strip()]
    assert len(blocks) == 2 and all("count" in b and "writes" in b for b in blocks)
    docs = [json.loads(line) for line in
            cli("watch", "blue1", "dcm.sensor.count", "--ns", ns, "--hz", "50", "-n", "3", "--json").stdout.splitlines()]
    counts = [d["fields"]["count"] for d in docs]
    assert len(counts) == 3 and counts == sorted(counts)


def test_watch_follows_a_restarted_writer():
    ns = f"c{os.getpid()}-{uuid.uuid4().hex[:8]}"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    bb = Blackboard("blue3", ns, ["gcm.fsm"])
    watcher = None
    try:
        bb["gcm.fsm"].write(body_state="old")
        watcher = subprocess.Popen(
            [sys.executable, "-c", "from runtime.shm.cli import app; app()", "watch", "blue3", "gcm.fsm.body_state",
             "--ns", ns, "--hz", "10", "--count", "3", "--json", "--wait", "10"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        first = json.loads(watcher.stdout.readline())
        bb.close()
        bb = Blackboard("blue3", ns, ["gcm.fsm"])
        bb["gcm.fsm"].write(body_state="new")
        rest, err = watcher.communicate(timeout=20)
        states = [first["fields"]["body_state"]] + [json.loads(x)["fields"]["body_state"] for x in rest.splitlines()]
        assert watcher.returncode == 0, err
        assert states[0] == "old" and states[-1] == "new" and len(states) == 3
    finally:
        bb.close()
        if watcher and watcher.poll() is None:
            watcher.kill()
            watcher.communicate()


@pytest.mark.parametrize("args, message", [
    (["get", "blue1", "dcm.sensr"], "robot 'blue1' has no table 'dcm.sensr'; tables: dcm.sensor, gcm.fsm, wcm.robot"),
    (["get", "blue1", "dcm.sensor.positon"], "table 'dcm.sensor' has no field 'positon'; fields: time, count, position"),
    (["get", "red7", "dcm.sensor"], "no robot 'red7' in namespace"),
    (["get", "blue1", "dcm"], "'dcm' is not MODULE.TABLE or MODULE.TABLE.FIELD"),
    (["watch", "blue1", "wcm.robot.nope", "--count", "1"], "table 'wcm.robot' has no field 'nope'"),
    (["get", "blue1", "dcm.sensor", "--ns", "NSX"], "no robots in namespace 'NSX'"),
    (["schema", "vcm.nope"], "unknown table 'vcm.nope'; tables: dcm.sensor"),
])
def test_bad_arguments_exit_2_with_one_clear_line(live, args, message):
    ns, _, _ = live
    args = [a.replace("NSX", f"{ns}-missing") for a in args]
    if "--ns" not in args and args[0] != "schema":
        args += ["--ns", ns]
    r = cli(*args)
    assert r.exit_code == 2
    assert r.stdout == ""
    (line,) = r.stderr.splitlines()
    assert line.startswith("error: ") and message.replace("NSX", f"{ns}-missing") in line


def test_real_process_exit_codes_and_help(live):
    ns, _, _ = live
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    run = ["-c", "from runtime.shm.cli import app; app()"]

    def sh(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, *run, *args], capture_output=True, text=True, env=env, timeout=30)

    ok = sh("get", "blue1", "gcm.fsm.body_state", "--ns", ns)
    assert ok.returncode == 0 and "bodySearch" in ok.stdout, ok.stderr
    bad = sh("get", "blue1", "gcm.fsm.bodystate", "--ns", ns)
    assert bad.returncode == 2 and bad.stderr.strip().startswith("error: table 'gcm.fsm' has no field 'bodystate'")
    for cmd in ("ls", "get", "watch", "schema"):
        h = cli(cmd, "--help")
        assert h.exit_code == 0 and "Usage" in h.stdout


def test_schema_command():
    r = cli("schema", "dcm.sensor")
    assert r.exit_code == 0
    assert any(line.split()[:3] == ["imuGyr[3]", "float64", "rad/s"] for line in r.stdout.splitlines())
    listing = cli("schema").stdout
    assert "gcm.fsm" in listing and "mcm.walk" in listing


def test_inspection_left_the_writer_alone(live):
    """Runs last: after every CLI call above, the same segments exist and the writer still writes."""
    ns, proc, inodes = live
    now = {s.name: (os.stat(s.path).st_ino, s.alive, s.write_count) for s in list_segments(ns)}
    assert {n: v[0] for n, v in now.items()} == inodes
    assert all(alive for _, alive, _ in now.values()) and proc.poll() is None
    before = now[f"tl.{ns}.blue1.dcm.sensor"][2]
    again = json.loads(cli("get", "blue1", "dcm.sensor.count", "--ns", ns, "--json").stdout)
    assert again["write_count"] >= before
