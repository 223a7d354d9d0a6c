"""Game.snapshot / Game.restore (issue #16 item 6, Must show: "a branch resumed from a snapshot equals the
original run"): the 10-robot game scene on oracle percepts with every robot's behaviour, the built-in
GameController in playing over real UDP on the loopback, real shared memory. A run from a snapshot is
compared with the original bit for bit: every body's qpos/qvel each tick, every robot's blackboard
bytes, the GameController's state, the hub's queues and the events."""
from __future__ import annotations

import numpy as np
import pytest

from sim.game import Game, GameSnapshot, SceneMismatch
from sim.network import UdpHub
from sim.scene import NetworkImpairment, load_scene

N = 120  # ticks per compared run (1.2 s of play: robots walk, the GameController sends packets)
# the game scene with a lossy, slow Wi-Fi: team messages dropped, delayed and reordered by seeded draws,
# so a snapshot has datagrams on their simulated way and the impairment's random state in it
SCENE = load_scene("game").model_copy(update={"network": NetworkImpairment(drop=0.2, delay_s=0.05, jitter_s=0.05,
                                                                            reorder=True)})


def _record(game: Game, ticks: int) -> dict:
    """Run `ticks` ticks, keeping what the comparison needs."""
    d = game.world.data
    qpos, qvel, boards = [], [], []
    for t in range(ticks):
        game.step(1)
        qpos.append(d.qpos.copy())
        qvel.append(d.qvel.copy())
        if t % 20 == 19:
            boards.append({rid: sw.blackboard.snapshot() for rid, sw in game.software.items()})
    gc = game.gc.status()
    for key in ("wall_time", ):  # nothing wall-clock based is in the status; keep the check explicit
        gc.pop(key, None)
    return {"qpos": np.array(qpos), "qvel": np.array(qvel), "boards": boards, "gc": gc,
            "gc_state": game.gc.snapshot(), "events": list(game.events), "tick": game.world.tick,
            "faults": [f[:3] for f in game.world.faults], "inbox": game.hub.snapshot()["inboxes"],
            "returns": game.hub.stats()["returns"]}


def snap_state(game: Game, snap: GameSnapshot) -> dict:
    """The snapshot's contents (what restore would load), for looking into it."""
    from sim import snapshot as sm

    return sm.loads(snap.blob, {**game._shared(), **game._anchors()})


def _same(a: dict, b: dict) -> None:
    assert a["tick"] == b["tick"]
    assert np.array_equal(a["qpos"], b["qpos"]), "body poses differ"
    assert np.array_equal(a["qvel"], b["qvel"]), "body velocities differ"
    assert len(a["boards"]) == len(b["boards"])
    for k, (x, y) in enumerate(zip(a["boards"], b["boards"])):
        for rid in x:
            for table in x[rid]:
                assert x[rid][table] == y[rid][table], f"{rid} {table} differs at sample {k}"
    assert a["gc"] == b["gc"]
    assert a["gc_state"] == b["gc_state"]
    assert a["events"] == b["events"]
    assert a["faults"] == b["faults"]
    assert a["inbox"] == b["inbox"]


@pytest.fixture(scope="module")
def hub():
    with UdpHub(gc_port=0, return_port=0) as h:
        yield h


@pytest.fixture(scope="module")
def played(hub):
    """A game in playing for a while, a snapshot, and the original run from it."""
    game = Game(SCENE, hub=hub)
    game.gc.set_state("ready")
    game.step(30)
    game.gc.set_state("set")
    game.step(10)
    game.gc.set_state("playing")
    game.step(60)
    for _ in range(60):  # on to a tick with team messages on their simulated way (5 Hz, 50-100 ms late)
        if game.hub.snapshot()["delayed"]:
            break
        game.step(1)
    snap = game.snapshot()
    original = _record(game, N)
    yield game, snap, original
    game.close()


