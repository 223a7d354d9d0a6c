"""/api/batches through a real `touchline serve` whose batches folder ([batches] dir) holds fixture files in
the formats `touchline batch` and `touchline tune` write (tests/server/batch_fixtures.py): the list with
progress and headline figures, a file cut short and one of another format listed as unreadable with the
reason, one batch's tasks and summary, a study's trials, best and report, ids that would leave the folder
refused, and a game task opened in the dashboard: GET /api/game then shows that task's seed and opponent."""
from __future__ import annotations

import json
import os
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from tests.server import batch_fixtures as fx
from tests.server.live import Serve, call

SCENE = "striker"  # one robot: the opened game loads in a second


def batches_env(folder: Path) -> dict[str, str]:
    from server.limits import DASHBOARD_CONFIG

    text = DASHBOARD_CONFIG.read_text().replace('dir = "batches"', f'dir = "{folder}"')
    assert str(folder) in text, "configs/server/dashboard.toml has no [batches] dir to point elsewhere"
    cfg = folder.parent / f"{folder.name}-dashboard.toml"
    cfg.write_text(text)
    return {"TOUCHLINE_DASHBOARD_CONFIG": str(cfg)}


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    folder = tmp_path_factory.mktemp("batches")
    written = fx.write_all(folder, scene=SCENE)
    # a batch whose game cannot be made here, and a link out of the folder
    bad = fx.games_batch(SCENE, state="done")
    bad["id"] = "games-bad"
    bad["tasks"][0]["params"] = dict(bad["tasks"][0]["params"], scene="no_such_scene")
    bad["tasks"][1]["params"] = dict(bad["tasks"][1]["params"], minutes=-3)
    bad["tasks"][2]["params"] = dict(bad["tasks"][2]["params"], opponent="params:/etc")
    bad["tasks"][3]["params"] = dict(bad["tasks"][3]["params"], scene="../../etc/x.toml")
    bad["tasks"][4]["params"] = dict(bad["tasks"][4]["params"], scene="configs/scenes/striker.toml")  # a path: fine
    (folder / "games-bad.json").write_text(json.dumps(bad))
    outside = tmp_path_factory.mktemp("elsewhere") / "secret.json"
    outside.write_text(json.dumps(fx.games_batch(SCENE)))
    os.symlink(outside, folder / "linked.json")
    s = Serve(tmp_path_factory.mktemp("serve"), scene="single", env=batches_env(folder))
    yield s, folder, written
    s.stop()


def get(s: Serve, path: str) -> tuple[int, dict]:
    return call(s, "GET", path)


def test_the_list_shows_batches_and_studies_with_progress_and_unreadable_files(served):
    s, folder, _ = served
    code, out = get(s, "/api/batches")
    assert code == 200 and out["folder"] == str(folder.resolve()) and out["exists"] is True
    by = {e["id"]: e for e in out["entries"]}
    assert set(by) >= {fx.GAMES_ID, fx.SCEN_ID, fx.STUDY_ID, "games-cut", "games-old", "games-bad"}
    assert not any(e["file"].endswith(".csv") for e in out["entries"])
    g = by[fx.GAMES_ID]
    assert (g["type"], g["kind"], g["state"]) == ("batch", "games", "running")
    assert g["progress"] == {"total": 8, "done": 6, "failed": 1, "running": 1, "pending": 0}
    rate = next(h for h in g["headline"] if h["name"] == "win rate")
    assert rate["value"] == pytest.approx(3 / 6, abs=1e-3)
    assert [h["name"] for h in g["headline"]][:2] == ["win rate", "goal_diff"]
    assert out["running"] is True  # the panel polls while so
    st = by[fx.STUDY_ID]
    assert (st["type"], st["kind"], st["state"]) == ("study", "walk", "done")
    assert st["progress"]["total"] == 16 and st["progress"]["failed"] == 1
    assert st["headline"][0]["name"] == "best" and st["headline"][0]["trial"] == fx.study()["best"]["number"]
    cut = by["games-cut"]
    assert cut["state"] == "unreadable" and "games-cut.json" in cut["unreadable"] and "line" in cut["unreadable"]
    assert "touchline-batch/0" in by["games-old"]["unreadable"]
    # the link is listed (its name is plain) but not read
    assert by["linked"]["state"] == "unreadable" and "outside the batches folder" in by["linked"]["unreadable"]
    assert "secret" not in json.dumps(out)
    code, err = get(s, "/api/batches/games-cut")
    assert code == 422 and "unreadable" in err["detail"] and "games-cut.json" in err["detail"]


