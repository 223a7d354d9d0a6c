"""The cognition loop on simulated robots: its rate on the tick grid, camera alternation, what is
stored with each image, images in shm for other processes, bad input, determinism, and that it
shares nothing with the main loop but the blackboard."""
from __future__ import annotations

import hashlib
import json
import logging
import os
import subprocess
import sys
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from runtime.cognition import CAMERAS, Cognition
from runtime.config import ConfigError
from runtime.motion.motion import Motion
from runtime.motion.walk import Walk
from runtime.robot import RobotRuntime
from runtime.shm import SHM_DIR, Blackboard, attach
from runtime.vision.colortable import LUT_SIZE
from runtime.vision.head_transform import HEAD_PITCH, HEAD_YAW
from runtime.vision.label import label_a, label_b
from runtime.vision.vision import PERCEPT_TABLES, Vision, VisionParams
from sim.scene import load_scene
from sim.software import Loops, install_software
from sim.world import World

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def ns():
    name = f"cog{os.getpid()}-{uuid.uuid4().hex[:8]}"
    yield name
    for f in os.listdir(SHM_DIR):
        if f.startswith(f"tl.{name}."):
            os.unlink(os.path.join(SHM_DIR, f))


@pytest.fixture(scope="module")
def vision_world():
    with World("vision") as w:
        yield w


def random_lut(seed: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 128, LUT_SIZE, dtype=np.uint8)


def sha(a) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


# ---------------------------------------------------------------- scheduling and cameras

def test_cognition_runs_every_third_tick_and_alternates_cameras_in_pairs(ns):
    with World("vision") as world, install_software(world, ns) as software:
        cog = software["blue1"].cognition
        assert cog is not None and cog.period_ticks == 3 and cog.params.switchFreq == 2
        image = attach("blue1", "vcm.image", ns)
        seen = []  # (tick the loop ran at, select, time)
        for _ in range(25):
            before = int(image.read_field("count"))
            tick = world.tick
            world.step(1)
            r = image.read()
            if int(r["count"]) != before:
                assert int(r["count"]) == before + 1
                seen.append((tick, int(r["select"]), float(r["time"])))
        assert [t for t, _, _ in seen] == list(range(0, 25, 3))
        assert [CAMERAS[s] for _, s, _ in seen] == ["top", "top", "bottom", "bottom", "top", "top",
                                                      "bottom", "bottom", "top"]
        assert [t for _, _, t in seen] == pytest.approx([0.01 * k for k, _, _ in seen], abs=1e-9)
        # the shape of each image follows its camera (top 640x480, bottom 320x240)
        assert int(image.read_field("width")) == 640  # the last one was top
        assert attach("blue1", "vcm.camera", ns).read_field("select") == 0
        assert attach("red2", "vcm.image", ns).read_field("count") == 9  # every robot of the scene


@pytest.mark.parametrize("command, camera", [(0, "top"), (1, "bottom")])
def test_a_forced_camera_is_the_only_one_used(ns, command, camera):
    with World("vision") as world, install_software(world, ns) as software:
        board = software["blue1"].blackboard
        board["vcm.camera"].write(command=command)  # as behaviour or the dashboard would
        image = attach("blue1", "vcm.image", ns)
        selects, widths = [], []
        for _ in range(6):
            world.step(3)
            selects.append(int(image.read_field("select")))
            widths.append(int(image.read_field("width")))
        assert {CAMERAS[s] for s in selects} == {camera}
        assert set(widths) == {640 if camera == "top" else 320}
        assert int(image.read_field("count")) == 6
        # back to automatic: it switches after switchFreq frames on the current camera
        board["vcm.camera"].write(command=-1)
        more = []
        for _ in range(4):
            world.step(3)
            more.append(CAMERAS[int(image.read_field("select"))])
        other = CAMERAS[1 - command]
        assert more == [other, other, camera, camera]


