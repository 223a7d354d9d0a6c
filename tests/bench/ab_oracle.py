"""A/B check of the oracle: this tree's sim/oracle.py against the one of a git revision, on the same
world states and the same generator states, during the 10-robot 5v5 game (configs/scenes/game.toml).

    PYTHONPATH=$PWD python tests/bench/ab_oracle.py --against 76e5bdd --ticks 150

Every cognition frame both sources compute the percepts of the same robot and camera (the old one
from a copy of the new one's generator, so both draw the same numbers); every field is compared
(differences above --tol are printed, at most 10) and both are timed in CPU seconds, the order
alternating frame by frame (the second call finds warm caches). Exits 1 when anything differs.
Summary: `ab_oracle frames= mismatches= max_diff= old_ms= new_ms=` (ms per frame).
"""
from __future__ import annotations

import argparse
import copy
import importlib.util
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def load_old(rev: str):
    """sim/oracle.py of `rev` as a module of its own (oracle_old)."""
    text = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:sim/oracle.py"], check=True,
                          capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp()) / "oracle_old.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("oracle_old", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["oracle_old"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", default="HEAD", help="git revision of the old sim/oracle.py")
    ap.add_argument("--ticks", type=int, default=150, help="ticks of ready, then as many of playing")
    ap.add_argument("--tol", type=float, default=0.0, help="largest difference that is not a mismatch")
    args = ap.parse_args(argv)
    old = load_old(args.against)
    import sim.oracle as new
    from sim.game import Game

    stats = {"n": 0, "old": 0.0, "new": 0.0, "max": 0.0, "bad": 0}
    olds: dict[int, object] = {}
    percepts = new.OracleSource.percepts

    def both(self, camera):
        o = olds.get(id(self))
        if o is None:
            o = olds[id(self)] = old.OracleSource(self.world, self.robot_id, self.params, None)
        o.rng = copy.deepcopy(self.rng)
        calls = [("old", lambda: o.percepts(camera)), ("new", lambda: percepts(self, camera))]
        out = {}
        for key, fn in (calls if stats["n"] % 2 else calls[::-1]):
            t = time.process_time()
            out[key] = fn()
            stats[key] += time.process_time() - t
        stats["n"] += 1
        if o.rng.bit_generator.state != self.rng.bit_generator.state:
            raise AssertionError(f"{self.robot_id}: the two sources drew different numbers of values")
        a, b = out["old"], out["new"]
        for table, fields in a.items():
            for k, va in fields.items():
                la, lb = (va, b[table][k]) if isinstance(va, list) else ([va], [b[table][k]])
                for x, y in zip(la, lb):
                    if x == y or (math.isnan(x) and math.isnan(y)):
                        continue
                    stats["max"] = max(stats["max"], abs(x - y))
                    if not abs(x - y) <= args.tol:
                        stats["bad"] += 1
                        if stats["bad"] <= 10:
                            print(f"mismatch {self.robot_id} {camera} {table}.{k}: old {va} new {b[table][k]}")
        return b

    new.OracleSource.percepts = both
    try:
        with Game("game") as g:
            g.step(10)
            g.gc.set_state("ready")
            g.step(args.ticks)
            g.gc.set_state("set")
            g.step(10)
            g.gc.set_state("playing")
            g.step(args.ticks)
    finally:
        new.OracleSource.percepts = percepts
    n = max(1, stats["n"])
    print(f"ab_oracle frames={stats['n']} mismatches={stats['bad']} max_diff={stats['max']:.3g} "
          f"old_ms={1e3 * stats['old'] / n:.3f} new_ms={1e3 * stats['new'] / n:.3f}")
    return 1 if stats["bad"] else 0


if __name__ == "__main__":
    sys.exit(main())
