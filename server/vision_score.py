"""Quick score of a colortable: the vision benchmark's ball and post precision and recall on a small
seeded set of scenes, so a user of the colortable tool sees whether their clicks helped.

    score = QuickScore(scenes=20)          # the frames are rendered once, on first use (~10-20 s)
    score.score(lut)                       # {"ball_recall": 0.9, "ball_precision": 1.0, "post_recall": ...}

The scenes, their ground truth and the matching are tests/bench/bench_vision.py's own (loaded through
server.cli_bench.load, as `touchline bench vision` does): scene k has seed `seed + k` (< 10_000, never a
colortable training scene), its lighting, placement of the observer, ball and occluders, and the truth
from segmentation rendering. What is kept per frame: the YUYV image, the camera's HeadTransform and the
truth, so scoring a table is only labelling and the ball and goal detectors (~5 ms a frame).

Definitions (as the bench's report): ball recall = visible balls (half shown, within 4 m) detected at the
right place / visible balls; ball precision = right detections / detections; posts likewise against the
nearest real post.

Rendering happens on this object's own thread (an EGL renderer belongs to the thread that made it), so
build and score from one thread: the router runs everything here through a single-worker executor.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

DEFAULT_SCENES = 20
DEFAULT_SEED = 0


@dataclass
class ScoredFrame:
    scene: int
    camera: str
    yuyv: np.ndarray
    transform: Any   # runtime.vision.head_transform.HeadTransform at capture
    truth: Any       # bench_vision.Truth


class QuickScore:
    def __init__(self, scenes: int = DEFAULT_SCENES, seed: int = DEFAULT_SEED):
        self.scenes, self.seed = scenes, seed
        self.frames: list[ScoredFrame] | None = None
        self.build_s = 0.0
        self._bench = None
        self._lock = threading.Lock()

    @property
    def bench(self):
        if self._bench is None:
            from server.cli_bench import load

            self._bench = load("vision")
        return self._bench

    def build(self) -> list[ScoredFrame]:
        """Render the scenes' frames with their truth (once)."""
        with self._lock:
            if self.frames is not None:
                return self.frames
            b = self.bench
            from harness import bench_world  # on sys.path once the bench module is loaded

            from runtime.vision.head_transform import HeadTransform
            from sim.field import post_centre_x
            from sim.scene import load_scene
            from sim.software import install_software

            t0 = time.perf_counter()
            frames: list[ScoredFrame] = []
            base = load_scene("default")
            end = self.seed + self.scenes
            for g0 in range(self.seed, end, b.SCENES_PER_WORLD):
                scene = base.model_copy(deep=True)
                scene.lighting = b.scene_lighting(g0)
                scene.scene.seed = g0
                with bench_world(scene) as world, install_software(world, robots=[b.OBSERVER]) as software:
                    b._wait_for_stance(world, software)
                    truth_maker = b.TruthMaker(world)
                    cfg = world.field
                    robot = world.robots[b.OBSERVER]
                    in_play = set(world.robot_ids) - {b.OBSERVER}
                    for s in range(g0, min(g0 + b.SCENES_PER_WORLD, end)):
                        pl = b.scene_placement(s, world.robot_ids, cfg.field.length_m / 2, cfg.field.width_m / 2,
                                               post_centre_x(cfg))
                        in_play = b._place(world, pl, in_play)
                        for cam in b.CAMERAS:
                            yuyv = robot.image_yuyv(cam)
                            ht = HeadTransform.measure(robot, robot, cam)
                            truth = truth_maker.truth(cam, truth_maker.geoms(cam))
                            frames.append(ScoredFrame(s, cam, yuyv.copy(), ht, truth))
            self.build_s = time.perf_counter() - t0
            self.frames = frames
            return frames

    def score(self, lut: np.ndarray) -> dict[str, Any]:
        """Ball and post precision/recall of the colortable `lut` on the set (module doc)."""
        from runtime.vision.detect_ball import detect_ball, load_ball_params
        from runtime.vision.detect_goal import detect_goal, load_goal_params
        from runtime.vision.frame import VisionFrame

        frames = self.build()
        b = self.bench
        t0 = time.perf_counter()
        ball_p, goal_p = load_ball_params(), load_goal_params()
        vis = hit = dets = right = 0
        pvis = phit = pdets = pright = 0
        for fr in frames:
            vf = VisionFrame.make(fr.camera, 0.0, fr.yuyv, lut, fr.transform)
            d = SimpleNamespace(ball=detect_ball(vf, ball_p), goal=detect_goal(vf, goal_p))
            t = fr.truth
            det = b._ball_detected(d)
            ok = det is not None and b.matches(det, t.ball_xy)
            if det is not None:
                dets += 1
                right += ok
            if t.ball_visible:
                vis += 1
                hit += ok
            matched = set()
            for _kind, _k, xy in b._posts_detected(d):
                pdets += 1
                p = b._nearest_post(t, xy)
                if b.matches(xy, p[2]):
                    pright += 1
                    matched.add((p[0], p[1]))
            for nx, ny, _xy, _r, _frac, is_vis, _px in t.posts:
                if is_vis:
                    pvis += 1
                    phit += (nx, ny) in matched

        def r(n: int, m: int) -> float | None:
            return round(n / m, 4) if m else None

        return {"scenes": self.scenes, "frames": len(frames), "seed": self.seed,
                "ball_recall": r(hit, vis), "ball_precision": r(right, dets),
                "post_recall": r(phit, pvis), "post_precision": r(pright, pdets),
                "counts": {"balls_visible": vis, "balls_found": hit, "ball_detections": dets, "ball_right": right,
                           "posts_visible": pvis, "posts_found": phit, "post_detections": pdets, "post_right": pright},
                "score_s": round(time.perf_counter() - t0, 3), "build_s": round(self.build_s, 2)}
