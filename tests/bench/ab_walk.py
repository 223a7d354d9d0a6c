"""A/B check of the walk: this tree's runtime/ (walk, leg kinematics) against a git revision's, on the
same inputs: a scripted 30 s of standing, walking, turning, four walk-kicks, stops and a restart on
a body whose IMU is a fixed function of time (no physics, so both runs see exactly the same inputs).

    PYTHONPATH=$PWD python tests/bench/ab_walk.py --against 76e5bdd

Every tick's joint commands, stiffness, the mcm.walk values and the odometry are compared. Exits 1
when anything differs by more than --tol (1e-12). Summary: `ab_walk ticks= max_diff= old_us= new_us=`
(Walk.update in CPU microseconds per tick).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]

# the trace, run in a fresh interpreter on either tree (the old tree has its own runtime package)
TRACE = r'''
import math, sys, time
import numpy as np
from runtime.motion.walk import Walk
from runtime.nao import NUM_JOINTS
from runtime.ports import Imu

class Body:
    def __init__(self):
        self.t, self.q, self.s = 0.0, np.zeros(NUM_JOINTS), np.zeros(NUM_JOINTS)
    def time_s(self): return self.t
    def joint_commands_rad(self): return self.q.copy()
    def set_joint_commands_rad(self, q, mask=None):
        self.q[mask if mask is not None else slice(None)] = np.asarray(q)[mask if mask is not None else slice(None)]
    def set_stiffness(self, s, mask=None):
        s = np.broadcast_to(s, self.s.shape)
        self.s[mask if mask is not None else slice(None)] = s[mask if mask is not None else slice(None)]
    def imu(self):
        t = self.t
        return Imu(np.array([0.3 * math.sin(7 * t), 0.2 * math.cos(5 * t), 0.05]), np.array([0.0, 0.0, 9.81]),
                   np.array([0.05 * math.sin(3 * t), 0.03 + 0.04 * math.cos(2 * t)]))

class Table:
    def write_many(self, d):
        self.row = np.concatenate([np.ravel(np.asarray(v, float)) for k, v in sorted(d.items()) if k != "paramsMessage"])

script = {10: lambda w: w.start(), 20: lambda w: w.set_velocity(0.1, 0.0, 0.0),
          400: lambda w: w.set_velocity(0.05, 0.03, 0.4), 700: lambda w: w.set_velocity(-0.04, -0.02, -0.3),
          900: lambda w: w.set_velocity(0.08, 0.0, 0.0), 1000: lambda w: w.request_kick("front_left"),
          1300: lambda w: w.request_kick("side_right"), 1600: lambda w: w.request_kick("front_right"),
          1900: lambda w: w.request_kick("side_left"), 2200: lambda w: w.stop(),
          2500: lambda w: (w.start(), w.set_velocity(0.0, 0.05, 0.0)), 2800: lambda w: w.stop()}
body = Body(); walk = Walk(body); walk.table = Table()
rows, cpu = [], 0.0
for k in range(3000):
    body.t = 0.01 * k
    if k in script:
        script[k](walk)
    c = time.process_time(); walk.update(); cpu += time.process_time() - c
    rows.append(np.concatenate([body.q, body.s, walk.table.row, walk.odometry, [walk.ph]]))
np.save(sys.argv[1], np.array(rows))
print(1e6 * cpu / 3000)
'''


def run_trace(tree: Path, out: Path, script: Path) -> float:
    done = subprocess.run([sys.executable, str(script), str(out)], cwd=tree, env={"PYTHONPATH": str(tree)},
                          check=True, capture_output=True, text=True)
    return float(done.stdout.split()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", required=True, help="git revision whose runtime/ is the old walk")
    ap.add_argument("--tol", type=float, default=1e-12)
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="ab_walk-"))
    old = tmp / "old"
    old.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.against, "runtime", "configs"],
                             check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(old)], input=archive, check=True)
    script = tmp / "trace.py"
    script.write_text(TRACE)
    old_us = run_trace(old, tmp / "old.npy", script)
    new_us = run_trace(ROOT, tmp / "new.npy", script)
    a, b = np.load(tmp / "old.npy"), np.load(tmp / "new.npy")
    if a.shape != b.shape:
        print(f"ab_walk: the traces differ in shape (old {a.shape}, new {b.shape}): the published fields changed")
        return 1
    diff = float(np.max(np.abs(a - b)))
    print(f"ab_walk ticks={len(a)} max_diff={diff:.3g} old_us={old_us:.1f} new_us={new_us:.1f}")
    return 0 if diff <= args.tol else 1


if __name__ == "__main__":
    sys.exit(main())
