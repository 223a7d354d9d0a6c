"""`touchline batch` from the outside: bad input gets one clear message and exit 2 (no Ray
started), and a real Ray cluster started with `ray start --head` on the loopback runs a batch
given by `--address` (the GCS form and the Ray Client form), is interrupted with Ctrl-C (SIGINT)
and resumed without re-running its finished tasks."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from server.cli_batch import app
from tests.sim.ray_cluster import local_cluster

ROOT = Path(__file__).resolve().parents[2]
QUICK = ["--minutes", "0.17", "--halves", "1", "--ready-s", "5", "--opponent", "static"]


@pytest.mark.parametrize("args, message", [
    (["games"], "give --n N"),
    (["games", "--seeds", "9-3"], "runs backwards"),
    (["games", "--seeds", "1-x"], "is not a seed or a range"),
    (["games", "--n", "3", "--seeds", "1-5"], "--n 3 but --seeds 1-5 gives 5 seed(s)"),
    (["games", "--n", "2", "--minutes", "100"], "'--minutes': Input should be less than or equal to 60"),
    (["games", "--n", "2", "--perception", "camera"], "--perception must be oracle or vision"),
    (["games", "--n", "2", "--opponent", "robots"], "opponent must be one of"),
    (["games", "--n", "2", "--workers", "0"], "'--workers': Input should be greater than or equal to 1"),
    (["games", "--n", "2", "--name", "a/b"], "letters, digits"),
    (["scenarios", "no_such_case"], "unknown scenario 'no_such_case'; scenarios: attacker_around_blocker,"),
    (["scenarios"], "give scenario NAMES or --all"),
    (["bench", "no_such"], "unknown benchmark 'no_such'; benchmarks:"),
    (["bench", "walk", "--params", "/nonexistent/*.toml"], "no file matches"),
    (["bench", "walk", "--set", "sekonds=3"], "bench walk has no option 'sekonds'"),
    (["bench", "walk", "--set", "seconds=fast"], "seconds must be a float"),
    (["show", "/nonexistent/batch.json"], "no such batch file"),
    (["games", "--n", "1", "--address", "head.example"], "Ray address 'head.example': write host:port"),
    (["games", "--n", "1", "--address", "127.0.0.1:1"], "cannot reach the Ray cluster at '127.0.0.1:1'"),
])
def test_bad_input_one_clear_message_exit_2(args, message, tmp_path):
    result = CliRunner().invoke(app, [*args, *(["--out", str(tmp_path)] if args[0] in ("games",) else [])])
    assert result.exit_code == 2, result.output
    assert message in " ".join(result.output.split()), result.output
    assert not list(tmp_path.iterdir())  # nothing written


def test_compare_refuses_a_file_that_is_not_a_batch(tmp_path):
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "touchline-study/1"}))
    result = CliRunner().invoke(app, ["compare", str(other), str(other)])
    assert result.exit_code == 2 and "not a batch file" in result.output


def _cli(*args, env=None, **kw):
    return subprocess.Popen([sys.executable, "-m", "server.cli", "batch", *args], cwd=ROOT,
                            env=dict(os.environ, PYTHONPATH=str(ROOT), **(env or {})),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    with local_cluster(tmp_path_factory.mktemp("ray"), cpus=2) as c:
        yield c


def test_batch_on_a_real_cluster_by_address_interrupted_and_resumed(cluster, tmp_path):
    env = {"RAY_TMPDIR": str(cluster.temp_dir)}
    # 1. the GCS address form, as `ray start --head` prints it
    p = _cli("games", "--seeds", "1-2", "--max-s", "1", *QUICK, "--address", cluster.address,
             "--out", str(tmp_path), "--name", "gcs", env=env)
    out, _ = p.communicate(timeout=240)
    assert p.returncode == 0, out
    data = json.loads((tmp_path / "gcs.json").read_text())
    assert data["state"] == "done" and data["address"] == cluster.address and data["workers"] == 2
    assert [r["status"] for r in data["results"]] == ["ok", "ok"]
    assert all(r["metrics"]["sim_s"] == 1.0 for r in data["results"])

    # 2. stopped with Ctrl-C after the first finished game
    path = tmp_path / "stopped.json"
    p = _cli("games", "--seeds", "1-4", "--max-s", "3", *QUICK, "--address", cluster.address,
             "--workers", "1", "--out", str(tmp_path), "--name", "stopped", env=env)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and p.poll() is None:
        if path.exists() and json.loads(path.read_text())["results"]:
            break
        time.sleep(0.2)
    assert p.poll() is None, p.communicate()[0]
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=120)
    assert p.returncode == 130, out
    stopped = json.loads(path.read_text())
    assert stopped["state"] == "interrupted" and 1 <= len(stopped["results"]) < 4
    assert "touchline batch resume" in out

    # 3. resume: only the unfinished games run
    p = _cli("resume", str(path), "--address", cluster.address, env=env)
    out, _ = p.communicate(timeout=300)
    assert p.returncode == 0, out
    done = json.loads(path.read_text())
    assert done["state"] == "done" and len(done["results"]) == 4
    after = {r["task"]: r for r in done["results"]}
    for r in stopped["results"]:
        assert after[r["task"]]["started"] == r["started"] and after[r["task"]]["worker"] == r["worker"]


def test_batch_on_a_real_cluster_by_ray_client(cluster, tmp_path):
    """Ray Client (ray://). Its per-connection server is forked by the head's client proxy, and on
    this loaded machine that fork now and then dies at birth ("Initialization failure from server
    ... ZombieProcess", "Starting Ray client server failed"; Ray's doing, before any of ours runs;
    twice in a row in one clean-clone run): that one failure gets two more tries, and if Ray's client
    server never starts the test skips saying so (any other failure fails it). The GCS-address test
    above is the cluster test that must pass."""
    env = {"RAY_TMPDIR": str(cluster.temp_dir)}
    for attempt in (1, 2, 3):
        p = _cli("games", "--seeds", "1-2", "--max-s", "1", *QUICK, "--address", cluster.client_address,
                 "--out", str(tmp_path), "--name", f"client{attempt}", env=env)
        out, _ = p.communicate(timeout=240)
        ray_side = p.returncode == 2 and "Initialization failure from server" in out
        if not ray_side:
            break
        time.sleep(2.0)
    else:
        pytest.skip(f"Ray Client's per-connection server failed to start 3 times (Ray's own failure): {out[-300:]}")
    assert p.returncode == 0, out
    data = json.loads((tmp_path / f"client{attempt}.json").read_text())
    assert data["state"] == "done" and data["address"] == cluster.client_address
    assert [r["status"] for r in data["results"]] == ["ok", "ok"]


def _saved(tmp_path, name, kind, tasks, statuses, metrics):
    """A batch file as the runner writes it, with the given results (no Ray, no games)."""
    from sim.batch.runner import new_batch

    batch = new_batch(kind, tasks, out_dir=tmp_path, name=name)
    for t, st, m in zip(tasks, statuses, metrics):
        batch.results[t.id] = {"task": t.id, "status": st, "error": None if st == "ok" else "boom",
                               "metrics": m if st == "ok" else {}, "result": {}, "wall_s": 1.0, "attempts": 2}
    batch.state = "done"
    batch.save()
    return batch.path


def test_compare_refuses_other_kinds_warns_on_other_params_and_counts_failures(tmp_path):
    from sim.batch.tasks import probe_task
    from server.batch_view import list_entries

    ms = [{"falls": 3.0, "cpu_s": 9.0}, {"falls": 4.0, "cpu_s": 9.5}, {"falls": 5.0, "cpu_s": 9.2}]
    a = _saved(tmp_path, "a", "bench", [probe_task(s) for s in (1, 2, 3)], ["ok"] * 3, ms)
    # B "helps" with falls but lost two of its three tasks; and its tasks ran with another parameter
    b = _saved(tmp_path, "b", "bench", [probe_task(s, sleep_s=0.1) for s in (1, 2, 3, 4)], ["ok", "ok", "failed", "timeout"],
               [{"falls": 0.0, "cpu_s": 5.0}, {"falls": 0.1, "cpu_s": 5.1}, {}, {}])
    g = _saved(tmp_path, "g", "games", [probe_task(s) for s in (1, 2)], ["ok"] * 2, ms[:2])

    result = CliRunner().invoke(app, ["compare", str(a), str(g)])
    assert result.exit_code == 2 and "only batches of one kind compare" in result.output, result.output

    out = tmp_path / "cmp.json"
    result = CliRunner().invoke(app, ["compare", str(a), str(b), "--json", str(out)], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())
    assert text.count("warning: A and B differ in their tasks' parameters") == 1
    assert "(machine load)" in text
    assert f"B {b}: 2 ok, 1 failed, 1 timeout(s) of 4 task(s)" in text
    doc = json.loads(out.read_text())
    assert doc["format"] == "touchline-compare/1"
    assert doc["a"]["path"] == str(a) and doc["b"]["path"] == str(b) and doc["b"]["timeouts"] == 1
    assert len(doc["warnings"]) == 1
    rows = {r["metric"]: r for r in doc["rows"]}
    assert rows["cpu_s"]["verdict"] == "(machine load)"
    assert rows["failed_tasks"]["mean_a"] == 0.0 and rows["failed_tasks"]["mean_b"] == 0.5
    # the dashboard lists the batches, and not the comparison as an unreadable batch
    listed = list_entries(tmp_path.resolve())["entries"]
    assert sorted(e["id"] for e in listed) == ["a", "b", "g"] and all(e["unreadable"] is None for e in listed)


def test_an_address_where_no_ray_listens_fails_fast_with_one_message(tmp_path):
    """A web server on the port: the TCP connect succeeds, and ray.init used to retry for minutes."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    web = subprocess.Popen([sys.executable, "-m", "http.server", str(port), "--bind", "127.0.0.1"], cwd=tmp_path,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                time.sleep(0.1)
        for address in (f"127.0.0.1:{port}", f"ray://127.0.0.1:{port}"):
            p = _cli("games", "--n", "1", *QUICK, "--address", address, "--out", str(tmp_path / "out"))
            out, _ = p.communicate(timeout=60)  # the bound: well under a minute, not Ray's minutes of retries
            assert p.returncode == 2, out
            assert f"no Ray cluster answers at '{address}'" in out and out.count("error:") == 1, out
    finally:
        web.terminate()
        web.wait(10)
    assert not (tmp_path / "out").exists()


def test_resume_of_a_finished_batch_has_nothing_to_run_and_starts_no_ray(tmp_path, monkeypatch):
    import sim.batch.cluster as cluster_mod
    from sim.batch.tasks import probe_task

    def no_ray(*a, **k):
        raise AssertionError("Ray started for a finished batch")

    monkeypatch.setattr(cluster_mod, "ray_session", no_ray)
    done = _saved(tmp_path, "done", "bench", [probe_task(s) for s in (1, 2)], ["ok"] * 2, [{"v": 1}, {"v": 2}])
    result = CliRunner().invoke(app, ["resume", str(done)])
    assert result.exit_code == 0, result.output
    assert "nothing to run, all 2 task(s) are finished" in " ".join(result.output.split())


def test_default_workers_are_the_cpus_this_process_may_use(monkeypatch):
    from sim.batch.cluster import default_workers

    assert default_workers() == len(os.sched_getaffinity(0))
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})  # as under `taskset -c 0` or a 1-CPU container
    monkeypatch.setattr(os, "cpu_count", lambda: 64)
    assert default_workers() == 1


