"""The simulator publishes its DCM tables to shared memory for other processes to watch."""
import os
import subprocess
import sys
import uuid

import numpy as np
import pytest

from runtime.shm import attach, list_segments
from sim.publish import ShmPublisher
from sim.world import World


@pytest.fixture
def namespace():
    return f"t{uuid.uuid4().hex[:10]}"


def test_world_publishes_sensor_actuator_and_ground_truth(namespace):
    with World("single") as w, ShmPublisher(w, namespace):
        w.step(50)
        sensor = attach("blue1", "dcm.sensor", namespace).read()
        assert sensor["time"] == pytest.approx(0.5)
        assert sensor["count"] == 50
        assert np.allclose(sensor["position"], w.robots["blue1"].joint_positions_rad())
        assert sensor["fsrLeft"].sum() + sensor["fsrRight"].sum() == pytest.approx(5.305, rel=0.05)
        assert sensor["imuAcc"][2] == pytest.approx(9.81, abs=0.3)
        actuator = attach("blue1", "dcm.actuator", namespace).read()
        assert np.all(actuator["hardness"] == 1.0)
        truth = attach("blue1", "dcm.gps", namespace).read()
        assert truth["pose"] == pytest.approx([0.0, 0.0, 0.0], abs=0.02)
        assert truth["ballRel"][0] == pytest.approx(0.5, abs=0.02)  # the ball 0.5 m ahead
        assert truth["ball"][:2] == pytest.approx([0.5, 0.0], abs=0.02)
        w.robots["blue1"].press_chest_button()
        w.step(1)
        assert attach("blue1", "dcm.sensor", namespace).read_field("button") == 1.0
    assert list_segments(namespace) == []


def test_another_process_reads_while_the_world_runs(namespace):
    reader = (
        "import sys, time\n"
        "from runtime.shm import attach\n"
        "r = attach('blue1', 'dcm.sensor', sys.argv[1])\n"
        "times = []\n"
        "for _ in range(30):\n"
        "    times.append(r.read()['time']); time.sleep(0.01)\n"
        "print(times[0], times[-1])\n"
    )
    env = dict(os.environ, PYTHONPATH=os.getcwd())
    with World("single") as w, ShmPublisher(w, namespace):
        w.step(1)
        proc = subprocess.Popen([sys.executable, "-c", reader, namespace], stdout=subprocess.PIPE, text=True, env=env)
        while proc.poll() is None:
            w.step(5)
        first, last = map(float, proc.stdout.read().split())
        assert proc.returncode == 0
        assert last > first  # it saw the simulation advance
        assert len(list_segments(namespace)) == 3  # the reader left everything in place


def test_a_killed_simulation_leaves_nothing_stale_after_the_next_start(namespace):
    import signal
    import time

    runner = ("import sys\nfrom sim.world import World\nfrom sim.publish import ShmPublisher\n"
              "w = World('single')\np = ShmPublisher(w, sys.argv[1])\nprint('up', flush=True)\n"
              "while True:\n    w.step(10)\n")
    env = dict(os.environ, PYTHONPATH=os.getcwd())
    proc = subprocess.Popen([sys.executable, "-c", runner, namespace], stdout=subprocess.PIPE, text=True, env=env)
    try:
        assert proc.stdout.readline().strip() == "up"
        before = list_segments(namespace)
        assert len(before) == 3 and all(s.alive for s in before)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    time.sleep(0.1)
    assert all(not s.alive for s in list_segments(namespace))  # a SIGKILL cannot clean up ...
    with World("single") as w, ShmPublisher(w, namespace):  # ... but the next start reclaims them
        w.step(1)
        after = list_segments(namespace)
        assert len(after) == 3 and all(s.alive and s.owner_pid == os.getpid() for s in after)
    assert list_segments(namespace) == []
