"""Batch runs on Ray (issue 19): a private local Ray with 2 workers, shared by the tests of this
module (starting Ray costs seconds). Real games in real Ray worker processes; crash, timeout and
resume with probe tasks (sim/batch/tasks.py) that count their runs in a file."""
import json
import os

import pytest

from runtime.shm.segment import list_segments
from sim.batch.cluster import ray_session
from sim.batch.runner import extend, load_batch, new_batch, run_batch, run_serial
from sim.batch.tasks import game_task, probe_task

# Ready starts at 3.5 s of a game; from ~5 s on the seeded robots differ, so 7 s shows the seed
# in the end state (the digest of every body's position and velocity)
GAME = dict(minutes=0.17, halves=1, ready_s=5.0, opponent="static", max_s=7.0)


@pytest.fixture(scope="module")
def ray2():
    with ray_session("local", workers=2) as info:
        yield info


def _runs(count_file):
    """task id -> the lines its runs appended (id, worker, time)."""
    out = {}
    if count_file.exists():
        for line in count_file.read_text().splitlines():
            tid, worker, t = line.split()
            out.setdefault(tid, []).append((worker, t))
    return out


def test_games_on_ray_match_the_same_games_alone(ray2, tmp_path):
    tasks = [game_task(s, **GAME) for s in (1, 2)]
    alone = {r["task"]: r for r in run_serial(tasks)}
    batch = run_batch(new_batch("games", tasks, out_dir=tmp_path), ray2, workers=2)
    assert batch.state == "done"
    on_disk = json.loads(batch.path.read_text())
    assert on_disk["state"] == "done" and on_disk["summary"]["done"] == 2
    for t in tasks:
        mine, theirs = alone[t.id], batch.results[t.id]
        assert mine["status"] == theirs["status"] == "ok", (mine["error"], theirs["error"])
        assert theirs["worker"].split(":")[1] != str(os.getpid())  # it really ran in a Ray worker
        assert theirs["result"]["game"] == mine["result"]["game"]
        drop = lambda m: {k: v for k, v in m.items() if k != "cpu_s"}  # noqa: E731
        assert drop(theirs["metrics"]) == drop(mine["metrics"])
    # the comparison means something: the two seeds played different games
    digests = {batch.results[t.id]["result"]["game"]["state_digest"] for t in tasks}
    assert len(digests) == 2


def test_a_crash_is_retried_reported_and_the_others_finish(ray2, tmp_path):
    count = tmp_path / "runs.txt"
    raising = probe_task(1, count_file=str(count), **{"raise": "boom in the task"})
    dying = probe_task(2, count_file=str(count), exit=3)
    # the limit counts from the task's start in its worker (not a fresh worker's start-up after a kill)
    slow = probe_task(3, timeout_s=3.0, count_file=str(count), sleep_s=60.0, segments=True)
    fine = [probe_task(s, count_file=str(count)) for s in (4, 5)]
    batch = run_batch(new_batch("bench", [raising, dying, slow, *fine], out_dir=tmp_path), ray2, workers=2)
    r = batch.results
    runs = _runs(count)
    assert r[raising.id]["status"] == "failed" and r[raising.id]["attempts"] == 2
    assert "RuntimeError: boom in the task" in r[raising.id]["error"]
    assert r[raising.id]["error"].count("boom") == 2  # both attempts' errors are reported
    assert len(runs[raising.id]) == 2
    assert r[dying.id]["status"] == "failed" and r[dying.id]["attempts"] == 2 and len(runs[dying.id]) == 2
    assert "attempt 1" in r[dying.id]["error"] and "attempt 2" in r[dying.id]["error"]
    assert r[slow.id]["status"] == "timeout" and r[slow.id]["attempts"] == 2 and len(runs[slow.id]) == 2
    assert "timeout" in r[slow.id]["error"]
    # the killed task's blackboard segments were reclaimed (its process could not unlink them)
    assert not [s for s in list_segments() if s.namespace.endswith("-probe")]
    for t in fine:
        assert r[t.id]["status"] == "ok" and r[t.id]["metrics"] == {"value": 2 * t.seed + 1}
        assert 0 <= r[t.id]["queue_s"] <= r[t.id]["dispatch_s"]
    data = json.loads(batch.path.read_text())
    assert data["summary"]["failed"] == 3 and data["summary"]["timeouts"] == 1 and data["summary"]["done"] == 2
    csv_rows = batch.csv_path.read_text().splitlines()
    assert csv_rows[0].startswith("task,kind,name,seed,status,attempts,wall_s,worker") and len(csv_rows) == 6


