"""The automatic referee on real physics (MuJoCo) with the built-in GameController on real UDP:
goals, ball out and the drop-in placement, the kick-off rules, and the statistics' touches.
Placed situations come from sim/scenarios/kit.py (a Game in playing, the robots told their pose)."""
import json
from pathlib import Path

import pytest

from runtime.config import ConfigError
from sim.game import Game, load_team_behaviour, parse_opponent
from sim.referee import RefereeParams, load_referee_params
from sim.scenarios.kit import events, placed_game, run_until

FAR = ("blue", 3, -2.0, -2.0, 0.0, "static")   # a robot well away from the ball (a scene needs one)
OVER = 4.5 + 0.025 + 0.0325                     # the ball's centre wholly over the goal line


def test_a_ball_just_over_the_line_between_the_posts_is_a_goal_for_the_attacking_team():
    with placed_game([FAR], ball=(1.0, 0.0)) as g:
        assert g.gc.state == "playing"
        g.world.move_ball(OVER + 0.01, 0.3)
        g.step(10)
        assert g.gc.score == {"blue": 1, "red": 0}          # the goal at +x is red's: blue scores
        assert g.gc.state == "ready" and g.gc.kicking == "red"
        goal = events(g, "goal")
        assert len(goal) == 1 and goal[0].team == "blue" and "GOAL for blue" in goal[0].message
        # the GameController's packets carry it over UDP: the robots' receivers see the score
        assert g.gc.packets_sent > 0
        g.run_for(g.referee.params.ball_back_s + 0.2)
        assert abs(g.world.ball_position()[:2]).max() < 0.01   # back on the centre spot for the kick-off


def test_an_own_goal_counts_for_the_other_team_and_the_line_itself_is_not_over():
    with placed_game([FAR], ball=(-1.0, 0.0)) as g:
        g.world.move_ball(-4.5 - 0.03, 0.0)      # the ball still touches the line: play on
        g.step(10)
        assert g.gc.score == {"blue": 0, "red": 0} and g.gc.state == "playing" and not events(g, "ball_out")
        g.world.move_ball(-OVER - 0.01, -0.5)
        g.step(10)
        assert g.gc.score == {"blue": 0, "red": 1}


def test_a_ball_over_the_goal_line_beside_the_posts_or_over_a_sideline_is_out_not_a_goal():
    with placed_game([FAR], ball=(1.0, 0.0), referee={"replace_after_s": 0.5}) as g:
        g.world.move_ball(OVER + 0.01, 1.2)
        g.step(10)
        assert g.gc.score == {"blue": 0, "red": 0}
        out = events(g, "ball_out")
        assert len(out) == 1 and out[0].data["line"] == "goal line" and out[0].team is None  # nobody touched it
        g.run_for(0.6)
        x, y, _ = g.world.ball_position()
        assert (round(float(x), 2), round(float(y), 2)) == (3.5, 2.6)      # nearest drop-in point
        assert events(g, "kick_in") and g.gc.state == "playing"


@pytest.mark.parametrize("at, team, spot", [
    ((1.0, 3.1), "red", (2.0, 2.6)),      # sideline: 1 m toward the goal red defends (+x)
    ((1.0, -3.1), "blue", (0.0, -2.6)),   # toward blue's goal (-x)
    ((-3.0, 3.1), "blue", (-3.5, 2.6)),   # clamped to the goal-line drop-in line
    ((-4.6, 1.5), "blue", (-3.5, 2.6)),   # its own goal line: the corner point of that end
    ((4.6, -1.5), "blue", (0.0, -2.6)),   # over the goal line it attacks: the halfway line
    ((4.6, -1.5), "red", (3.5, -2.6)),
])
def test_drop_in_placement_is_to_the_disadvantage_of_the_team_that_touched_it_last(at, team, spot):
    with placed_game([FAR]) as g:
        assert g.referee.drop_in_spot(*at, team) == pytest.approx(spot)


def test_the_team_that_kicked_it_out_is_the_gamecontrollers_drop_in_team():
    with placed_game([("red", 4, 1.0, 2.75, 90.0, "static")], ball=(1.0, 2.95)) as g:
        g.step(5)
        x, y, _ = g.world.ball_position()
        g.world.move_ball(float(x), float(y), 0.0, 1.0)   # a kick next to red4
        run_until(g, lambda g: bool(events(g, "ball_out")), 2.0)
        out = events(g, "ball_out")
        assert out and out[0].team == "red" and out[0].robot == "red4"
        assert g.gc.drop_in_team == "red" and g.gc.status()["drop_in_team"] == "red"


