"""The localization benchmark's own logic (tests/bench/bench_localize.py): pose errors and the
flipped test, kidnap recovery time, the kidnap windows, the sideline starts, the driving command,
a robot without estimates counting as the maximal error; and, in MuJoCo, the path driving, the
kidnap and a crashed robot's frames."""
import inspect
import math

import numpy as np
import pytest

from server.cli_bench import harness, load

bench = load("localize")


def test_quick_options_are_options_of_run_with_their_types():
    params = inspect.signature(bench.run).parameters
    for name, value in bench.QUICK.items():
        assert name in params and type(value) is type(params[name].default), name
    assert bench.QUICK["modes"] == "oracle"  # no rendering in the fault-injection test


def test_pose_errors_position_and_wrapped_heading():
    truth = np.array([[1.0, 2.0, math.radians(179.0)], [0.0, 0.0, 0.0]])
    est = np.array([[1.3, 2.4, math.radians(-179.0)], [0.0, 0.0, 0.0]])
    pos, head, flipped = bench.pose_errors(est, truth)
    assert pos == pytest.approx([0.5, 0.0])
    assert np.degrees(head) == pytest.approx([2.0, 0.0])  # across ±180, not 358
    assert not flipped.any()


def test_flipped_is_a_large_error_that_the_mirrored_pose_fits_better():
    truth = np.array([[2.0, 1.0, 0.3]] * 3 + [[0.3, 0.2, 0.0]])
    est = np.array([
        [-2.0, -1.0, 0.3 + math.pi],  # the mirror: flipped
        [-1.5, -1.2, 0.3],  # near the mirror: flipped
        [2.0, -1.0, 0.3],  # 2 m off but the mirror (−2, 1) is farther: lost, not flipped
        [-0.3, -0.2, math.pi],  # the mirror of a pose near the centre: error 0.72 m < 1 m, not flipped
    ])
    pos, _, flipped = bench.pose_errors(est, truth)
    assert pos[0] == pytest.approx(math.hypot(4.0, 2.0))
    assert flipped.tolist() == [True, True, False, False]


def test_a_frame_without_an_estimate_is_the_maximal_error_and_not_flipped():
    truth = np.array([[1.0, 1.0, 0.0], [-3.0, 2.0, 1.0]])
    est = np.array([[np.nan] * 3, [np.inf, 0.0, 0.0]])
    pos, head, flipped = bench.pose_errors(est, truth)
    assert pos.tolist() == [bench.MAX_POS_ERR_M] * 2 and bench.MAX_POS_ERR_M == pytest.approx(math.hypot(9, 6))
    assert head.tolist() == [math.pi] * 2
    assert not flipped.any()


def _series(seconds=20.0, dt=0.03):
    return np.arange(0.0, seconds, dt)


def test_recovery_time_is_until_the_error_stays_small_for_two_seconds():
    t = _series()
    err = np.where(t < 5.0, 0.1, 3.0)  # kidnapped at 5 s
    err[(t >= 8.0)] = 0.3  # back under 0.5 m from 8 s ...
    err[(t >= 9.0) & (t < 9.1)] = 0.8  # ... a blip at 9 s: the stretch starts again after it
    s, ok = bench.recovery_time(t, err, 5.0, 20.0)
    assert ok and s == pytest.approx(9.1 - 5.0, abs=0.031)
    # without the blip: from 8 s
    err[(t >= 9.0) & (t < 9.1)] = 0.3
    s, ok = bench.recovery_time(t, err, 5.0, 20.0)
    assert ok and s == pytest.approx(3.0, abs=0.031)
    # good frames before the kidnap do not count
    s, ok = bench.recovery_time(t, np.where(t < 5.0, 0.1, 3.0), 5.0, 20.0)
    assert not ok and s == pytest.approx(15.0)


def test_a_good_stretch_shorter_than_two_seconds_at_the_end_is_not_a_recovery():
    t = _series()
    err = np.where(t < 18.5, 3.0, 0.1)  # good only in the last 1.5 s
    s, ok = bench.recovery_time(t, err, 4.0, 20.0)
    assert not ok and s == pytest.approx(16.0)


def test_the_five_seconds_after_a_kidnap_are_excluded():
    t = _series()
    mask = bench.excluded(t, [6.0])
    assert mask[(t >= 6.0) & (t < 11.0)].all() and not mask[(t < 6.0) | (t >= 11.0)].any()
    assert not bench.excluded(t, []).any()