def test_a_batch_has_its_tasks_with_results_and_the_summary(served):
    s, _, written = served
    code, b = get(s, f"/api/batches/{fx.GAMES_ID}")
    assert code == 200
    rows = b["tasks"]
    assert [r["seed"] for r in rows] == fx.SEEDS
    ok = [r for r in rows if r["status"] == "ok"]
    assert len(ok) == 6 and all(r["worker"] and r["wall_s"] > 0 for r in ok)
    r11 = next(r for r in rows if r["seed"] == 11)
    assert r11["score"] == "2 : 0" and r11["metrics"]["win"] == 1 and r11["openable"] is True
    assert next(r for r in rows if r["seed"] == 13)["score"] == "0 : 1"
    failed = next(r for r in rows if r["seed"] == 17)
    assert failed["status"] == "failed" and failed["attempts"] == 2 and "IK" in failed["error"]
    assert next(r for r in rows if r["seed"] == 18)["status"] == "running/pending"
    assert b["metric_names"][:4] == ["win", "goal_diff", "goals_for", "goals_against"]
    assert b["summary"]["metrics"]["win"]["rate"] is True
    assert b["summary"]["win_rate"] == written[fx.GAMES_ID]["summary"]["win_rate"]
    assert b["summary"]["metrics"]["goal_diff"]["n"] == 6
    assert [f["task"] for f in b["summary"]["failures"]] == [failed["id"]]
    code, t = get(s, f"/api/batches/{fx.GAMES_ID}/tasks/{r11['id']}")
    assert code == 200 and t["result"]["result"]["game"]["score"] == {"blue": 2, "red": 0}
    code, sc = get(s, f"/api/batches/{fx.SCEN_ID}")
    assert code == 200 and [r["openable"] for r in sc["tasks"]] == [False, False]
    assert sc["tasks"][1]["status"] == "timeout"


def test_a_study_has_trials_best_preset_and_report(served):
    s, _, written = served
    code, st = get(s, f"/api/batches/studies/{fx.STUDY_ID}")
    assert code == 200
    assert [t["number"] for t in st["trials"]] == list(range(16))
    assert st["counts"] == {"complete": 11, "pruned": 4, "fail": 1, "running": 0}
    pruned = next(t for t in st["trials"] if t["state"] == "pruned")
    assert pruned["value"] is None and pruned["last_intermediate"] is not None
    assert st["trials"][0]["start"] is True and "fell" in st["trials"][5]["error"]
    assert st["best"] == written[fx.STUDY_ID]["best"]
    assert st["preset_name"] == f"tuned-{fx.STUDY_ID}" and st["direction"] == "maximize"
    assert st["report_url"] == f"/api/batches/studies/{fx.STUDY_ID}/report"
    req = urllib.request.Request(s.url + st["report_url"])
    with urllib.request.urlopen(req, timeout=10) as r:
        assert r.headers["Content-Type"].startswith("text/html")
        assert "sandbox" in r.headers["Content-Security-Policy"]  # its scripts cannot use the API
        assert b"walk study report" in r.read()
    assert get(s, f"/api/batches/studies/{fx.GAMES_ID}")[0] == 404


@pytest.mark.parametrize("path,codes", [
    ("/api/batches/linked", (403,)),                     # a link out of the folder
    ("/api/batches/..%2F..%2Fetc%2Fpasswd", (400, 404)),
    ("/api/batches/%2E%2E", (400,)),
    ("/api/batches/a%5Cb", (400,)),
    ("/api/batches/studies/..", (400, 404)),
    ("/api/batches/nope", (404,)),
    (f"/api/batches/{fx.STUDY_ID}.study", (404,)),       # a study is not a batch
    (f"/api/batches/{fx.GAMES_ID}/tasks/nope", (404,)),
])
def test_ids_never_leave_the_folder(served, path, codes):
    s, _, _ = served
    code, err = get(s, path)
    assert code in codes, (code, err)
    assert isinstance(err["detail"], str) and err["detail"]
    assert "secret" not in json.dumps(err)


