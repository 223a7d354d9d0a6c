"""Get-up reliability and speed: the robot's own software (the motion state machine, installed by
`sim.software.install_software`) picks and plays the get-up, with its retries, for a robot
dropped limp in a randomised lying pose, alternately on its front and back.

A trial succeeds when the state machine has judged its get-up upright (|roll|, |pitch| < 40 deg
after the settle time), the torso really is within 20 deg of vertical and 0.25 m high, and it
stays so (no new fall either) until `hold_s` (3 s) after it first came up. Times are from the
drop (limp, at rest), so they include fall detection, the limp wait and any retries: "time to
upright" until the torso came up (for good), "confirmed" until the state machine said so.
Tries: the get-ups the state machine started until it confirmed one (or gave up / timed out).

The motions' own durations (the sum of their keyframe durations) are printed beside UPenn 2013's
(front 8.25 s with the slow get-up, 5.2 s fast; back 7.0 s), which are durations of that kind.

Summary: `getup front=<% ok> back=<% ok> mean_s=<mean time to upright, both> getup_motion_front_s=
getup_motion_back_s=<mean time from the start of the first get-up until upright> tries_mean=<get-ups
per trial> first_try=<% of trials that succeeded on the first get-up> getup_front_keyframes_s=
getup_back_keyframes_s=<sum of the keyframe durations>`.
"""
import math
from dataclasses import dataclass

import numpy as np

from harness import bench_world
from runtime.motion.keyframes import load_motion
from runtime.motion.motion import load_motion_params
from runtime.nao import JOINTS
from sim.motion_trial import UPRIGHT_HEIGHT_M, UPRIGHT_TILT_DEG
from sim.software import InstalledSoftware, install_software
from sim.world import World

UPENN_S = {"front": 8.25, "back": 7.0}
QUICK = {"trials": 2}  # options of a quick run (tests/server/test_bench_faults.py)


@dataclass
class Trial:
    ok: bool  # confirmed by the state machine and still upright hold_s after it came up
    tries: int  # get-ups started until the first confirmed one (or until the trial ended)
    up_s: float | None = None  # from the drop until the torso came up for good
    confirmed_s: float | None = None  # from the drop until the state machine confirmed it
    motion_s: float | None = None  # from the start of the first get-up until the torso came up
    fault: str = ""  # the robot's software raised


def random_lying_joints(rng: np.random.Generator, stand: dict[str, float]) -> dict[str, float]:
    """The stand pose with every joint moved up to ±25 deg (within its limits)."""
    out = {}
    for j in JOINTS:
        v = stand.get(j.name, 0.0) + rng.uniform(-25.0, 25.0)
        out[j.name] = float(np.clip(v, j.min_deg, j.max_deg))
    out["RHipYawPitch"] = out["LHipYawPitch"]
    return out


def one_trial(world: World, software: InstalledSoftware, posture: str, rng: np.random.Generator,
              timeout_s: float, hold_s: float, rid: str = "blue1") -> Trial:
    """Drop the robot, give it fresh software and watch: at most `timeout_s` until the state
    machine confirms a get-up, then `hold_s` from when the torso came up."""
    joints = random_lying_joints(rng, world.robot_config.stand_pose())
    world.place_robot(rid, 0.0, 0.0, float(rng.uniform(-180, 180)), posture=posture, joints_deg=joints)
    world.move_ball(4.0, 2.5)
    motion = software.restart(rid).motion  # a fresh state machine: no history, no counts
    faults_before = len(world.faults)
    t0 = world.time_s
    cos_limit = math.cos(math.radians(UPRIGHT_TILT_DEG))
    upright_since = None
    came_up = confirmed = motion_s = None
    tries, falls = 0, 0
    while True:
        elapsed = world.time_s - t0
        if (came_up is None and elapsed >= timeout_s) or (came_up is not None and elapsed >= came_up + hold_s):
            break
        world.step(1)
        elapsed = world.time_s - t0
        if len(world.faults) > faults_before:
            return Trial(False, _tries(motion), fault=world.faults[-1][2])
        up = world.torso_upright(rid) > cos_limit and world.torso_height(rid) > UPRIGHT_HEIGHT_M
        upright_since = (upright_since if upright_since is not None else elapsed) if up else None
        if came_up is None:
            # the state machine's own verdict (IMU upright after the get-up), true on the ground
            if motion.standup_count >= 1 and up:
                came_up, confirmed, tries, falls = upright_since, elapsed, _tries(motion), motion.fall_count
                first_getup = next(t for t, state in motion.history if state == "standup") - t0
                motion_s = came_up - first_getup
        elif not up or motion.fall_count != falls:
            return Trial(False, tries, came_up, confirmed, motion_s)  # fell again within hold_s
    if came_up is None:
        return Trial(False, _tries(motion))
    return Trial(True, tries, came_up, confirmed, motion_s)


