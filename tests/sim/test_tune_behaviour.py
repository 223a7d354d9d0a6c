"""`touchline tune behaviour` (sim/batch/tune.py): our team's behaviour parameters in real seeded games
(sim.game.Game, 5 v 5, real MuJoCo, real UDP GameController) against the static opponent, trials on a
local Ray with 2 workers; and Game(behaviour=...) giving the blue team, and only it, those parameters."""
from __future__ import annotations

import json

import pytest

from runtime.behaviour.params import load_player_params
from sim.batch.tune import TuneStudy
from sim.game import Game, TeamBehaviour, load_team_behaviour
from tests.sim.test_tune import configs_unchanged


@pytest.fixture(autouse=True, scope="module")
def _no_new_files_in_configs():
    yield from configs_unchanged()


def test_game_gives_blue_the_behaviour_parameters():
    player = load_player_params()
    tuned = player.model_copy(update={"approach": player.approach.model_copy(update={"kick_x_m": 0.31})})
    with Game("game", seed=5, opponent="static", behaviour=TeamBehaviour(player=tuned, source="test")) as g:
        params = g.software.behaviour_params
        blue = [p.robot_id for p in g.world.placements if p.team == "blue"]
        red = [p.robot_id for p in g.world.placements if p.team == "red"]
        assert blue and all(params[rid].player.approach.kick_x_m == 0.31 for rid in blue)
        assert not any(rid in params for rid in red)


def test_behaviour_study_plays_seeded_games_and_saves_a_player_file(tmp_path):
    from sim.batch.cluster import ray_session

    log: list[str] = []
    study = TuneStudy.create("behaviour", "goal_diff, falls<=5", 2, games_per_trial=1, minutes=0.17, ready_s=2.0,
                             opponent="static", name="beh-test", out=tmp_path / "b", seed=11,
                             params="approach.kick_x_m=0.1:0.3,aim.tolerance_m=0.1:0.5",
                             presets_dir=tmp_path / "saved", log=log.append)
    with ray_session(None, 2):
        result = study.run()
    trials = result["trials"]
    assert [t["state"] for t in trials] == ["complete", "complete"], log
    assert trials[0]["start"] and trials[0]["params"] == {"approach.kick_x_m": 0.18, "aim.tolerance_m": 0.3}
    for t in trials:
        m = t["metrics"]
        assert set(m) == {"points_rate", "win_rate", "goal_diff", "goals_for", "goals_against", "shots", "falls",
                          "touches"}
        assert m["win_rate"] in (0.0, 1.0) and m["points_rate"] in (0.0, 0.5, 1.0)
        assert m["win_rate"] == (m["goals_for"] > m["goals_against"])  # wins / games, as in batch
        assert m["points_rate"] == (m["win_rate"] or 0.5 * (m["goals_for"] == m["goals_against"]))
        assert m["goal_diff"] == m["goals_for"] - m["goals_against"]
    d = json.loads((tmp_path / "b" / "beh-test.study.json").read_text())
    assert d["target"] == "behaviour" and d["state"] == "done" and d["start_preset"] == "configs/behaviour/player.toml"
    saved = tmp_path / "saved" / "tuned-beh-test" / "player.toml"
    if d["best"]["number"] == 0:  # nothing beat the start (the seeded games decide which): nothing saved
        assert d["preset"] is None and not saved.exists()
        assert any(line.startswith("no trial beat the start preset") for line in log), log
        # a trial better than all (told by hand) is what gets saved, as a player file
        t = study.study.ask()
        study._trial_data(t)
        t.set_user_attr("feasible", True)
        study.study.tell(t, d["best"]["value"] + 1.0)
        assert study.save_best() == saved
        d = study.to_json()
    assert d["preset"] == str(saved)
    team = load_team_behaviour(saved.parent)  # what --opponent params:<folder> loads
    best = d["best"]["params"]
    assert team.player.approach.kick_x_m == pytest.approx(best["approach.kick_x_m"], abs=1e-6)
    assert team.player.aim.tolerance_m == pytest.approx(best["aim.tolerance_m"], abs=1e-6)
    assert team.player.position == load_player_params().position  # the rest is the start file's


def test_points_rate_counts_a_draw_half_and_win_rate_does_not():
    from sim.batch.tune import behaviour_aggregate

    games = [{"win": w, "points": p, "goals_for": gf, "goals_against": ga, "shots": 0.0, "falls": 0.0,
              "touches": 0.0} for w, p, gf, ga in [(1.0, 1.0, 2, 0), (0.0, 0.5, 1, 1), (0.0, 0.0, 0, 3)]]
    m = behaviour_aggregate(games)
    assert m["win_rate"] == pytest.approx(1 / 3) and m["points_rate"] == pytest.approx(0.5)
