"""The Game FSM follows gcm.game and drives the Body and Head machines (reference §6.1).

Here the Body and Head machines are minimal ones with the states the Game FSM forces, so this test
is about the Game FSM alone; the real machines have their own tests."""
import pytest

from runtime.behaviour.behaviour import Behaviour
from runtime.behaviour import game
from runtime.fsm import Fsm, State
from runtime.motion.motion import Motion
from runtime.motion.walk import Walk
from runtime.shm import Blackboard

BODY = ("bodyIdle", "bodyStart", "bodyStop", "bodyReady", "bodyUnpenalized")
HEAD = ("headIdle", "headStart", "headReady", "headTrack", "headKick")


def _machine(name, states):
    return lambda ctx: Fsm(name, {s: State() for s in states}, (), states[0], ctx.clock, table=ctx.fsm_table)


@pytest.fixture
def robot(single):
    rid = single.robot_ids[0]
    bb = Blackboard(rid, "testgamefsm", ("gcm.game", "gcm.team", "gcm.fsm"), reclaim=True)
    bb["gcm.team"].write(player_id=2.0, color=1.0)
    r = single.robots[rid]
    motion = Motion(r, bb, walk=Walk(r, bb))
    beh = Behaviour(rid, r, bb, motion, head_builder=_machine("head", HEAD), body_builder=_machine("body", BODY))
    yield single, r, bb, beh
    bb.close()


def _run(world, beh, state=None, penalty=None, ticks=5):
    if state is not None:
        beh.ctx.blackboard["gcm.game"].write(state=float(state))
    if penalty is not None:
        pen = [0.0] * 5
        pen[1] = float(penalty)
        beh.ctx.blackboard["gcm.game"].write(penalty=pen)
    for _ in range(ticks):
        beh.tick()
        world.step(1)


def test_game_fsm_follows_the_game_state_and_sets_body_head_and_leds(robot):
    world, r, bb, beh = robot
    fsms = beh.fsms
    assert fsms["game"].state == "gameInitial"
    expect = [(game.READY, "gameReady", "bodyReady", "headReady", game.BLUE),
              (game.SET, "gameSet", "bodyStop", "headTrack", game.YELLOW),
              (game.PLAYING, "gamePlaying", "bodyStart", "headStart", game.GREEN)]
    for code, g, b, h, led in expect:
        _run(world, beh, state=code)
        assert (fsms["game"].state, fsms["body"].state, fsms["head"].state) == (g, b, h)
        assert tuple(r.leds["chest"]) == pytest.approx(led)
        assert bb["gcm.fsm"].read()["game_state"] == g
    assert bb["gcm.fsm"].read()["game_last"].startswith("gameSet -playing-> gamePlaying")
    # penalised while playing: idle; cleared: walks back in (bodyUnpenalized)
    _run(world, beh, penalty=5)
    assert (fsms["game"].state, fsms["body"].state) == ("gamePenalized", "bodyIdle")
    assert tuple(r.leds["chest"]) == pytest.approx(game.RED)
    _run(world, beh, penalty=0)
    assert (fsms["game"].state, fsms["body"].state) == ("gamePlaying", "bodyUnpenalized")
    _run(world, beh, state=game.FINISHED)
    assert fsms["game"].state == "gameFinished"
    events = [(t.source, t.event, t.target) for t in fsms["game"].history]
    assert events == [("gameInitial", "ready", "gameReady"), ("gameReady", "set", "gameSet"),
                      ("gameSet", "playing", "gamePlaying"), ("gamePlaying", "penalized", "gamePenalized"),
                      ("gamePenalized", "unpenalized", "gamePlaying"), ("gamePlaying", "finished", "gameFinished")]
    assert fsms["game"].history[3].values == {"state": 3.0, "penalised": 1.0}


def test_set_turns_the_fall_check_off_and_playing_back_on(robot):
    world, r, bb, beh = robot
    _run(world, beh, state=game.SET)
    assert not beh.ctx.motion.fall_check_enabled()
    _run(world, beh, state=game.PLAYING)
    assert beh.ctx.motion.fall_check_enabled()


def test_initial_is_not_penalisable_and_penalised_ready_waits(robot):
    world, r, bb, beh = robot
    _run(world, beh, penalty=5)
    assert beh.fsms["game"].state == "gameInitial"  # a penalty in initial changes nothing (UPenn)
    _run(world, beh, state=game.READY)
    assert beh.fsms["game"].state == "gamePenalized"
    _run(world, beh, state=game.SET, penalty=0)
    assert beh.fsms["game"].state == "gameSet"


# ---- driven only by UDP packets (the Must-show) ----------------------------------------------

def test_a_robot_follows_real_gamecontroller_packets_through_the_whole_game(request):
    """initial → ready → set → playing → penalized → playing → finished, each step only a real v18
    packet on the loopback to the robots' UDP hub; the goalie's own Body/Head machines follow."""
    import socket

    from runtime.gamecontroller import packets as P
    from sim.network import UdpHub
    from sim.scene import SceneConfig
    from sim.software import install_software
    from sim.world import World

    scene = SceneConfig.model_validate({
        "scene": {"name": "gc-test", "field": "spl2013", "robot": "nao", "timestep_s": 0.002, "seed": 5,
                  "perception": "oracle", "behaviour": True},
        "ball": {"position_m": [0.0, 0.0]},
        "robots": [{"team": "blue", "number": 1, "pose": [-2.55, -3.0, 90.0]}]})
    with UdpHub("127.0.0.1", 0) as hub, World(scene) as world, \
            install_software(world, f"gcfsm{request.node.name[-8:]}", network=hub) as software, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gc:
        fsms = software["blue1"].behaviour.fsms
        packet = P.GameControlData.default(18)

        def send(state, penalty=0, seconds=1.0):
            packet.state = state
            packet.teams[0].players[0].penalty = penalty
            packet.teams[0].players[0].secs_till_unpenalised = 30 if penalty else 0
            packet.packet_number = (packet.packet_number + 1) % 256
            for _ in range(int(seconds * 2)):  # 2 Hz, as a GameController sends
                gc.sendto(P.build_control(packet), ("127.0.0.1", hub.gc_port))
                hub.expect(1)
                world.step(50)
            return fsms["game"].state, fsms["body"].state

        assert fsms["game"].state == "gameInitial"
        assert send(P.STATE_READY) == ("gameReady", "bodyReady")
        assert send(P.STATE_SET) == ("gameSet", "bodyStop")
        assert send(P.STATE_PLAYING)[0] == "gamePlaying"
        assert send(P.STATE_PLAYING, penalty=2) == ("gamePenalized", "bodyIdle")
        assert send(P.STATE_PLAYING)[0] == "gamePlaying"
        assert send(P.STATE_FINISHED) == ("gameFinished", "bodyIdle")
        assert [t.target for t in fsms["game"].history] == [
            "gameReady", "gameSet", "gamePlaying", "gamePenalized", "gamePlaying", "gameFinished"]
        control = software["blue1"].blackboard["gcm.control"].read()
        assert control["accepted"] >= 12 and control["mode"] == "gamecontroller"