def _tries(motion) -> int:
    return sum(state == "standup" for _, state in motion.history)


def _mean(values) -> float:
    return float(np.mean(values)) if len(values) else float("nan")


def run(trials: int = 20, seed: int = 1, timeout_s: float = 20.0, hold_s: float = 3.0) -> str:
    """Success rate (still upright `hold_s` after coming up), tries and time to upright from
    random front and back lying poses."""
    rng = np.random.default_rng(seed)
    results: dict[str, list[Trial]] = {"front": [], "back": []}
    with bench_world("single") as world, install_software(world) as software:
        for k in range(trials):
            posture = "front" if k % 2 == 0 else "back"
            results[posture].append(one_trial(world, software, posture, rng, timeout_s, hold_s))
    names = load_motion_params().motions
    keyframes_s = {"front": load_motion(names.getup_front).duration_s, "back": load_motion(names.getup_back).duration_s}
    summary = {}
    for posture, rs in results.items():
        ok = [r for r in rs if r.ok]
        rate = 100.0 * len(ok) / max(1, len(rs))
        up = [r.up_s for r in ok]
        print(f"getup {posture:5s}: {len(ok)}/{len(rs)} upright and still up {hold_s:g} s later ({rate:.0f}%); "
              f"tries per trial {[r.tries for r in rs]}; time to upright from the drop mean {_mean(up):.2f} s, "
              f"max {np.max(up) if up else float('nan'):.2f} s; from the start of the get-up (incl. retries) "
              f"mean {_mean([r.motion_s for r in ok]):.2f} s; confirmed by the state machine mean "
              f"{_mean([r.confirmed_s for r in ok]):.2f} s (timeout {timeout_s:g} s)")
        for k, r in enumerate(rs):
            if r.fault:
                print(f"getup {posture:5s} trial {k + 1}: the robot's software stopped: {r.fault}")
        summary[posture] = (rate, up, [r.motion_s for r in ok])
    for posture in ("front", "back"):
        print(f"getup {posture:5s} motion: {keyframes_s[posture]:.2f} s of keyframes "
              f"(sum of frame durations; UPenn 2013: {UPENN_S[posture]:.2f} s)")
    every = results["front"] + results["back"]
    tries_mean = _mean([r.tries for r in every])
    first_try = 100.0 * sum(r.ok and r.tries == 1 for r in every) / max(1, len(every))
    print(f"getup tries: mean {tries_mean:.2f} get-ups per trial; {first_try:.0f}% of trials upright on the first try")
    mean_all = _mean(summary["front"][1] + summary["back"][1])
    mean_motion = {p: _mean(v[2]) for p, v in summary.items()}
    return (f"getup front={summary['front'][0]:.0f}% back={summary['back'][0]:.0f}% mean_s={mean_all:.2f} "
            f"getup_motion_front_s={mean_motion['front']:.2f} getup_motion_back_s={mean_motion['back']:.2f} "
            f"tries_mean={tries_mean:.2f} first_try={first_try:.0f}% "
            f"getup_front_keyframes_s={keyframes_s['front']:.2f} getup_back_keyframes_s={keyframes_s['back']:.2f}")


if __name__ == "__main__":
    print(run())