def test_figures_of_a_robot_whose_world_model_never_updates_are_maximal():
    t = list(_series(10.0))
    track = bench.Track("blue2", (-2.25, -3.0, 90.0), t=t, truth=[np.array([-2.0, -2.5, 1.5])] * len(t),
                        est=[np.full(3, np.nan)] * len(t), kidnap_t=4.0, kidnap_to=(1.0, 1.0, 0.0))
    f = bench.figures(track, 10.0)
    assert f.missing == f.frames == len(t)
    assert np.all(f.pos == bench.MAX_POS_ERR_M) and len(f.pos) + len(f.after_kidnap) == len(t)
    assert f.kidnap_ok == [False] and f.kidnap_s == [pytest.approx(6.0)]
    # a good estimate that stops updating halfway counts the rest as maximal
    est = [np.array([-2.0, -2.5, 1.5]) if ti < 5.0 else np.full(3, np.nan) for ti in t]
    half = bench.figures(bench.Track("blue2", (0, 0, 0), t=t, truth=track.truth, est=est), 10.0)
    assert np.mean(half.pos) == pytest.approx(bench.MAX_POS_ERR_M * np.mean(np.array(t) >= 5.0))


def test_sideline_starts_are_the_filters_initial_clusters_chosen_by_the_seed():
    for seed in range(20):
        starts = bench.sideline_starts(4, np.random.default_rng(seed))
        assert [(team, n) for team, n, _ in starts] == list(bench.ROBOT_ORDER)
        for team, _, (x, y, h) in starts:
            assert abs(abs(y) - 3.0) < 1e-9 and h == (90.0 if y < 0 else -90.0)  # facing into the field
            assert abs(x - (-2.25 if team == "blue" else 2.25)) <= 0.3
        for team in ("blue", "red"):
            assert sorted(y for t, _, (_, y, _) in starts if t == team) == [-3.0, 3.0]
    sides = {tuple(y for *_, (_, y, _) in bench.sideline_starts(4, np.random.default_rng(s))) for s in range(20)}
    assert len(sides) > 1  # the seed chooses the sideline


def test_a_kidnap_goes_where_its_mirror_is_the_farther_explanation():
    assert bench.kidnap_spot_ok((-2.0, 1.0), (-2.0, -1.5))  # 2.5 m; its mirror (2, 1.5) 4.03 m away
    assert not bench.kidnap_spot_ok((-2.99, 2.14), (2.03, -0.82))  # 5.8 m: the mirror is 1.6 m away
    assert not bench.kidnap_spot_ok((-2.0, 1.0), (-1.0, 0.0))  # 1.4 m: too short
    assert not bench.kidnap_spot_ok((0.1, 0.0), (0.1, 2.5))  # from the centre: the mirror as near
    assert not bench.kidnap_spot_ok((-2.0, 1.0), (-2.0, -1.5), [(-2.5, -1.8)])  # onto another robot


def test_drive_command_turns_towards_the_target_first_then_walks():
    pose = np.array([0.0, 0.0, 0.0])
    vx, vy, va = bench.drive_command(pose, np.array([-1.0, 0.5]), 0.2)  # behind, to the left
    assert vx == 0.0 and vy == 0.0 and va > 0
    vx, _, va = bench.drive_command(pose, np.array([0.0, -2.0]), 0.2)  # to the right
    assert vx == 0.0 and va < 0
    vx, _, va = bench.drive_command(pose, np.array([2.0, 0.2]), 0.2)  # ahead, a little left
    assert vx == pytest.approx(0.2) and 0 < va <= 0.5
    vx, _, _ = bench.drive_command(np.array([1.0, 1.0, math.pi / 2]), np.array([1.0, 1.2]), 0.2)  # close
    assert 0.05 < vx < 0.2


