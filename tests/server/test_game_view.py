"""The game viewer's state (server/game_view.py) from a real session on the game scene: scoreboard from
the built-in GameController, roles from the robots' blackboards, penalties, crashes and goals in the
event feed, each robot's team-mate view from wcm.team (or "no team play" without it)."""
from __future__ import annotations

import json
import uuid

import pytest

from runtime.shm.schema import TableSchema, array, scalar
from runtime.shm.tables import TABLES, register
from server.field_view import FieldFeed
from server.game_view import GameView, classify, role_of, team_view
from server.routers.game import GameState
from server.session import GameControllerOptions, Session
from sim.game import GameEvent


def wcm_team_schema() -> TableSchema:
    """The contract's wcm.team (GAME.md) when team play has not registered its own yet."""
    if "wcm.team" in TABLES:
        return TABLES["wcm.team"]
    fields = [scalar(n) for n in ("attacker_eta", "defender_eta", "supporter_eta", "goalie_alive")]
    fields += [array(n, 3) for n in ("attacker_pose", "defender_pose", "supporter_pose", "goalie_pose")]
    fields += [array(n, 5) for n in ("mate_age", "mate_role", "mate_x", "mate_y", "mate_a", "mate_ball_x",
                                      "mate_ball_y", "mate_ball_age", "mate_eta", "mate_fallen", "mate_penalised")]
    fields += [scalar(n) for n in ("confused", "confused_since", "flips", "role_changes", "sent", "received",
                                   "dropped_size", "dropped_malformed", "dropped_team", "dropped_own", "formula")]
    return register(TableSchema("wcm", "team", tuple(fields), "team play (test stand-in)"))


@pytest.fixture(scope="module")
def session():
    s = Session("game", shm_namespace=f"gv{uuid.uuid4().hex[:8]}", gamecontroller=GameControllerOptions(port=0))
    s.step(3)  # every robot's GameController receiver has written gcm.game / gcm.team once
    yield s
    s.close()


@pytest.fixture(scope="module")
def view(session):
    v = GameView(session)
    yield v
    v.close()


def robot(state, rid):
    return next(r for r in state["robots"] if r["id"] == rid)


def test_scoreboard_and_roles_from_team_play(session, view):
    st = view.state()
    b = st["scoreboard"]
    assert b["source"] == "gamecontroller" and b["state"] == "initial" and b["half"] == 1
    assert b["secs_remaining"] == 600 and [(t["team"], t["number"], t["score"]) for t in b["teams"]] == \
        [("blue", 25, 0), ("red", 26, 0)]
    # every robot of the game scene plays, so runs team play (runtime/team): before the first set
    # it has written the player number's role (the same the behaviour would assume without it)
    assert len(st["robots"]) == 10 and st["team_play"] is True
    letters = {r["id"]: (r["role_letter"], r["role_source"]) for r in st["robots"]}
    assert letters["blue1"] == ("G", "team") and letters["red2"] == ("A", "team")
    assert letters["blue5"] == ("D2", "team")
    assert all(r["team_view"] is not None for r in st["robots"])
    # without team play the player number decides, as body_player.role_of does
    assert role_of(0.0, 5, False) == (4, "number") and role_of(0.0, 1, False) == (0, "number")
    assert not any(r["penalty"] or r["crashed"] or r["fallen"] for r in st["robots"])


def test_a_role_written_on_the_blackboard_shows(session, view):
    session.call(lambda w: session.software["blue2"].blackboard["gcm.team"].write(role=3))
    session.step(1)
    r = robot(view.state(), "blue2")
    assert (r["role"], r["role_letter"], r["role_name"], r["role_source"]) == (3, "S", "supporter", "team")
    # the 2D field view draws the same letters on the robots
    feed = FieldFeed(session, view.shm)
    roles = {e["id"]: e.get("role") for e in json.loads(feed.message(session.frame))["robots"]}
    assert (roles["blue1"], roles["blue2"], roles["blue3"], roles["red4"]) == ("G", "S", "D", "S")
    session.call(lambda w: session.software["blue2"].blackboard["gcm.team"].write(role=0))