def test_opening_a_game_task_loads_its_seed_and_parameters(served):
    s, _, _ = served
    _, b = get(s, f"/api/batches/{fx.GAMES_ID}")
    task = next(r for r in b["tasks"] if r["seed"] == 14)
    code, out = call(s, "POST", f"/api/batches/{fx.GAMES_ID}/tasks/{task['id']}/open")
    assert code == 200, out
    assert out["scene"] == SCENE and out["seed"] == 14 and out["options"]["half_s"] == 120.0
    assert out["options"]["half_time_s"] == 10.0 and out["ignored"] == []
    code, g = get(s, "/api/game")
    assert code == 200
    setup = g["setup"]
    assert (setup["scene"], setup["seed"], setup["opponent"]) == (SCENE, 14, "static")
    assert (setup["halves"], setup["half_s"], setup["ready_s"]) == (1, 120.0, 20.0)
    assert setup["origin"] == {"batch": fx.GAMES_ID, "task": task["id"], "kind": "game", "name": "game"}
    assert setup["referee_flow"] == "auto"  # it runs itself, as in its batch
    assert g["scoreboard"]["clock_s"] == pytest.approx(120.0)
    _, st = get(s, "/api/sim")
    assert st["scene"] == SCENE
    # another task: another seed
    other = next(r for r in b["tasks"] if r["seed"] == 12)
    assert call(s, "POST", f"/api/batches/{fx.GAMES_ID}/tasks/{other['id']}/open")[0] == 200
    assert get(s, "/api/game")[1]["setup"]["seed"] == 12
    # loading a scene by name is a plain game again
    assert call(s, "POST", "/api/scenes/load", {"name": "single"})[0] == 200
    g = get(s, "/api/game")[1]
    assert g["setup"]["origin"] is None and g["setup"]["seed"] == 1 and g["setup"]["referee_flow"] == "operator"


def test_tasks_that_cannot_be_opened_say_why(served):
    s, _, _ = served
    _, sc = get(s, f"/api/batches/{fx.SCEN_ID}")
    code, err = call(s, "POST", f"/api/batches/{fx.SCEN_ID}/tasks/{sc['tasks'][0]['id']}/open")
    assert code == 422 and "kickoff_shot" in err["detail"] and "touchline scenario" in err["detail"]
    _, bad = get(s, "/api/batches/games-bad")
    want = ["no_such_scene", "minutes", "outside the repository", "outside the repository"]
    for row, words in zip(bad["tasks"][:4], want):
        code, err = call(s, "POST", f"/api/batches/games-bad/tasks/{row['id']}/open")
        assert code == 422 and words in err["detail"], err
    assert call(s, "POST", "/api/batches/games-cut/tasks/x/open")[0] == 422
    # the session still runs its game after the refusals
    code, st = get(s, "/api/sim")
    assert code == 200 and st["robots"]
    # a scene given as a file of the repository
    code, out = call(s, "POST", f"/api/batches/games-bad/tasks/{bad['tasks'][4]['id']}/open")
    assert code == 200 and out["scene"].endswith("configs/scenes/striker.toml"), out
    assert get(s, "/api/game")[1]["setup"]["scene"] == "striker"


def test_a_folder_that_does_not_exist_is_an_empty_list(tmp_path):
    from server.batch_view import list_entries

    out = list_entries(tmp_path / "none")
    assert out == {"folder": str(tmp_path / "none"), "exists": False, "running": False, "entries": []}


def test_a_file_rewritten_while_listed_never_breaks_the_list(tmp_path):
    """Every cut of a batch file (as a reader could catch a non-atomic writer) is listed, readable or not."""
    from server.batch_view import list_entries

    whole = json.dumps(fx.games_batch())
    for k in range(0, len(whole), max(1, len(whole) // 40)):
        (tmp_path / "b.json").write_text(whole[:k])
        out = list_entries(tmp_path)
        (e,) = out["entries"]
        assert e["state"] == "unreadable" and e["unreadable"].startswith("b.json: ")
    (tmp_path / "b.json").write_text(whole)
    assert list_entries(tmp_path)["entries"][0]["state"] == "running"


def test_nan_and_infinity_in_a_file_come_out_as_null(tmp_path):
    """Python's json writes NaN; the answers are strict JSON (a NaN would make the server fail to answer)."""
    from server.batch_view import batch_detail, list_entries

    b = fx.games_batch()
    text = json.dumps(b).replace('"mean": 0.5', '"mean": NaN', 1).replace('"wall_s": 38.0', '"wall_s": Infinity', 1)
    assert "NaN" in text and "Infinity" in text
    (tmp_path / "b.json").write_text(text)
    d = batch_detail(tmp_path / "b.json", 0.0)
    json.dumps(d, allow_nan=False)
    json.dumps(list_entries(tmp_path), allow_nan=False)
    assert d["summary"]["metrics"]["win"]["mean"] is None
