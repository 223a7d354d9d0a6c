"""Standing keyframe kicks in physics: ball travel, direction error and whether the kicker stays up.

Each trial starts from a fresh stand with the ball placed at the kicking foot, jittered by up to
±1 cm, and the robot's heading random; the ball's travel is measured once it has stopped.
Target (issue 3): forward kick ≥ 3 m within ±15 deg, kicker upright in 95% of trials.
The direction error is measured against the kick's aim (0 deg forward, ±90 deg side kicks).

Summary: `kick <kick>=<mean travel>m/<mean direction error>deg/<% kicker upright>up ...` for
front_left, front_right, side_left, side_right.
"""
import numpy as np

from harness import bench_world
from sim.motion_trial import play_trial

QUICK = {"trials": 1, "kicks": "kick_front_left"}  # options of a quick run (tests/server/test_bench_faults.py)

# kick: (ball position in the robot frame at the foot, intended direction in deg)
KICKS = {
    "kick_front_left": ((0.17, 0.06), 0.0),
    "kick_front_right": ((0.17, -0.06), 0.0),
    "kick_side_left": ((0.03, 0.145), 90.0),  # outside the left foot, kicked to the left
    "kick_side_right": ((0.03, -0.145), -90.0),
}


def run(trials: int = 20, seed: int = 1, kicks: str = "all") -> str:
    """Mean ball travel, direction error and upright rate per kick."""
    rng = np.random.default_rng(seed)
    names = list(KICKS) if kicks == "all" else kicks.split(",")
    parts = []
    with bench_world("single") as world:
        for name in names:
            (bx, by), aim = KICKS[name]
            travel, err, upright = [], [], 0
            for _ in range(trials):
                ball = (bx + rng.uniform(-0.01, 0.01), by + rng.uniform(-0.01, 0.01))
                v = play_trial(name, "standing", world, yaw_deg=float(rng.uniform(-180, 180)),
                               ball_in_robot_m=ball)
                travel.append(v.ball_travel_m)
                err.append(abs((v.ball_direction_deg - aim + 180.0) % 360.0 - 180.0))
                # a kick whose robot software raised is no kick: the kicker "stood" only because it stopped
                upright += v.upright_end and not v.fell and not v.faults
            print(f"{name:17s}: travel mean {np.mean(travel):.2f} m (min {np.min(travel):.2f}, max "
                  f"{np.max(travel):.2f}), direction error mean {np.mean(err):.1f} deg, "
                  f"kicker upright {100.0 * upright / trials:.0f}% of {trials}")
            parts.append(f"{name.removeprefix('kick_')}={np.mean(travel):.2f}m/{np.mean(err):.0f}deg/"
                         f"{100.0 * upright / trials:.0f}%up")
    return "kick " + " ".join(parts)


if __name__ == "__main__":
    print(run())