def test_robots_walk_their_paths_inside_the_field_and_one_is_kidnapped():
    tracks = bench.run_mode("oracle", 12.0, 2, 1, True)
    assert len(tracks) == 2
    for rid, tr in tracks.items():
        truth = np.array(tr.truth)
        assert len(tr.t) == 400  # every 3rd tick of 12 s: one frame each
        assert tr.walked_m > 1.0, rid  # stood up, then walked
        assert tr.falls == 0, rid
        assert np.all(np.abs(truth[:, 0]) < 3.6) and np.all(np.abs(truth[:, 1]) < 3.05), rid
        assert math.dist(tr.start[:2], truth[0, :2]) < 0.05  # measured from the start pose on
        (fx, fy, _), (tx, ty, _) = tr.kidnap_from, tr.kidnap_to
        assert 4.8 <= tr.kidnap_t <= 0.8 * 12.0 and bench.kidnap_spot_ok((fx, fy), (tx, ty)), rid
        k = int(np.searchsorted(tr.t, tr.kidnap_t + 0.05))
        assert math.dist(truth[k, :2], (tx, ty)) < 0.1, rid  # the truth jumped with it


def test_a_robot_whose_software_crashed_counts_as_the_maximal_error(monkeypatch):
    monkeypatch.setenv(harness().FAULT_ENV, "1.0")
    tracks = bench.run_mode("oracle", 3.0, 1, 1, False)
    (tr,) = tracks.values()
    f = bench.figures(tr, 3.0)
    t = np.array(tr.t)
    late = t >= 1.0 + bench.STALE_S + 0.01  # the last estimate counts for STALE_S after the fault
    assert f.missing >= np.sum(late) > 0
    assert np.all(f.pos[late] == bench.MAX_POS_ERR_M)
    harness().LOG.clear()  # the injected fault is this test's, not a benchmark's


@pytest.mark.parametrize("options, hint", [({"modes": "oracle,sonar"}, "--modes"), ({"modes": ""}, "--modes"),
                                           ({"robots": 5}, "--robots"), ({"seconds": 0.0}, "--seconds")])
def test_bad_options_are_one_message_naming_the_option(options, hint):
    import typer

    with pytest.raises(typer.BadParameter) as err:
        bench.run(**options)
    assert err.value.param_hint == hint


class _StandIn:
    """A world model that knows the truth: writes wcm.robot.pose = f(true pose) each frame."""

    def __init__(self, world, rid, board, f):
        self.world, self.rid, self.board, self.f = world, rid, board, f
        if "wcm.robot" not in board:
            board.create("wcm.robot")

    def update(self):
        self.board["wcm.robot"].write(pose=self.f(self.world.torso_pose(self.rid)))


def _stand_in_world_models(monkeypatch, f):
    """Every robot's cognition.world becomes a _StandIn (called by Cognition.update where the
    real world model is; chained after it while there is none)."""
    from sim.software import InstalledSoftware

    build = InstalledSoftware._build

    def _build(self, rid, board, walk_params, perception):
        s = build(self, rid, board, walk_params, perception)
        cognition = s.cognition
        had_world_model = getattr(cognition, "world", None) is not None
        cognition.world = _StandIn(self.world, rid, s.blackboard, f)
        if not had_world_model:
            update = cognition.update

            def chained():
                update()
                cognition.world.update()

            cognition.update = chained
        return s

    monkeypatch.setattr(InstalledSoftware, "_build", _build)


def test_the_bench_measures_the_estimates_error_every_frame(monkeypatch):
    _stand_in_world_models(monkeypatch, lambda p: p + np.array([0.1, 0.0, 0.05]))
    tracks = bench.run_mode("oracle", 6.0, 1, 1, True)
    (tr,) = tracks.values()
    f = bench.figures(tr, 6.0)
    assert f.missing == 0 and tr.updates == f.frames == 200
    assert np.allclose(f.pos, 0.1) and np.allclose(f.head, 0.05)  # the truth of the frame cognition saw
    assert f.kidnap_ok == [True] and 0.0 <= f.kidnap_s[0] < 0.031  # the first frame after the kidnap
    assert len(f.update_s) == 200 and np.all(np.array(f.update_s) > 0)


def test_an_estimate_in_the_mirrored_half_is_flipped_and_never_recovers(monkeypatch):
    _stand_in_world_models(monkeypatch, lambda p: np.array([-p[0], -p[1], p[2] + math.pi]))
    summary = bench.run(seconds=5.0, modes="oracle", robots=1)
    keys = dict(kv.split("=") for kv in summary.split()[1:])
    assert float(keys["flipped_pct"]) == 100.0 and float(keys["oracle_pos_cm"]) > 300
    assert keys["kidnap_lost"] == "1" and keys["vision_pos_cm"] == "nan"