def test_the_original_run_is_not_trivial(played):
    game, snap, original = played
    assert isinstance(snap, GameSnapshot) and 100 <= snap.tick < 160
    moved = np.abs(original["qpos"][-1] - original["qpos"][0]).max()
    assert moved > 0.05, "nothing moved: the comparison would prove nothing"
    assert original["returns"] > 0, "no return packets went over the hub"
    assert original["gc"]["state"] == "playing"
    assert any(ev.kind == "gamecontroller" for ev in original["events"])
    assert not original["faults"]
    stats = game.hub.stats()
    assert stats["delayed"] > 0 and stats["impaired_dropped"] > 0, "the team messages' impairment never acted"
    in_flight = [item for item in snap_state(game, snap)["hub"]["delayed"]]
    assert in_flight, "no team message was on its way at the snapshot: the test would not show they are kept"
    assert snap.fingerprint["scene"] == "game"


def test_a_branch_from_a_snapshot_equals_the_original_run(played):
    game, snap, original = played
    motion = game.software["blue3"].motion
    game.restore(snap)
    assert game.world.tick == snap.tick
    assert game.software["blue3"].motion is motion  # identity kept: outside references stay valid
    for rid in game.software:
        assert game.software.running(rid)
    _same(_record(game, N), original)


def test_restoring_twice_gives_the_same_run_again(played):
    game, snap, original = played
    game.step(7)  # somewhere else first
    game.restore(snap)
    game.restore(snap)
    _same(_record(game, N), original)


def test_restore_into_a_fresh_game_of_the_same_scene(played, hub):
    game, snap, original = played
    fresh = Game(SCENE, hub=hub)
    try:
        assert fresh.world.tick == 0
        fresh.restore(snap)
        assert fresh.world.tick == snap.tick
        _same(_record(fresh, N), original)
    finally:
        fresh.close()


def test_a_snapshot_of_another_scene_is_refused(played):
    game, snap, _ = played
    with Game("single", network=False, gamecontroller=False) as other:
        tick = other.world.tick
        with pytest.raises(SceneMismatch, match=r"scene 'game'.*scene 'single'.*robots differ"):
            other.restore(snap)
        assert other.world.tick == tick  # nothing changed
        own = other.snapshot()
    with pytest.raises(SceneMismatch, match="scene 'single'"):
        game.restore(own)


def test_a_snapshot_needs_the_same_network(played):
    _, snap, _ = played
    with Game(SCENE) as own_ports:  # its own hub on other free ports
        with pytest.raises(SceneMismatch, match="network"):
            own_ports.restore(snap)


def test_restore_wants_a_snapshot(played):
    game, _, _ = played
    with pytest.raises(TypeError, match="GameSnapshot"):
        game.restore({"tick": 3})


def test_restore_puts_back_a_robot_that_stopped_after_the_snapshot(played):
    game, snap, _ = played
    game.restore(snap)
    sw = game.software
    # a fault stops blue2 after the snapshot (what World._run_controllers does), a trial takes red4
    del game.world.controllers["blue2"]
    game.world.faults.append((game.time_s, "blue2", "RuntimeError: boom", ""))
    sw.take("red4")
    assert not sw.running("blue2") and not sw.running("red4")
    game.restore(snap)
    assert sw.running("blue2") and sw.running("red4")
    assert game.world.faults == []
    assert game.world.controllers["blue2"] is sw["blue2"].controller


def test_a_game_without_network_snapshots_and_restores():
    """`Game(network=False)` (the dashboard's --gamecontroller none): no hub, no GameController."""
    with Game("single", network=False, gamecontroller=False) as g:
        assert g.hub is None and g.gc is None
        g.software["blue1"].motion.request("walk")
        g.software["blue1"].motion.set_velocity(0.1, 0.0, 0.0)
        g.step(20)
        snap = g.snapshot()
        g.step(40)
        first = g.world.data.qpos.copy()
        g.restore(snap)
        g.step(40)
        assert np.array_equal(g.world.data.qpos, first)


def test_what_cannot_be_snapshotted_is_named():
    from sim.snapshot import SnapshotError

    with Game("single", network=False, gamecontroller=False) as g:
        g.software["blue1"].motion.callback = lambda: None  # e.g. a closure hooked into the software
        with pytest.raises(SnapshotError, match="cannot snapshot the game.*local object"):
            g.snapshot()
    with pytest.raises(ValueError, match="network=False.*no UDP hub"):
        Game("single", network=False)