def test_the_statistics_count_a_robots_touches_from_contacts():
    with placed_game([("blue", 3, 0.0, 0.0, 0.0, "static")], ball=(0.6, 0.0)) as g:
        g.world.move_ball(0.6, 0.0, -1.0, 0.0)     # rolls into the robot's feet
        run_until(g, lambda g: g.stats.touches["blue3"] > 0, 2.0)
        assert g.stats.touches["blue3"] == 1
        assert [e.robot for e in events(g, "touch")] == ["blue3"]
        assert g.touches.last[0] == "blue3"
        g.run_for(1.0)
        r = g.stats.result()
        assert r["robots"]["blue3"]["touches"] == 1 and r["robots_touching"] == 1
        assert r["teams"]["blue"]["possession_pct"] == 100.0
        json.dumps(g.result())    # the whole result is JSON


def test_a_penalised_robot_is_skipped_and_announced_when_it_comes_back():
    with placed_game([("blue", 3, -4.2, 0.3, 0.0, "static")], gc={"penalty_s": 2.0}) as g:
        run_until(g, lambda g: "blue3" in g.gc.penalties, 3.0)
        assert events(g, "penalty", robot="blue3")[0].data["code"] == 5
        assert abs(float(g.world.torso_pose("blue3")[1])) > 3.0           # lifted off the field
        run_until(g, lambda g: bool(events(g, "unpenalised")), 4.0)
        assert events(g, "unpenalised", robot="blue3")
        assert len(events(g, "penalty")) == 1                             # back on the sideline: legal


def test_referee_params_are_validated_with_a_clear_message(tmp_path):
    bad = tmp_path / "referee.toml"
    bad.write_text("fallen_s = -3.0\n")
    with pytest.raises(ConfigError, match="fallen_s"):
        load_referee_params(bad)
    assert isinstance(load_referee_params(), RefereeParams)


def test_opponent_options(tmp_path):
    assert parse_opponent("ours") == ("ours", None)
    with pytest.raises(ValueError, match="ours, static, params:<path>"):
        parse_opponent("strong")
    with pytest.raises(ConfigError, match="no such file"):
        parse_opponent(f"params:{tmp_path / 'none.toml'}")
    (tmp_path / "goalie.toml").write_text((Path(__file__).parents[2] / "configs" / "behaviour"
                                           / "goalie.toml").read_text())
    team = load_team_behaviour(tmp_path)
    assert team.goalie is not None and team.player is None
    from sim.scenarios.kit import placed_scene

    with Game(placed_scene([("red", 1, 4.3, 0.0, 180.0), ("blue", 2, -1.0, 0.0, 0.0)]),
              opponent=f"params:{tmp_path}") as g:
        g.run_for(0.5)
        assert not g.world.faults
        assert g.software["red1"].behaviour.ctx.params == team          # red plays with the other set
        assert g.software["blue2"].behaviour.ctx.params is None         # blue with configs/behaviour
    scene = "single"
    with Game(scene, opponent="static", perception="oracle", seed=5) as g:
        assert g.world.scene.scene.seed == 5
    with Game("game", opponent="static", referee=False, stats=False) as g:
        red = [p for p in g.world.placements if p.team == "red"]
        assert all(p.behaviour is False and p.perception == "off" for p in red)
        assert sorted(p.pose[:2] for p in red)[0][0] > 0         # in their own half, standing
        assert g.software["red2"].behaviour is None and g.software["blue2"].behaviour is not None
        assert g.referee is None and g.stats is None


@pytest.mark.parametrize("halves", [1, 2])
def test_the_referee_runs_the_game_from_initial_to_the_end(halves):
    from sim.scenarios.kit import placed_scene

    scene = placed_scene([FAR], ball=(0.0, 0.0))
    with Game(scene, halves=halves, half_s=10.0, ready_s=2.0, half_time_s=1.0) as g:
        g.play(max_s=120.0)
        assert g.over and g.gc.state == "finished"
        assert g.gc.first_half is (halves == 1)
        said = [e.message for e in g.events if e.kind in ("state", "kickoff")]
        assert said[0] == "whistle: blue kicks off"
        if halves == 2:
            assert said[1:] == ["half time: blue 0 : 0 red", "second half: the teams keep their sides; kick-off red",
                                "whistle: red kicks off", "end of the game: blue 0 : 0 red"]
        else:
            assert said[1:] == ["end of the game: blue 0 : 0 red"]
        assert g.stats.playing_s == pytest.approx(10.0 * halves, abs=0.2)


def test_a_robot_in_the_wrong_half_at_set_is_lifted_and_put_at_its_set_position_and_knows_it():
    with placed_game([("blue", 2, 1.0, 0.8, 180.0)], state="set", referee={"whistle_after_s": 30.0}) as g:
        run_until(g, lambda g: not g.referee.lifting and bool(events(g, "placement")), 3.0)
        g.run_for(1.5)
        x, y, _ = g.world.torso_pose("blue2")
        assert abs(x + 0.5) < 0.1 and abs(y) < 0.1            # kickoff_ours of player 2: (-0.5, 0)
        est = g.software["blue2"].blackboard["wcm.robot"].view("pose")
        assert abs(float(est[0]) - x) < 0.3 and abs(float(est[1]) - y) < 0.3, (list(est), x, y)
        assert g.software["blue2"].cognition.world.last_reset.startswith("placed")