def test_the_batch_records_its_code_version_and_a_resume_with_other_code_warns(tmp_path, monkeypatch):
    import sim.batch.runner as runner
    from sim.batch.runner import code_version
    from sim.batch.tasks import probe_task

    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    assert code_version()["commit"] == head and isinstance(code_version()["dirty"], bool)
    assert code_version(tmp_path) == {"commit": None, "dirty": None}  # not a git checkout
    path = _saved(tmp_path, "old", "bench", [probe_task(s) for s in (1, 2)], ["ok", "failed"], [{"v": 1}, {}])
    assert json.loads(path.read_text())["code"]["commit"] == head
    data = json.loads(path.read_text())
    data["code"] = {"commit": "0" * 40, "dirty": False}
    path.write_text(json.dumps(data))

    def no_ray(*a, **k):
        raise ConnectionError("stopped here: the warning came before")

    import sim.batch.cluster as cluster_mod

    monkeypatch.setattr(cluster_mod, "ray_session", no_ray)
    result = CliRunner().invoke(app, ["resume", str(path)])
    text = " ".join(result.output.split())
    assert f"the batch was run at commit 000000000000, the code is now at {head[:12]}" in text, text
    assert runner.code_differs({"commit": head, "dirty": False}, {"commit": head, "dirty": False}) is None