def test_playing_a_penalty_and_a_goal_reach_scoreboard_robots_and_feed(session, view):
    session.call(lambda w: session.gc.set_state("ready"))
    session.call(lambda w: session.gc.set_state("set"))
    session.call(lambda w: session.gc.set_state("playing"))
    session.call(lambda w: session.gc.penalise("red3", 2))
    session.step(2)
    st = view.state()
    assert st["scoreboard"]["state"] == "playing"
    r = robot(st, "red3")
    assert r["penalty"] == 2 and r["penalty_name"] == "player pushing" and r["penalty_left_s"] == pytest.approx(30, abs=0.1)
    assert next(t for t in st["scoreboard"]["teams"] if t["team"] == "red")["penalised"] == 1
    assert st["event_source"] == "game"  # the session runs a sim.game.Game
    pen = [e for e in st["events"] if e["kind"] == "penalty"]
    assert pen and "red3 penalised" in pen[-1]["message"]
    assert [e["message"].split()[1].rstrip(",") for e in st["events"] if e["kind"] == "state"][-3:] == \
        ["ready", "set", "playing"]

    session.call(lambda w: session.gc.goal("blue"))
    session.step(1)
    st = view.state()
    assert [t["score"] for t in st["scoreboard"]["teams"]] == [1, 0]
    assert st["scoreboard"]["state"] == "ready" and st["scoreboard"]["kick_off"] == "red"
    goal = [e for e in st["events"] if e["kind"] == "goal"][-1]
    assert goal["team"] == "blue" and goal["time_s"] == pytest.approx(st["time_s"], abs=0.02)
    seqs = [e["seq"] for e in st["events"]]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)


def test_a_crashed_robot_shows_as_crashed_and_in_the_feed(session, view):
    def boom():
        raise RuntimeError("test: the software of blue5 raised")

    session.call(lambda w: w.controllers.__setitem__("blue5", boom))
    session.step(1)
    st = view.state()
    assert robot(st, "blue5")["crashed"] is True and robot(st, "blue4")["crashed"] is False
    crash = [e for e in st["events"] if e["kind"] == "crash"]
    assert crash and crash[-1]["robot"] == "blue5"


def test_team_mate_view_from_wcm_team(session, view):
    schema = wcm_team_schema()
    board = session.software["blue3"].blackboard

    team = session.software["blue3"].cognition.team

    def make(w):
        session.software["blue3"].cognition.team = None   # its own team play would rewrite the table
        if "wcm.team" not in board:
            board.create(schema)
        board["wcm.team"].write(mate_age=[0.2, -1, 0.43, 1.5, 7.0], mate_role=[0, 1, 2, 3, 4],
                                mate_x=[-4.2, 0.5, -1.0, 0.0, -2.0], mate_y=[0, 1, -1, 0.5, 2],
                                mate_a=[0, 0, 3.14159, 0, 0], mate_eta=[1e6, 3.25, 8.0, 1e6, 12.0],
                                mate_ball_age=[0.1, -1, 0.2, 2.0, 9.0], confused=1, flips=2, role_changes=4,
                                received=17, dropped_malformed=3)
        board.writer("gcm.team").write(role=2)
    session.call(make)
    session.step(1)
    view._present_at = -1e9  # the new table: look again now rather than within a second
    st = view.state()
    assert st["team_play"] is True
    r = robot(st, "blue3")
    assert (r["role_letter"], r["role_source"]) == ("D", "team")
    tv = r["team_view"]
    assert [m["age"] for m in tv["mates"]] == [0.2, None, 0.4, 1.5, 7.0]
    assert [m["role"] for m in tv["mates"]] == [0, 1, 2, 3, 4]
    assert tv["mates"][0]["eta"] is None and tv["mates"][1]["eta"] == round(3.25, 1)  # 1e6: infinite
    assert r["eta"] == 8.0  # its own entry (player 3)
    assert tv["mates"][2]["pose"] == [-1.0, -1.0, 3.142]
    assert (tv["confused"], tv["flips"], tv["role_changes"], tv["received"]) == (True, 2, 4, 17)
    assert tv["dropped"]["malformed"] == 3
    assert robot(st, "blue4")["team_view"] is not None  # the others have their own
    assert GameState.model_validate(st).robots[2].team_view.mates[1].age is None  # GET /api/game's model fits
    session.call(lambda w: setattr(session.software["blue3"].cognition, "team", team))


