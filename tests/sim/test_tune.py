"""`touchline tune` (sim/batch/tune.py): a real search on a local Ray with 2 workers, real MuJoCo walks
(the walk bench's patterns and random commands, seconds long), pruning, the saved preset through the
walk tuner's loader, the study JSON's format, resuming, and the objective language's messages.

The walk study starts from a deliberately slow preset (velLimitXFwd 0.03 m/s: the walk never asks
for more, so fwd is tiny) and searches velLimitXFwd and tStep; trial 0 is that preset."""
from __future__ import annotations

import json
import statistics
import tomllib
from pathlib import Path

import pytest
import tomlkit
from typer.testing import CliRunner

from runtime.motion.walk_params import DEFAULT_WALK_CONFIG, load_walk_params
from sim.batch.tune import (REPO, TuneError, TuneStudy, WalkStage, parse_objective, parse_space, parse_stages,
                            preset_path)

SPACE = "velLimitXFwd=0.02:0.3,tStep=0.28:0.4"
STAGES = [WalkStage(1.5, 2.0), WalkStage(3.0, 4.0)]  # short stage 1, longer stage 2 (seconds)
SLOW_FWD = 0.03


@pytest.fixture(autouse=True, scope="module")
def _no_new_files_in_configs():
    """The tests save their presets in tmp folders: the repository's configs/ must not change."""
    yield from configs_unchanged()


def configs_unchanged():
    import subprocess

    def status() -> str:
        return subprocess.run(["git", "status", "--porcelain", "--untracked-files=all", "configs/"], cwd=REPO,
                              capture_output=True, text=True, check=True).stdout

    before = status()
    yield
    assert status() == before, f"tune tests wrote into configs/:\n{status()}"


def _slow_preset(folder: Path) -> Path:
    doc = tomlkit.parse(DEFAULT_WALK_CONFIG.read_text())
    doc["limits"]["velLimitXFwd"] = SLOW_FWD
    p = folder / "slow.toml"
    p.write_text(tomlkit.dumps(doc))
    return p


@pytest.fixture(scope="module")
def walk_study(tmp_path_factory):
    """Run once: 6 trials of search, then (resumed, in the same Ray session) 2 more, the first of them
    the slow start again, enqueued by hand: asked when 6 trials are finished, it must be pruned."""
    import optuna

    from sim.batch.cluster import ray_session

    root = tmp_path_factory.mktemp("tune")
    start = _slow_preset(root)
    out, presets = root / "batches", root / "presets"
    presets.mkdir()
    log: list[str] = []
    study = TuneStudy.create("walk", "fwd, falls_random==0", 6, start=start, params=SPACE, name="walk-test",
                             out=out, seed=3, stages=STAGES, presets_dir=presets, prune_startup=2, log=log.append)
    with ray_session(None, 2) as info:
        assert info.workers == 2
        first = study.run()
        db = optuna.load_study(study_name="walk-test", storage=f"sqlite:///{out / 'walk-test.db'}")
        db.enqueue_trial(first["trials"][0]["params"], user_attrs={"again": True})
        resumed = TuneStudy.resume("walk-test", out, n_trials=8, target="walk", log=log.append)
        resumed.s.force = True  # the first run saved the preset; the resumed run replaces it
        final = resumed.run()
    return {"first": first, "final": final, "out": out, "presets": presets, "start": start, "log": log,
            "optuna": optuna.load_study(study_name="walk-test", storage=f"sqlite:///{out / 'walk-test.db'}")}


def test_search_improves_on_a_slow_start(walk_study):
    trials = walk_study["final"]["trials"]
    t0 = trials[0]
    assert t0["start"] and t0["state"] == "complete"
    assert t0["params"]["velLimitXFwd"] == pytest.approx(SLOW_FWD)
    assert t0["value"] < 0.06, f"the slow start walked {t0['value']:.3f} m/s"
    best = walk_study["final"]["best"]
    assert best["number"] != 0
    assert best["value"] > t0["value"] + 0.08, (t0["value"], best)
    assert walk_study["optuna"].trials[best["number"]].user_attrs["feasible"] is True


