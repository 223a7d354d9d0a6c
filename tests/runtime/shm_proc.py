"""Helper processes for the shm tests (a real writer or reader in another process).

    python shm_proc.py writer NS ROBOT [--tables a.b,c.d] [--seconds S] [--exit-without-close]
                                       [--fake-start] [--own-sigterm] [--sigterm-mid-write]
    python shm_proc.py reader NS ROBOT SECONDS HZ     -> prints a JSON result line
    python shm_proc.py attach NS ROBOT [--sleep S]    -> attaches every table of ROBOT and reads it

The writer prints "ready" once its segments exist. It writes dcm.sensor with every element of
every field equal to a counter, so any torn read is visible as unequal elements; on odd counts it
writes field by field through the hot-path views and dawdles 0.2 ms mid-section, to widen the window a
broken seqlock would expose. The test side imports `spawn`/`wait_ready` from this file.
"""
from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def spawn(*args: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen([sys.executable, __file__, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def wait_ready(proc: subprocess.Popen, timeout_s: float = 15.0) -> None:
    ready, _, _ = select.select([proc.stdout], [], [], timeout_s)
    line = proc.stdout.readline() if ready else ""
    if line.strip() != "ready":
        proc.kill()
        out, err = proc.communicate()
        raise RuntimeError(f"helper did not get ready: {line!r} {out!r} {err!r}")


def consistent(values: dict) -> bool:
    import numpy as np
    flat = np.concatenate([np.ravel(v) for v in values.values()])
    return bool((flat == flat[0]).all())


def _writer(argv: list[str]) -> int:
    import numpy as np

    from runtime.shm import Blackboard
    from runtime.shm.segment import _START

    ns, robot = argv[0], argv[1]
    tables = ["dcm.sensor", "wcm.robot", "gcm.fsm"]
    seconds = None
    if "--tables" in argv:
        tables = argv[argv.index("--tables") + 1].split(",")
    if "--seconds" in argv:
        seconds = float(argv[argv.index("--seconds") + 1])
    if "--own-sigterm" in argv:
        def handler(signum, frame):
            print("own handler ran", flush=True)
            sys.exit(7)
        signal.signal(signal.SIGTERM, handler)

    bb = Blackboard(robot, ns, tables)
    if "--fake-start" in argv:
        # Pretend our pid was reused: the start time in the headers no longer matches this process.
        for key in bb.tables:
            bb[key]._hdr[_START] = 12345
    if "gcm.fsm" in bb:
        bb["gcm.fsm"].write(body_state="bodySearch", game_state="gamePlaying")
    if "wcm.robot" in bb:
        bb["wcm.robot"].write(pose=[1.0, -0.5, 0.25], poseStd=[1.0, -0.5, 0.25], time=0.0)
    if "dcm.sensor" in bb and "--sigterm-mid-write" not in argv:
        bb["dcm.sensor"].write(time=0.0)  # written at least once when "ready" is read (a busy machine)
    print("ready", flush=True)
    if "--exit-without-close" in argv:
        return 0  # atexit must clean up
    if "--sigterm-mid-write" in argv:
        with bb["dcm.sensor"].section():  # the handler closes the table while we are inside
            os.kill(os.getpid(), signal.SIGTERM)
            bb["dcm.sensor"].view("time")[...] = 1.0
        return 1  # not reached

    sensor = bb["dcm.sensor"] if "dcm.sensor" in bb else None
    views = [sensor.view(n) for n in sensor.schema.field_names] if sensor else []
    half = len(views) // 2
    t_end = time.monotonic() + seconds if seconds else float("inf")
    i = 0
    while time.monotonic() < t_end:
        i += 1
        if sensor is None:
            time.sleep(0.01)
            continue
        if i % 2 == 0:
            sensor.write_many({n: float(i) for n in sensor.schema.field_names})
        else:
            with sensor.section():
                for v in views[:half]:
                    v[...] = i
                spin_until = time.perf_counter() + 200e-6
                while time.perf_counter() < spin_until:
                    pass
                for v in views[half:]:
                    v[...] = i
        time.sleep(0.0005)
    bb.close()
    return 0


def _reader(argv: list[str]) -> int:
    from runtime.shm import attach

    import random

    ns, robot, seconds, hz = argv[0], argv[1], float(argv[2]), float(argv[3])
    rng = random.Random(0)
    r = attach(robot, "dcm.sensor", ns)
    reads = bad = 0
    seen: set[float] = set()
    last = -1.0
    backwards = 0
    t_next = time.monotonic()
    t_end = t_next + seconds
    while time.monotonic() < t_end:
        d = r.read()
        reads += 1
        if not consistent(d):
            bad += 1
        c = float(d["count"])
        backwards += c < last
        last = c
        seen.add(c)
        t_next += 1.0 / hz
        # Random phase: a reader waking in step with the writer's sleeps would miss its sections.
        time.sleep(max(0.0, t_next + rng.uniform(0, 0.3 / hz) - time.monotonic()))
    print(json.dumps({"reads": reads, "inconsistent": bad, "distinct": len(seen), "backwards": backwards}))
    return 0


def _attach(argv: list[str]) -> int:
    from runtime.shm import TableReader, list_segments

    ns, robot = argv[0], argv[1]
    readers = [TableReader(s.name) for s in list_segments(ns) if s.robot == robot]
    for r in readers:
        r.read()
    print("ready", flush=True)
    if "--sleep" in argv:
        time.sleep(float(argv[argv.index("--sleep") + 1]))
    print(json.dumps({"attached": len(readers)}))
    return 0  # no close(): exiting must not remove anything either way


if __name__ == "__main__":
    mode, rest = sys.argv[1], sys.argv[2:]
    sys.exit({"writer": _writer, "reader": _reader, "attach": _attach}[mode](rest))