def test_the_image_carries_the_head_angles_and_time_at_capture(vision_world, ns):
    world = vision_world
    world.reset()
    robot = world.robots["blue1"]
    with Blackboard("blue1", ns) as board:
        cog = Cognition("blue1", robot, robot, board, vision=Vision(colortable=random_lut()))

        def sweep():  # the main loop of this test: the head nods and turns
            q = robot.joint_commands_rad()
            t = robot.time_s()
            q[HEAD_YAW], q[HEAD_PITCH] = 0.6 * np.sin(4 * t), 0.3 * np.sin(3 * t)
            robot.set_stiffness(1.0)
            robot.set_joint_commands_rad(q)

        world.controllers["blue1"] = Loops(world, sweep, cog)
        try:
            checked = 0
            for _ in range(40):
                capture = world.tick % 3 == 0
                head = robot.joint_positions_rad()[[HEAD_YAW, HEAD_PITCH]]
                t = robot.time_s()
                world.step(1)
                if capture:
                    r = board["vcm.image"].read()
                    np.testing.assert_array_equal(r["headAngles"], head)
                    assert r["time"] == t
                    checked += 1
            assert checked == 14
            assert np.ptp(board["vcm.image"].read()["headAngles"]) > 0  # the head really moved
            assert np.abs(r["headAngles"]).max() > 0.05
        finally:
            world.controllers.pop("blue1", None)


def test_images_and_labels_in_shm_are_what_vision_computed_and_another_process_reads_them(vision_world, ns):
    world = vision_world
    world.reset()
    robot = world.robots["blue1"]
    lut = random_lut()
    reader = ("import hashlib, json, sys\nfrom runtime.shm import attach\n"
              "from runtime.vision.shm_image import image_from_values\n"
              "r = attach('blue1', 'vcm.image', sys.argv[1]).read()\nimg = image_from_values(r)\n"
              "print(json.dumps({'select': int(r['select']), 'w': img.width, 'h': img.height, "
              "'sha': [hashlib.sha256(a.tobytes()).hexdigest() for a in (img.yuyv, img.label_a, img.label_b)]}))")
    with Blackboard("blue1", ns) as board:
        cog = Cognition("blue1", robot, robot, board, vision=Vision(colortable=lut))
        board["vcm.camera"].write(command=-1)
        for expect in ("top", "top", "bottom"):
            cog.update()  # the world stands still: the camera delivers this tick's frame again
            yuyv = robot.image_yuyv(expect)
            a = label_a(yuyv, lut)
            b = label_b(a)
            assert a.any() and b.any()
            out = subprocess.run([sys.executable, "-c", reader, ns], capture_output=True, text=True,
                                 env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=60)
            assert out.returncode == 0, out.stderr
            got = json.loads(out.stdout)
            w, h = (640, 480) if expect == "top" else (320, 240)
            assert (CAMERAS[got["select"]], got["w"], got["h"]) == (expect, w, h)
            assert got["sha"] == [sha(yuyv), sha(a), sha(b)]


# ---------------------------------------------------------------- bad input

@dataclass
class _Percept:
    detect: int
    r: float

    def to_vcm(self):
        return {"detect": self.detect, "r": self.r, "centroid": (10.0, 20.0)}


def test_a_detector_that_raises_clears_its_table_for_that_frame_and_the_loop_goes_on(vision_world, ns, caplog):
    world = vision_world
    world.reset()
    robot = world.robots["blue1"]
    calls = []

    def flaky_ball(frame, params):
        calls.append(frame.camera)
        if len(calls) == 2:
            raise ZeroDivisionError("blob of area 0")
        return _Percept(1, 1.25)

    def goal(frame, params):
        return type("G", (), {"to_vcm": lambda self: {"detect": 1, "type": 3}})()

    vision = Vision(colortable=random_lut(), detectors={"ball": (flaky_ball, None), "goal": (goal, None)})
    with Blackboard("blue1", ns) as board:
        cog = Cognition("blue1", robot, robot, board, vision=vision)
        ball, status = board["vcm.ball"], board["vcm.status"]
        cog.update()
        assert ball.read()["detect"] == 1 and ball.read()["r"] == 1.25
        with caplog.at_level(logging.WARNING, logger="runtime.vision.vision"):
            cog.update()
        b = ball.read()
        assert b["detect"] == 0 and b["r"] == 0 and list(b["centroid"]) == [0, 0]
        assert board["vcm.goal"].read()["type"] == 3  # the other detector's result stands
        s = status.read()
        assert s["errors"] == 1 and "ball: ZeroDivisionError: blob of area 0" in s["lastError"]
        assert [r for r in caplog.records if "detector ball raised" in r.getMessage()]
        assert board["vcm.image"].read()["count"] == 2  # the frame itself was processed and published
        cog.update()
        assert ball.read()["detect"] == 1 and status.read()["errors"] == 1
        assert len(calls) == 3