def test_pruning_stops_trials_worse_than_the_median_after_stage_1(walk_study):
    import optuna

    st = optuna.trial.TrialState
    trials = walk_study["optuna"].trials
    pruned = [t for t in trials if t.state == st.PRUNED]
    again = [t for t in trials if t.user_attrs.get("again")]
    assert len(again) == 1 and again[0].state == st.PRUNED, "the slow start asked again was not pruned"
    for t in pruned:
        assert list(t.intermediate_values) == [0], f"pruned trial {t.number} ran past stage 1"
        assert t.user_attrs["stages"] == 1 and "stage1_metrics" not in t.user_attrs
        # the median of stage 1 over the trials complete when it was pruned (Optuna's timestamps)
        before = [c.intermediate_values[0] for c in trials
                  if c.state == st.COMPLETE and c.datetime_complete < t.datetime_complete]
        assert len(before) >= 2
        assert t.intermediate_values[0] < statistics.median(before), (t.number, t.intermediate_values, before)
    for t in trials:
        if t.state == st.COMPLETE:
            assert sorted(t.intermediate_values) == [0, 1], f"complete trial {t.number} skipped a stage"


def test_resume_keeps_finished_trials(walk_study):
    first, final = walk_study["first"], walk_study["final"]
    assert len(first["trials"]) == 6 and len(final["trials"]) == 8
    for a, b in zip(first["trials"], final["trials"]):
        assert (a["number"], a["state"], a["value"], a["params"]) == (b["number"], b["state"], b["value"], b["params"])


def test_saved_preset_loads_in_the_walk_tuner(walk_study):
    from server.walk_tuner.presets import Presets

    final = walk_study["final"]
    path = Path(final["preset"])
    assert path == walk_study["presets"] / "tuned-walk-test.toml"
    params = load_walk_params(path)  # the schema's validation
    loaded = Presets(walk_study["presets"]).load("tuned-walk-test")
    assert "tuned-walk-test" in [p["name"] for p in Presets(walk_study["presets"]).names()]
    best = final["best"]["params"]
    assert loaded.limits.velLimitXFwd == pytest.approx(best["velLimitXFwd"], abs=1e-6)
    assert loaded.timing.tStep == pytest.approx(best["tStep"], abs=1e-6)
    assert params == loaded
    # the untuned parameters are the start preset's
    start = load_walk_params(walk_study["start"])
    assert loaded.geometry == start.geometry and loaded.support == start.support
    head = path.read_text().splitlines()[:4]
    assert head[0].startswith("# Tuned by `touchline tune walk`") and "walk-test" in head[0]
    assert "fwd, falls_random==0" in head[1] and f"trial {final['best']['number']}" in head[1]


def test_existing_preset_needs_force(walk_study, tmp_path):
    kw = dict(start=walk_study["start"], params=SPACE, out=tmp_path, stages=STAGES, presets_dir=walk_study["presets"],
              preset="tuned-walk-test", log=lambda s: None)
    with pytest.raises(TuneError, match="exists: choose another --preset, or --force"):
        TuneStudy.create("walk", "fwd", 2, name="again", **kw)
    TuneStudy.create("walk", "fwd", 2, name="again", force=True, **kw)  # no error with force
    with pytest.raises(TuneError, match=f"resume it with `touchline tune walk --resume again --out {tmp_path}`"):
        TuneStudy.create("walk", "fwd", 2, name="again", force=True, **kw)


