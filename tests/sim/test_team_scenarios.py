"""The team-play scenarios of issue #16 as plain tests, until the scenario framework (sim/scenarios,
helper B) is on main; then they move to sim/scenarios/team.py with the same bodies.

- attacker falls -> the supporter takes over (and the fallen one does not get it back at once)
- a kidnapped striker (its pose filter mirrored) is flipped back by the goalie's ball
"""
import math

from runtime.team.roles import ATTACKER, DEFENDER, SUPPORTER

from tests.sim.team_helpers import _place, _play, _role, _scene, _table


def attacker_falls_supporter_takes_over(seed: int = 2013):
    """(passed, message, figures)."""
    from sim.game import Game

    # blue2 next to the ball, blue4 (supporter) a metre behind it, blue3 back as defender
    robots = [("blue", 1, (-4.2, 0.0, 0.0)), ("blue", 2, (-0.5, 0.0, 0.0)), ("blue", 3, (-3.0, -0.8, 0.0)),
              ("blue", 4, (-1.3, 0.6, 0.0))]
    with Game(_scene(robots, ball=(0.0, 0.0), seed=seed)) as g:
        _play(g)
        for _, n, (x, y, yaw) in robots:
            _place(g, f"blue{n}", x, y, yaw)
        g.run_for(1.5)
        before = {n: _role(g, f"blue{n}") for n in (2, 3, 4)}
        if before != {2: ATTACKER, 3: DEFENDER, 4: SUPPORTER}:
            return False, f"roles before the fall: {before}", {}
        bx, by, _ = g.world.ball_position()
        _place(g, "blue2", bx - 0.3, by, 0.0, posture="front")
        t0 = g.time_s
        took = None
        for _ in range(30):
            g.run_for(0.1)
            if _role(g, "blue4") == ATTACKER and _role(g, "blue2") != ATTACKER:
                took = g.time_s - t0
                break
        figures = {"takeover_s": took, "role_changes_blue4": float(_table(g, "blue4")["role_changes"])}
        if took is None:
            return False, f"blue4 did not take over within 3 s: roles {[_role(g, f'blue{n}') for n in (2, 3, 4)]}", figures
        return True, f"the supporter took over {took:.2f} s after the attacker fell", figures


def kidnapped_striker_flipped_back(seed: int = 2013):
    from sim.game import Game

    robots = [("blue", 1, (-4.2, 0.0, 0.0)), ("blue", 2, (-2.0, 0.3, 180.0))]
    with Game(_scene(robots, ball=(-3.0, 0.2), seed=seed)) as g:
        _play(g)
        _place(g, "blue1", -4.2, 0.0, 0.0)
        _place(g, "blue2", -2.0, 0.3, 180.0, mirrored=True)
        t0 = g.time_s
        flipped = None
        for _ in range(40):
            g.run_for(0.1)
            if _table(g, "blue2")["flips"] >= 1:
                flipped = g.time_s - t0
                break
        g.run_for(0.5)
        x, y, _ = g.world.torso_pose("blue2")
        est = _table(g, "blue2", "wcm.robot")["pose"]
        err = math.hypot(est[0] - x, est[1] - y)
        figures = {"flip_after_s": flipped, "error_m": err}
        if flipped is None:
            return False, "no flip within 4 s", figures
        if err > 0.6:
            return False, f"flipped, but the estimate is {err:.2f} m off", figures
        return True, f"flipped back {flipped:.2f} s after the kidnap, {err:.2f} m off", figures


def test_attacker_falls_supporter_takes_over():
    passed, message, figures = attacker_falls_supporter_takes_over()
    assert passed, (message, figures)


def test_kidnapped_striker_flipped_back_by_the_goalie():
    passed, message, figures = kidnapped_striker_flipped_back()
    assert passed, (message, figures)