def test_a_truncated_frame_is_skipped_with_a_message(vision_world, ns):
    world = vision_world
    world.reset()
    robot = world.robots["blue1"]

    class Truncating:  # the robot's Camera port, delivering a frame short of its last rows
        def info(self, name):
            return robot.info(name)

        def image_yuyv(self, name):
            return robot.image_yuyv(name)[:-7]

    with Blackboard("blue1", ns) as board:
        cog = Cognition("blue1", robot, Truncating(), board, vision=Vision(colortable=random_lut()))
        cog.update()
        s = board["vcm.status"].read()
        assert s["skipped"] == 1 and s["frames"] == 0
        assert "top frame at t=0.00 s skipped" in s["message"] and "(473, 1280)" in s["message"]
        assert board["vcm.image"].read()["count"] == 0  # nothing was published
        cog.update()  # and the loop goes on
        assert board["vcm.status"].read()["skipped"] == 2


def test_a_wrong_size_colortable_keeps_the_previous_one_with_one_message(tmp_path, caplog):
    lut = random_lut()
    vision = Vision(colortable=lut)
    bad = tmp_path / "short.raw"
    bad.write_bytes(bytes(1000))
    with caplog.at_level(logging.WARNING, logger="runtime.vision.vision"):
        msg = vision.load_colortable(bad)
    assert msg is not None and str(bad) in msg and "1000 bytes, expected 262144" in msg
    assert "keeps its previous colortable" in msg
    assert [r.getMessage() for r in caplog.records] == [msg]
    np.testing.assert_array_equal(vision.lut, lut)
    good = tmp_path / "good.raw"
    good.write_bytes(random_lut(9).tobytes())
    assert vision.load_colortable(good) is None
    np.testing.assert_array_equal(vision.lut, random_lut(9))
    assert vision.colortable_name == str(good)


def test_a_missing_default_colortable_is_an_all_zero_table_not_a_crash(tmp_path):
    vision = Vision(VisionParams(colortable=str(tmp_path / "none.raw")))
    assert not vision.lut.any() and "colortable file not found" in vision.message


# ---------------------------------------------------------------- oracle hook

def test_an_oracle_source_fills_the_same_tables_and_only_the_flag_tells(vision_world, ns):
    world = vision_world
    world.reset()
    robot = world.robots["blue1"]
    asked = []

    def oracle(camera):
        asked.append(camera)
        return {"vcm.ball": {"detect": 1, "v": (1.0, 0.2, 0.0, 1.0), "r": 1.02}}

    with Blackboard("blue1", ns) as board:
        cog = Cognition("blue1", robot, robot, board, percepts=oracle)
        assert cog.vision is None
        for _ in range(3):
            cog.update()
        assert asked == ["top", "top", "bottom"]
        ball = board["vcm.ball"].read()
        assert ball["detect"] == 1 and list(ball["v"]) == [1.0, 0.2, 0.0, 1.0] and ball["da"] == 0
        assert all(board[t].read()["detect"] == 0 for t in PERCEPT_TABLES if t != "vcm.ball")
        img, st = board["vcm.image"].read(), board["vcm.status"].read()
        assert (img["count"], img["select"], img["width"]) == (3, 1, 0)  # no image was rendered
        assert st["oracle"] == 1 and st["source"] == "oracle"