def test_study_json_matches_the_format(walk_study):
    out = walk_study["out"]
    d = json.loads((out / "walk-test.study.json").read_text())
    assert set(d) == {"format", "id", "target", "objective", "direction", "created", "updated", "state", "n_trials",
                      "start_preset", "trials", "best", "preset", "report"}
    assert d["format"] == "touchline-study/1" and d["id"] == "walk-test" and d["target"] == "walk"
    assert d["objective"] == "fwd, falls_random==0" and d["direction"] == "maximize"
    assert d["state"] == "done" and d["n_trials"] == 8
    for key in ("created", "updated"):
        assert len(d[key]) == 20 and d[key].endswith("Z") and d[key][10] == "T"
    assert d["start_preset"] == str(walk_study["start"])
    assert [t["number"] for t in d["trials"]] == list(range(8))
    for t in d["trials"]:
        assert {"number", "state", "value", "params", "wall_s"} <= set(t)
        assert t["state"] in ("complete", "pruned", "fail", "running")
        assert (t["value"] is None) == (t["state"] != "complete")
        assert set(t["params"]) == {"velLimitXFwd", "tStep"} and t["wall_s"] > 0
    assert set(d["best"]) == {"number", "value", "params"}
    assert d["best"]["value"] == max(t["value"] for t in d["trials"] if t["state"] == "complete")
    assert d["report"] == "walk-test.html" and (out / d["report"]).exists()
    html = (out / d["report"]).read_text()
    assert "<svg" in html and "best so far" in html and "Parameter importances" in html
    assert "velLimitXFwd" in html.split("Parameter importances", 1)[1].split("Best parameters", 1)[0]


# ---------------------------------------------------------------- the objective language
@pytest.mark.parametrize("text, metric, direction, constraints", [
    ("fwd", "fwd", "maximize", []),
    ("max:fwd, falls_random==0", "fwd", "maximize", [("falls_random", "==", 0.0)]),
    ("min:falls_random", "falls_random", "minimize", []),
    ("-track_min , fwd>=0.1, stuck<=2", "track_min", "minimize", [("fwd", ">=", 0.1), ("stuck", "<=", 2.0)]),
])
def test_objective_parses(text, metric, direction, constraints):
    o = parse_objective(text, "walk")
    assert (o.metric, o.direction) == (metric, direction)
    assert [(c.name, c.op, c.bound) for c in o.constraints] == constraints


@pytest.mark.parametrize("text, message", [
    ("", "the objective is empty"),
    ("falls_random==0", "the first term 'falls_random==0' must be the metric to optimise"),
    ("fwdd", "unknown walk metric 'fwdd'; metrics: fwd, back"),
    ("fwd, back", "term 2 'back': only the first term is the metric"),
    ("fwd, falls_random<0", "term 2 'falls_random<0' is not a constraint: use name==value"),
    ("fwd, falls_random==zero", "'zero' is not a number"),
    ("fwd, speed>=1", "unknown walk metric 'speed'"),
    ("fwd,", "term 2 is empty"),
    ("max fwd", "is not a metric"),
])
def test_bad_objectives_say_what_is_wrong(text, message):
    with pytest.raises(TuneError) as err:
        parse_objective(text, "walk")
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_objective_values_and_penalty():
    o = parse_objective("fwd, falls_random==0, stuck<=1", "walk")
    assert o.evaluate({"fwd": 0.2, "falls_random": 0, "stuck": 1}) == (0.2, True, 0.0)
    value, feasible, violation = o.evaluate({"fwd": 0.3, "falls_random": 2, "stuck": 0})
    assert not feasible and violation == 2 and value < 0.0 - 999  # below every feasible trial
    m = parse_objective("min:falls_random, fwd>=0.1", "walk")
    assert m.evaluate({"falls_random": 1, "fwd": 0.05})[0] > 1000  # minimised: pushed up
    # where the random walk may stop at the first fall too many (the constraint is broken already)
    assert parse_objective("fwd, falls_random==0", "walk").max_falls() == 0
    assert parse_objective("fwd, falls_random<=2.5, falls_random<=4", "walk").max_falls() == 2
    assert parse_objective("fwd, falls_random>=1", "walk").max_falls() is None
    assert parse_objective("min:falls_random, falls_random<=3", "walk").max_falls() is None
    assert parse_objective("fwd, falls_random==0, stuck<=0", "walk").max_falls() is None
    assert parse_objective("fwd, track_min>=0.6", "walk").min_track() == 0.6
    assert parse_objective("fwd, track_min>=0.6, side>=0.1", "walk").min_track() is None
    assert parse_objective("track_min, fwd>=0.1", "walk").min_track() is None
    assert parse_objective("win_rate, goals_against<=0.5", "behaviour").metric == "win_rate"
    with pytest.raises(TuneError, match="unknown behaviour metric 'fwd'"):
        parse_objective("fwd", "behaviour")