def test_resume_skips_finished_tasks(ray2, tmp_path):
    count = tmp_path / "runs.txt"
    a, b = probe_task(1, count_file=str(count)), probe_task(2, count_file=str(count))
    bad = probe_task(3, count_file=str(count), **{"raise": "not yet"})
    first = run_batch(new_batch("bench", [a, b, bad], out_dir=tmp_path, name="resumed"), ray2, workers=2)
    before = json.loads(first.path.read_text())
    runs_before = _runs(count)
    assert [len(runs_before[t.id]) for t in (a, b, bad)] == [1, 1, 2]

    # the file as a later run finds it, with one more task asked for
    batch = load_batch(first.path)
    new = probe_task(4, count_file=str(count))
    assert extend(batch, [a, new]) == 1
    assert [t.id for t in batch.pending()] == [bad.id, new.id]
    run_batch(batch, ray2, workers=2)
    runs = _runs(count)
    assert runs[a.id] == runs_before[a.id] and runs[b.id] == runs_before[b.id]  # not run again
    assert len(runs[bad.id]) == 4 and len(runs[new.id]) == 1  # failed ones get a fresh pair of attempts
    after = {r["task"]: r for r in json.loads(first.path.read_text())["results"]}
    old = {r["task"]: r for r in before["results"]}
    for t in (a, b):
        assert after[t.id]["started"] == old[t.id]["started"] and after[t.id]["worker"] == old[t.id]["worker"]
    assert after[new.id]["status"] == "ok" and after[bad.id]["status"] == "failed"


def test_task_ids_are_stable_and_differ_by_seed_and_params():
    a = game_task(3, minutes=5)
    assert a.id == game_task(3, minutes=5, timeout_s=999).id  # the time limit is not part of it
    assert a.id != game_task(4, minutes=5).id and a.id != game_task(3, minutes=4).id
    assert a.id.startswith("game-s3-")
    with pytest.raises(ValueError, match="same task twice"):
        new_batch("games", [a, game_task(3, minutes=5)], out_dir="/nonexistent")


def test_a_second_ctrl_c_during_the_final_save_still_leaves_the_file_interrupted(ray2, tmp_path, monkeypatch):
    import signal
    import time

    import sim.batch.runner as runner

    def second_sigint(info, refs):  # the user presses Ctrl-C again while the interrupted batch cleans up
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.3)

    monkeypatch.setattr(runner, "_reclaim", second_sigint)
    tasks = [probe_task(s, sleep_s=30.0) for s in (1, 2)]

    def first_sigint(b, entry):
        if b.running:
            raise KeyboardInterrupt  # as SIGINT's default handler does in the loop

    batch = new_batch("bench", tasks, out_dir=tmp_path, name="twice")
    with pytest.raises(KeyboardInterrupt):
        run_batch(batch, ray2, workers=2, on_update=first_sigint)
    assert json.loads(batch.path.read_text())["state"] == "interrupted"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back afterwards


def test_task_ids_follow_the_contents_of_the_parameter_files_they_name(tmp_path):
    from sim.batch.tasks import Task, bench_task

    preset = tmp_path / "mine.toml"
    preset.write_text("# a walk preset\n")
    first = bench_task("walk", None, {"params": str(preset.with_suffix(""))})
    assert first.id == bench_task("walk", None, {"params": str(preset.with_suffix(""))}).id
    preset.write_text("# a walk preset, edited\n")
    edited = bench_task("walk", None, {"params": str(preset.with_suffix(""))})
    assert edited.id != first.id and edited.params == first.params  # same option, other contents
    assert Task.from_dict(first.to_dict()).id == first.id             # the id a file recorded stays
    team = tmp_path / "team"
    team.mkdir()
    (team / "player.toml").write_text("a = 1\n")
    g = game_task(1, opponent=f"params:{team}")
    (team / "player.toml").write_text("a = 2\n")
    assert game_task(1, opponent=f"params:{team}").id != g.id
    assert game_task(1).to_dict().get("files") is None and game_task(1).id == game_task(1).id
