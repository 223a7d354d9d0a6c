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
    ... ZombieProcess"; Ray's doing, before any of ours runs): that one failure gets one more try."""
    env = {"RAY_TMPDIR": str(cluster.temp_dir)}
    for attempt in (1, 2):
        p = _cli("games", "--seeds", "1-2", "--max-s", "1", *QUICK, "--address", cluster.client_address,
                 "--out", str(tmp_path), "--name", f"client{attempt}", env=env)
        out, _ = p.communicate(timeout=240)
        if p.returncode == 2 and "Initialization failure from server" in out and attempt == 1:
            continue
        break
    assert p.returncode == 0, out
    data = json.loads((tmp_path / f"client{attempt}.json").read_text())
    assert data["state"] == "done" and data["address"] == cluster.client_address
    assert [r["status"] for r in data["results"]] == ["ok", "ok"]