def test_search_space_messages():
    from runtime.behaviour.params import PlayerParams, load_player_params
    from runtime.motion.walk_params import WalkParams

    start = load_walk_params().model_dump()
    space = parse_space("tStep,geometry.bodyHeight=0.29:0.32", WalkParams, start, "walk")
    assert [(p.key, p.lo, p.hi) for p in space] == [("timing.tStep", 0.15, 1.0), ("geometry.bodyHeight", 0.29, 0.32)]
    near = parse_space("tStep,bodyHeight=0.29:0.32", WalkParams, start, "walk", around=0.1)
    assert [(p.lo, p.hi) for p in near] == [(pytest.approx(0.34 - 0.085), pytest.approx(0.34 + 0.085)), (0.29, 0.32)]
    assert parse_space("bodyHeight", WalkParams, start, "walk", around=0.5)[0].hi == 0.33  # clipped to the schema
    with pytest.raises(TuneError, match="--around must be within 0 .. 1"):
        parse_space("tStep", WalkParams, start, "walk", around=1.5)
    for spec, message in [("tStepp", "unknown walk parameter 'tStepp'"),
                          ("tStep=0.1:0.5", "within the schema's 0.15 .. 1"),
                          ("tStep=0.4:0.5", "the starting value 0.34 (from the start file) is outside 0.4 .. 0.5"),
                          ("tStep=a:b", "the range must be LO:HI"),
                          ("tStep,tStep", "given twice"),
                          ("standImuFeedback", "unknown walk parameter")]:
        with pytest.raises(TuneError, match=message.replace(".", r"\.").replace("(", r"\(").replace(")", r"\)")):
            parse_space(spec, WalkParams, start, "walk")
    player = load_player_params().model_dump()
    with pytest.raises(TuneError, match="'max_speed_m_s' is ambiguous: write one of ready.max_speed_m_s"):
        parse_space("max_speed_m_s", PlayerParams, player, "behaviour")
    assert [p.key for p in parse_space(None, PlayerParams, player, "behaviour")][:2] == ["approach.max_speed_m_s",
                                                                                         "approach.kick_x_m"]
    with pytest.raises(TuneError, match="one value per stage"):
        parse_stages("3,10", "6")
    with pytest.raises(TuneError, match="bad preset name"):
        preset_path("walk", "../x", None)