def test_perception_oracle_publishes_ground_truth_percepts_flagged_as_oracle(tmp_path, ns):
    scene = (ROOT / "configs/scenes/vision.toml").read_text().replace('perception = "vision"', 'perception = "oracle"')
    path = tmp_path / "oracle.toml"
    path.write_text(scene)
    with World(path) as world, install_software(world, ns):
        world.move_ball(1.0, 0.0)  # 1 m ahead of blue1
        world.step(60)
        assert world.faults == []
        ball = attach("blue1", "vcm.ball", ns).read()
        status = attach("blue1", "vcm.status", ns).read()
        assert status["oracle"] == 1 and status["frames"] >= 10
        assert ball["detect"] == 1 and ball["v"][0] == pytest.approx(1.0, abs=0.3) and abs(ball["v"][1]) < 0.3


# ---------------------------------------------------------------- scenes and wiring

def test_perception_is_per_scene_and_per_robot_and_off_by_default(tmp_path):
    assert load_scene("default").perception_of("blue2") == "off"
    vision = load_scene("vision")
    assert vision.perception_of("blue1") == vision.perception_of("red2") == "vision"
    text = (ROOT / "configs/scenes/vision.toml").read_text()
    mixed = text.replace('number = 2\n', 'number = 2\nperception = "off"\n')
    (tmp_path / "mixed.toml").write_text(mixed)
    scene = load_scene(tmp_path / "mixed.toml")
    assert (scene.perception_of("blue1"), scene.perception_of("red2")) == ("vision", "off")
    (tmp_path / "bad.toml").write_text(text.replace('perception = "vision"', 'perception = "camera"'))
    with pytest.raises(ConfigError, match="scene.perception"):
        load_scene(tmp_path / "bad.toml")


def test_without_perception_only_the_main_loop_and_the_gamecontroller_receiver_run(ns):
    with World("single") as world, install_software(world, ns) as software:
        s = software["blue1"]
        loops = world.controllers["blue1"]
        assert s.cognition is None and loops.cognition is None and loops.main == s.runtime.tick
        assert loops.gamecontrol is s.gamecontrol is not None and loops.period == 3
        assert "vcm.image" not in s.blackboard
    with World("single") as world, install_software(world) as software:  # no blackboard: no receiver
        assert software["blue1"].gamecontrol is None and world.controllers["blue1"] == software["blue1"].runtime.tick


def test_the_two_loops_share_no_python_objects_but_the_blackboard_and_ports(ns):
    with World("vision") as world, install_software(world, ns) as software:
        s = software["blue1"]
        forbidden = (Motion, Walk, RobotRuntime)
        main_loop_ids = {id(s.motion), id(s.walk), id(s.runtime), id(s.runtime.modules)}

        def values(obj):
            return list(vars(obj).values()) if hasattr(obj, "__dict__") else []

        for v in values(s.cognition):
            for x in [v] + values(v) + (list(v) if isinstance(v, (list, tuple, dict)) else []):
                assert not isinstance(x, forbidden), f"cognition holds a {type(x).__name__}"
                assert id(x) not in main_loop_ids
        # and the main loop holds no reference to cognition or vision
        for module in (s.motion, s.walk):
            for x in values(module):
                assert not isinstance(x, (Cognition, Vision))
        assert s.cognition.body is world.robots["blue1"] and s.cognition.blackboard is s.blackboard
        world.step(4)
        assert not world.faults


def _run(ns: str, ticks: int) -> list[dict[str, bytes]]:
    """Every cognition frame's vcm and mcm blocks of both robots."""
    out = []
    with World("vision") as world, install_software(world, ns) as software:
        software["blue1"].motion.request("walk")
        software["blue1"].motion.set_velocity(0.1, 0.0, 0.2)
        for _ in range(ticks):
            world.step(1)
            if (world.tick - 1) % 3 == 0:
                out.append({f"{rid}:{t}": software[rid].blackboard[t].read_raw() for rid in software
                            for t in software[rid].blackboard.tables if t.startswith(("vcm.", "mcm."))})
        assert not world.faults
    return out


def test_same_seed_same_vcm_bit_for_bit(ns):
    first = _run(ns + "a", 61)
    second = _run(ns + "b", 61)
    assert len(first) == 21
    assert first == second
    # and the frames really differ over time (the robot walks and turns, cameras alternate)
    assert len({f["blue1:vcm.image"] for f in first}) == len(first)