def test_events_of_a_game_win_over_the_session_log(session, view):
    session.step(1)  # a new frame: the view builds its state afresh
    t = session.frame.time_s
    real = session.game.events
    session.game.events = [
        GameEvent(t, "goal", "goal for red: red2 shot it over the line", team="red", robot="red2"),
        GameEvent(t, "gamecontroller", "GameController: goal for red (blue 1 : 1 red); ready, kick-off blue"),
        GameEvent(t, "flip", "blue2 flipped back by the goalie's ball", team="blue", robot="blue2"),
        GameEvent(t, "gamecontroller", "GameController: red1 penalised: 4 inactive player", robot="red1")]
    try:
        st = view.state()
        assert st["event_source"] == "game" and st["events_total"] == 4
        # the GameController's line of the referee's goal is not shown twice
        # blue5's crash (an earlier test) comes from the world's faults: no one in this game reported it
        assert [(e["kind"], e["robot"]) for e in st["events"] if e["seq"] < 0] == [("crash", "blue5")]
        assert [(e["seq"], e["kind"]) for e in st["events"] if e["seq"] >= 0] == [(0, "goal"), (2, "flip"), (3, "penalty")]
        assert st["events"][0]["kind"] == "crash" and st["events"][-1]["robot"] == "red1"
        assert st["events"][1]["team"] == "red"
    finally:
        session.game.events = real


def test_classify_and_role_rules():
    assert classify("gamecontroller", "GameController: goal for red taken back (blue 0 : 0 red)") == ("goal_undone", "red")
    assert classify("log", "GameController: ball out by blue: drop-in") == ("ball_out", "blue")
    assert classify("log", "GameController: blue2 unpenalised (the operator)") == ("unpenalised", None)
    assert classify("log", "GameController: playing") == ("state", None)
    assert classify("log", "blue3 stopped: RuntimeError: x", "error") == ("crash", None)
    assert classify("log", "scene reset") == ("log", None)
    assert classify("log", "slow", "warning") == ("warning", None)
    assert classify("fall", "blue4 fell") == ("fall", None)
    assert role_of(0.0, 1, False) == (0, "number") and role_of(0.0, 3, False) == (2, "number")
    assert role_of(0.0, 3, True) == (0, "team")  # team play may make anyone the goalie
    assert role_of(4.0, 2, False) == (4, "gcm") and role_of(float("nan"), 5, False) == (4, "number")
    tv = team_view({"mate_age": [-1.0] * 5, "mate_eta": [1e6] * 5})
    assert all(m["age"] is None and m["eta"] is None and m["pose"] is None for m in tv["mates"])
    assert tv["confused"] is None and tv["dropped"] == {}


def test_without_the_builtin_gamecontroller_the_robots_tell_the_score():
    import numpy as np

    from server.game_view import scoreboard_from_robots
    blue = {"state": np.float64(3), "half": np.float64(2), "time_remaining": np.float64(212.3), "our_score": np.float64(2),
            "opponent_score": np.float64(1), "penalty": np.array([0, 4, 0, 0, 0.0])}
    board = scoreboard_from_robots({"blue": blue}, {"blue": 25, "red": 26})
    assert (board["source"], board["state"], board["half"], board["secs_remaining"]) == ("robots", "playing", 2, 213)
    # red's score from blue's opponent_score when no red robot reports
    assert [(t["team"], t["number"], t["score"], t["penalised"]) for t in board["teams"]] == \
        [("blue", 25, 2, 1), ("red", 26, 1, None)]
    assert scoreboard_from_robots({}, {"blue": 25, "red": 26}) is None
