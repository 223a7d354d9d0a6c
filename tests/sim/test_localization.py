"""The world model on walking robots in MuJoCo with oracle percepts (the issue's "Must show"):
convergence from the sideline initialisation, kidnap recovery, a fall, same-coloured goals;
and bad input through the real blackboard. Figures: `touchline bench localize`."""
import math

import numpy as np
import pytest

from runtime.world import world_model
from runtime.world.params import load_localization_params
from runtime.world.pose_filter import wrap
from sim.scene import SceneConfig
from sim.software import install_software
from sim.world import World

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")


def oracle_scene(robots, ball=(0.0, 0.0), seed=31):
    return SceneConfig.model_validate({
        "scene": {"name": "localize-test", "description": "oracle robots", "field": "spl2013", "robot": "nao",
                  "timestep_s": 0.002, "seed": seed, "perception": "oracle"},
        "ball": {"position_m": list(ball)},
        "robots": [{"team": t, "number": n, "pose": list(p)} for t, n, p in robots],
    })


def error(world, software, rid):
    est = software[rid].cognition.world.pose
    truth = world.torso_pose(rid)
    return math.hypot(est[0] - truth[0], est[1] - truth[1]), abs(wrap(est[2] - truth[2])), est, truth


def run(world, software, rid, seconds, command, every=0.5):
    """Step `seconds`, calling command(t) each tick; (t, pos err, heading err, est, truth) every `every` s."""
    out = []
    ticks, each = int(seconds * 100), int(every * 100)
    for k in range(ticks):
        command(world.time_s)
        world.step(1)
        if k % each == each - 1:
            out.append((world.time_s, *error(world, software, rid)))
    return out


def walk(software, rid, vx=0.0, vy=0.0, va=0.0):
    m = software[rid].motion
    asked = software[rid].blackboard["mcm.motion"].read()["request"]
    if m.state != "walk" and (asked != "walk" or m.state == "stance"):   # again after a get-up
        m.request("walk")
    m.set_velocity(vx, vy, va)


FILTERS = ("particles", "rao_blackwellized")


def use_filter(monkeypatch, kind):
    """Every world model built from here on uses filter `kind` (localization.toml's `filter`)."""
    params = load_localization_params().model_copy(update={"filter": kind})
    monkeypatch.setattr(world_model, "load_localization_params", lambda: params)


@pytest.fixture
def sideline_walker():
    """blue2 on the right sideline of blue's half (x = -2.25, y = -3), facing in: where its
    world model starts (two clusters, one on each sideline)."""
    world = World(oracle_scene([("blue", 2, (-2.25, -3.0, 90.0))]))
    software = install_software(world)
    yield world, software
    software.close()
    world.close()


@pytest.fixture(params=FILTERS)
def walker_with_filter(request, monkeypatch):
    """The sideline walker with each pose filter."""
    use_filter(monkeypatch, request.param)
    world = World(oracle_scene([("blue", 2, (-2.25, -3.0, 90.0))]))
    software = install_software(world)
    assert software["blue2"].blackboard["wcm.status"].read()["filter"] == request.param
    yield world, software
    software.close()
    world.close()


def test_a_walking_robot_converges_from_the_sidelines(walker_with_filter):
    world, software = walker_with_filter
    wm = software["blue2"].cognition.world
    assert wm.filter.estimate()[1][1] > 2.0  # starts split between both sidelines

    def path(t):  # in, turn left toward the +x goal, forward, turn back
        if t < 6:
            walk(software, "blue2", 0.12, 0.0, 0.0)
        elif t < 10:
            walk(software, "blue2", 0.05, 0.0, -0.35)
        elif t < 16:
            walk(software, "blue2", 0.15, 0.0, 0.0)
        else:
            walk(software, "blue2", 0.0, 0.0, 0.4)

    log = run(world, software, "blue2", 22.0, path)
    settled = [e for e in log if e[0] > 3.0]
    assert max(e[1] for e in settled) < 0.3, [round(e[1], 2) for e in log]
    assert max(e[2] for e in settled) < math.radians(15)      # a turn's odometry error, briefly
    assert np.mean([e[2] for e in settled]) < math.radians(3)
    assert np.mean([e[1] for e in settled]) < 0.12
    assert software["blue2"].blackboard["wcm.robot"].read()["poseStd"][1] < 0.3   # one cluster left
    status = software["blue2"].blackboard["wcm.status"].read()
    assert status["mode"] == "tracking" and status["observations"] > 100 and status["injections"] == 0


def test_a_kidnapped_robot_recovers(walker_with_filter):
    world, software = walker_with_filter
    run(world, software, "blue2", 6.0, lambda t: walk(software, "blue2", 0.1, 0.0, 0.0))
    assert error(world, software, "blue2")[0] < 0.3
    world.place_robot("blue2", -3.0, 0.5, 0.0)   # carried 3.4 m and turned by 90 degrees
    assert error(world, software, "blue2")[0] > 3.0
    kidnapped = world.time_s
    log = run(world, software, "blue2", 16.0, lambda t: walk(software, "blue2", 0.0, 0.0, 0.35))
    # recovered: from when on the error stays below 0.5 m (the bench's measure: a first good
    # sample may still be followed by a second or two of a competing cluster)
    bad = [e[0] for e in log if e[1] >= 0.5]
    recovered = bad[-1] if bad else kidnapped
    assert recovered - kidnapped < 8.0 and log[-1][0] - recovered > 5.0, [round(e[1], 2) for e in log]
    assert software["blue2"].cognition.world.injections >= 1