def test_cli_bad_input_exits_2_with_one_message(tmp_path):
    from server.cli import _register, app

    _register(["touchline", "tune"])
    runner = CliRunner()
    r = runner.invoke(app, ["tune", "walk", "--objective", "falls_random==0", "--out", str(tmp_path)])
    assert r.exit_code == 2
    assert "error: objective 'falls_random==0': the first term" in r.output
    r = runner.invoke(app, ["tune", "walk", "--resume", "nope", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "--resume nope: no study" in r.output
    r = runner.invoke(app, ["tune", "behaviour", "--opponent", "sometimes", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "--opponent: opponent must be one of ours, static" in r.output
    assert not list(tmp_path.iterdir()), "bad input wrote files"


def test_walk_stage_needs_random_seconds_for_falls(tmp_path):
    with pytest.raises(TuneError, match="every stage needs random-command seconds"):
        TuneStudy.create("walk", "fwd, falls_random==0", 2, out=tmp_path, stages=[WalkStage(1.0, 0.0)],
                         presets_dir=tmp_path, log=lambda s: None)


def test_saved_text_round_trips():
    from sim.batch.tune import toml_text

    data = load_walk_params().model_dump()
    text = toml_text(data, ["one", "two"])
    assert text.startswith("# one\n# two\n")
    assert tomllib.loads(text) == data


def test_resume_fails_and_asks_again_the_trials_an_interrupted_run_left_running(tmp_path):
    """A run killed mid-trial leaves it RUNNING in the SQLite storage: resuming marks it failed (not
    counted) and enqueues its parameters, so the next ask runs them again."""
    import optuna

    start = _slow_preset(tmp_path)
    study = TuneStudy.create("walk", "fwd", 4, start=start, params=SPACE, name="cut", out=tmp_path / "b",
                             stages=STAGES, presets_dir=tmp_path, log=lambda s: None)
    trial = study.study.ask()  # trial 0, the start: as a driver that died would leave it
    study._trial_data(trial)
    assert study.study.trials[0].state == optuna.trial.TrialState.RUNNING
    again = TuneStudy.resume("cut", tmp_path / "b", log=lambda s: None)
    trials = again.study.trials
    assert trials[0].state == optuna.trial.TrialState.FAIL
    assert trials[1].state == optuna.trial.TrialState.WAITING and trials[1].params == {} \
        and again.study.get_trials(states=(optuna.trial.TrialState.WAITING,))[0].system_attrs["fixed_params"] \
        == trials[0].params
    assert again._finished() == 0  # the interrupted trial does not count towards --trials
    assert [(t["state"], t["error"]) for t in again.trials_json()] == [
        ("fail", "interrupted: its parameters are asked again")]


# ---------------------------------------------------------------- review fixes (issue 19 review)
def _cli(args):
    from server.cli import _register, app

    _register(["touchline", "tune"])
    return CliRunner().invoke(app, ["tune", *args])


@pytest.mark.parametrize("address, message", [
    ("bogus", "error: Ray address 'bogus': write host:port"),
    ("127.0.0.1:1", "error: cannot reach the Ray cluster at '127.0.0.1:1'"),
])
def test_cli_bad_address_exits_2_and_writes_nothing(tmp_path, address, message):
    r = _cli(["walk", "--address", address, "--trials", "1", "--name", "x", "--out", str(tmp_path / "b"),
              "--presets-dir", str(tmp_path / "p")])
    assert r.exit_code == 2, r.output
    assert r.output.startswith(message) and len(r.output.strip().splitlines()) == 1, r.output
    assert not (tmp_path / "b").exists() and not (tmp_path / "p").exists(), "a study that never ran left files"


@pytest.mark.parametrize("args, message", [
    (["walk", "--trials", "0"], "error: --trials must be at least 1, got 0"),
    (["walk", "--workers", "0"], "error: --workers must be at least 1, got 0"),
    (["behaviour", "--games-per-trial", "0"], "error: --games-per-trial must be at least 1, got 0"),
])
def test_cli_bad_counts_get_one_line(tmp_path, args, message):
    r = _cli([*args, "--out", str(tmp_path), "--presets-dir", str(tmp_path)])
    assert r.exit_code == 2 and r.output.strip() == message, r.output
    assert not list(tmp_path.iterdir())


def test_cli_resume_with_zero_trials_gets_one_line(tmp_path):
    TuneStudy.create("walk", "fwd", 2, start=_slow_preset(tmp_path), params=SPACE, name="z", out=tmp_path / "b",
                     stages=STAGES, presets_dir=tmp_path, log=lambda s: None)
    r = _cli(["walk", "--resume", "z", "--trials", "0", "--out", str(tmp_path / "b")])
    assert r.exit_code == 2 and r.output.strip() == "error: --trials must be at least 1, got 0", r.output


def test_resumed_study_does_not_repeat_the_random_start_up_trials(tmp_path):
    """Stopped after trial 0 with trials 1 and 2 running: the resumed run asks 1 and 2 again (enqueued),
    and its own samples (TPE's random start-up) must not be copies of them, as a sampler with the
    same seed would make them."""
    study = TuneStudy.create("walk", "fwd", 8, start=_slow_preset(tmp_path), params=SPACE, name="r",
                             out=tmp_path / "b", seed=3, stages=STAGES, presets_dir=tmp_path, log=lambda s: None)
    t0 = study.study.ask()
    study._trial_data(t0)
    study.study.tell(t0, 0.01)
    running = [study.study.ask() for _ in range(2)]
    for t in running:
        study._trial_data(t)
    earlier = [dict(t.params) for t in running]
    again = TuneStudy.resume("r", tmp_path / "b", log=lambda s: None)
    asked = [again.study.ask() for _ in range(4)]
    for t in asked:
        again._trial_data(t)
    assert [t.params for t in asked[:2]] == earlier  # the interrupted ones, asked again
    new = [t.params for t in asked[2:]]
    for p in new:
        assert p not in earlier, f"the resumed study sampled an earlier trial's parameters again: {p}"
        assert p != t0.params


def _told(study, value, start=False):
    t = study.study.ask()
    study._trial_data(t)
    t.set_user_attr("feasible", True)
    t.set_user_attr("metrics", {"fwd": value})
    study.study.tell(t, value)
    return t


def test_nothing_saved_when_no_trial_beats_the_start(tmp_path):
    log: list[str] = []
    presets = tmp_path / "presets"
    study = TuneStudy.create("walk", "fwd", 3, start=_slow_preset(tmp_path), params=SPACE, name="flat",
                             out=tmp_path / "b", stages=STAGES, presets_dir=presets, log=log.append)
    _told(study, 0.05)  # trial 0: the start
    _told(study, 0.02)
    assert study.best()["number"] == 0
    assert study.save_best() is None
    assert log[-1] == "no trial beat the start preset (value 0.05); nothing saved"
    assert not presets.exists() or not list(presets.rglob("*.toml"))
    _told(study, 0.2)  # now one beats it: saved, and the full path printed
    dest = study.save_best()
    assert dest == presets / "tuned-flat.toml" and dest.exists()
    assert log[-1] == f"best (trial 2, 0.2) saved as {dest.resolve()}"


def test_interrupted_study_prints_a_resume_command_that_works_and_writes_the_report_as_it_goes(tmp_path):
    """A real run on a local Ray, interrupted (KeyboardInterrupt, as Ctrl-C) when its second trial has
    finished; the HTML report is there already then. The printed command, run as printed (touchline ->
    python -m server.cli), finishes the study in its --out folder."""
    import os
    import re
    import shlex
    import subprocess
    import sys

    from sim.batch.cluster import ray_session

    out = tmp_path / "elsewhere"
    log: list[str] = []
    seen: dict = {}

    def on_line(line: str) -> None:
        log.append(line)
        if re.match(r"trial \d+: ", line):
            seen["finished"] = seen.get("finished", 0) + 1
            if seen["finished"] == 2:
                html = out / "cut.html"
                seen["html"] = html.read_text() if html.exists() else None
                raise KeyboardInterrupt

    study = TuneStudy.create("walk", "fwd", 4, start=_slow_preset(tmp_path), params=SPACE, name="cut", out=out,
                             seed=1, stages=[WalkStage(1.0, 0.0)], presets_dir=tmp_path / "presets", log=on_line)
    with pytest.raises(KeyboardInterrupt), ray_session(None, 2):
        study.run()
    assert seen["html"] is not None and "<svg" in seen["html"], "no report after the first finished trial"
    hint = [line for line in log if line.startswith("interrupted: resume with `")]
    assert len(hint) == 1, log
    cmd = shlex.split(hint[0].split("`")[1])
    assert cmd[0] == "touchline" and "--out" in cmd
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop("RAY_ADDRESS", None)
    r = subprocess.run([sys.executable, "-m", "server.cli", *cmd[1:]], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    d = json.loads((out / "cut.study.json").read_text())
    assert d["state"] == "done"
    done = [t for t in d["trials"] if t["state"] in ("complete", "pruned")]
    assert len(done) == 4, d["trials"]
    # the resumed run's own samples are no copies of the first run's
    first = [t["params"] for t in d["trials"][:3] if t["state"] == "complete"]
    resumed = [t for t in d["trials"][3:] if t["state"] == "complete"]
    import optuna
    db = optuna.load_study(study_name="cut", storage=f"sqlite:///{out / 'cut.db'}")
    own = [t["params"] for t in resumed if "resumed_from" not in db.trials[t["number"]].user_attrs]
    assert all(p not in first for p in own), (first, own)