def test_a_fall_randomises_the_heading_and_the_robot_relocalises(sideline_walker):
    world, software = sideline_walker
    run(world, software, "blue2", 4.0, lambda t: walk(software, "blue2", 0.1, 0.0, 0.0))
    x, y, a = world.torso_pose("blue2")
    world.place_robot("blue2", x, y, math.degrees(a), posture="front")   # falls on the spot
    wm = software["blue2"].cognition.world
    for _ in range(1500):   # the motion gets the robot up (at most 15 s)
        world.step(1)
        if wm.last_reset.startswith("fall"):
            break
    assert wm.last_reset.startswith("fall"), wm.last_reset
    headings = wm.filter.a
    assert np.hypot(np.cos(headings).mean(), np.sin(headings).mean()) < 0.5  # spread all round (a quarter re-seeded)
    log = run(world, software, "blue2", 12.0, lambda t: walk(software, "blue2", 0.0, 0.0, 0.4))
    trace = " ".join(f"{e[0]:.1f}s:{e[1]:.2f}m/{math.degrees(e[2]):.0f}deg" for e in log)
    assert all(e[1] < 0.4 and e[2] < math.radians(10) for e in log[-6:]), trace


def test_same_coloured_goals_a_robot_on_its_own_half_stays_there():
    """Initialised on the left sideline of its own half, a robot turning in place sees both
    yellow goals and never jumps to the mirrored pose in the other half."""
    world = World(oracle_scene([("blue", 3, (-2.25, 3.0, -90.0))]))
    software = install_software(world)
    try:
        log = run(world, software, "blue3", 20.0, lambda t: walk(software, "blue3", 0.0, 0.0, 0.35), every=0.25)
        assert all(e[3][0] < -0.5 for e in log), [round(e[3][0], 2) for e in log]   # estimate x: own half
        assert max(e[1] for e in log) < 0.4
        goal = software["blue3"].blackboard["wcm.status"].read()
        assert goal["observations"] > 50
    finally:
        software.close()
        world.close()


def test_garbage_detections_are_dropped_and_never_reach_the_pose(sideline_walker):
    world, software = sideline_walker
    bb = software["blue2"].blackboard
    wm = software["blue2"].cognition.world
    world.step(30)
    garbage = [{"detect": 1, "type": 3, "v1": [np.nan, 1, 0, 1], "v2": [1, np.inf, 0, 1]},
               {"detect": 1, "type": 0, "v1": [1e9, 0, 0, 1]},
               {"detect": 1, "type": 1, "v1": [-np.inf, np.nan, 0, 1]}]
    before = wm.dropped
    for g in garbage:
        bb["vcm.goal"].write_many(g)
        bb["vcm.corner"].write_many({"detect": 1, "type": 1, "v": [np.nan, np.nan, 0, 1]})
        bb["vcm.ball"].write_many({"detect": 1, "v": [np.inf, 0, 0, 1]})
        bb["vcm.line"].write_many({"detect": 1, "nLines": 1, "v1x": [np.nan] * 12})
        wm.update()   # the percepts as they are in shm now (the cognition loop calls this after perception)
        for table in ("wcm.robot", "wcm.ball", "wcm.goal"):
            values = bb[table].read()
            assert all(np.all(np.isfinite(v)) for v in values.values() if isinstance(v, np.ndarray)), table
    assert wm.dropped - before >= 3 * 4
    assert bb["wcm.status"].read()["dropped"] >= wm.dropped
    assert error(world, software, "blue2")[0] < 0.5


def hold_in_the_air(world, rid, ticks):
    """A referee's hand: the robot's root held 0.3 m above where it stands for `ticks` ticks."""
    k = world.robot_ids.index(rid)
    a, b = world.root_qadr[k], world.root_dadr[k]
    z = world.data.qpos[a + 2] + 0.3
    for _ in range(ticks):
        world.data.qpos[a + 2] = z
        world.data.qvel[b:b + 6] = 0.0
        world.step(1)


def test_game_states_initial_penalised_and_a_manual_placement_in_set(sideline_walker):
    world, software = sideline_walker
    bb, wm = software["blue2"].blackboard, software["blue2"].cognition.world
    bb["gcm.game"].write(state=0)                     # initial: on the sidelines, both of them
    world.step(30)
    status = bb["wcm.status"].read()
    assert status["mode"] == "sidelines" and bb["wcm.robot"].read()["poseStd"][1] > 2.0
    bb["gcm.game"].write(state=3)                     # playing: it finds its sideline
    world.step(300)
    assert bb["wcm.status"].read()["mode"] == "tracking" and error(world, software, "blue2")[0] < 0.3
    penalty = np.zeros(5)
    penalty[1] = 1                                    # player 2 penalised
    bb["gcm.game"].write(penalty=penalty)
    world.step(30)
    assert bb["wcm.status"].read()["mode"] == "penalised" and "penalised" in wm.last_reset
    bb["gcm.game"].write(state=2, penalty=np.zeros(5), kickoff=1)   # set: back from the penalty
    world.step(30)
    expected = wm.set_position(True)                  # player 2's set position (kickoff_ours)
    assert wm.last_reset.startswith("back from penalty")
    assert math.hypot(wm.pose[0] - expected[0], wm.pose[1] - expected[1]) < 0.3
    # a referee lifts it from the sideline and puts it down at its set position
    world.place_robot("blue2", -1.0, -2.9, 90.0)
    world.step(100)
    hold_in_the_air(world, "blue2", 60)
    world.place_robot("blue2", expected[0], expected[1], math.degrees(expected[2]))
    world.step(30)
    assert wm.last_reset.startswith("placed"), wm.last_reset
    assert error(world, software, "blue2")[0] < 0.3
