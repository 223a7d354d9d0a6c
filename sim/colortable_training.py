"""The default colortable, trained from the simulator's own ground truth (issue 12 item 4).

    table = train_colortable(scenes=96, frames_per_scene=4, seed=10_000)   # a Colortable
    table.write("configs/vision/colortable.raw", source=table.meta.source)
    lut = default_colortable()          # the shipped configs/vision/colortable.raw (cached)

`touchline colortable train` (server/cli_colortable.py) runs this with a progress bar.

Training scenes (`random_scene(seed)`): the 2013 field with 2-6 robots of both teams at random
poses on the field and its border, the ball at a random spot (usually in front of the robot
that looks), and the hall's light at a random level and tint through the scene's `[lighting]`
(intensity `INTENSITY_RANGE`, tints `TINT_RANGE` per channel, which covers the warm dim hall of
configs/scenes/dim.toml). Each frame puts one robot (the observer) somewhere new with random head
yaw and pitch within the joint limits, some of the other robots close in front of it (occluders,
team markers in view) and the ball in front of it or anywhere, then takes both cameras: the
frame the camera model delivers (sim.camera_model: exposure, white balance, noise; frame number
= the frame's index, so each frame has its own noise) and the per-pixel classes from
segmentation rendering (sim.ground_truth.PixelClasses), pixel-aligned with it.

Seeds: **training scenes use seeds >= TRAIN_SEED_MIN (10_000); benchmarks and tests use seeds
< 10_000**, so the table is never judged on a scene it was trained on. `random_scene` refuses
nothing (tests call it with small seeds for fresh scenes); `train_colortable` refuses a seed
below TRAIN_SEED_MIN.

Classes to label bits (`CLASS_BITS`, the truth): field -> FIELD, line -> WHITE, ball -> ORANGE,
goal -> YELLOW (2013: both goals yellow), a blue robot's torso -> ROBOT_BLUE, a red robot's torso
-> PINK (sim.world.TEAM_RGBA: cyan-blue and magenta-pink), robot bodies, nets and the hall -> 0.

What trains the table (`TRAIN_BITS`): every class of CLASS_BITS except robot bodies and the hall
(the skybox walls: segmentation hits no geom, training-only id HALL). Both are greys, and a grey
in one light is a white line in another: the NAO's light grey plastic (0.85) under full light,
or the hall's walls under a bright warm light, have exactly the Y, U, V of a line under the dim
warm light of dim.toml. Trained as background they won those bins and the dim hall's lines lost
their white (measured on fresh scenes: 0-67 % of dim line pixels white, 85 % even in normal light
with robot bodies as background; 96 % and 99.9 % without them). So the table labels what only
robots and walls show by the nearest trained class, mostly white, as a real NAO's table does
(the robots *are* white); the detectors must not take a robot or the hall above the horizon for a
line (white next to green, below the horizon). The nets (white, translucent) stay background.

Edges (`training_mask`): a pixel next to another class (8-neighbourhood, `EDGE_PX` = 1 pixel) is
dropped, and so is a YUYV pair whose two pixels differ in class (they share U and V, so such a
pair's chroma is a mix). What is left are pure colours: the table is not polluted by the mixed
colours of class borders (anti-aliasing and the pair's shared chroma).

Sampling: per frame and class at most `MAX_PER_CLASS` pixels (random, seeded; `CLASS_CAPS`
lower for the background and the field), so the big classes do not swamp memory while rare ones
(ball, goal, markers) keep every pixel. train() uses the count prior, so these caps are the
classes' priors.
"""
from __future__ import annotations

import functools
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field as dc_field
from pathlib import Path

import numpy as np

from runtime.nao import JOINT_INDEX, JOINTS
from runtime.vision.colortable import Colortable
from runtime.vision.labels import FIELD, ORANGE, PINK, ROBOT_BLUE, WHITE, YELLOW
from runtime.vision.train import samples_from_yuyv, train
from sim.ground_truth import PixelClass, PixelClasses
from sim.scene import CONFIGS, Lighting, SceneConfig, load_scene

DEFAULT_PATH = CONFIGS / "vision" / "colortable.raw"
TRAIN_SEED_MIN = 10_000  # training scenes use seeds >= this; benchmarks and tests use seeds below it
DEFAULT_SCENES = 96  # the shipped table: ~55 s here
DEFAULT_FRAMES = 4
INTENSITY_RANGE = (0.35, 1.5)   # the hall's light; dim.toml is 0.4
TINT_RANGE = ((0.85, 1.1), (0.8, 1.05), (0.6, 1.1))  # R, G, B multipliers (dim.toml: 1.0, 0.85, 0.65)
EDGE_PX = 1
MAX_PER_CLASS = 6000
# per class a smaller cap: the samples' shares are the classes' priors in train() (prior="count")
CLASS_CAPS: dict[int, int] = {PixelClass.BACKGROUND: 1500, PixelClass.FIELD: 3000}
TRAIN_OPTIONS: dict = {"components": 5, "min_likelihood_ratio": 0.01, "grow_threshold": 12.0}  # runtime.vision.train.train keywords for the default table
HALL = 8  # training-only class id: pixels where segmentation hits no geom (the hall: skybox walls)
IGNORED = -1  # class id of dropped pixels (train() ignores ids not in CLASS_BITS)

CLASS_BITS: dict[int, int] = {
    PixelClass.BACKGROUND: 0,
    PixelClass.FIELD: int(FIELD),
    PixelClass.LINE: int(WHITE),
    PixelClass.BALL: int(ORANGE),
    PixelClass.GOAL: int(YELLOW),
    PixelClass.ROBOT: 0,
    PixelClass.TEAM_BLUE: int(ROBOT_BLUE),
    PixelClass.TEAM_RED: int(PINK),
    HALL: 0,
}

# The classes that train the table: CLASS_BITS without robot bodies and the hall (see the module
# doc: their greys are a white line's colour under other light).
TRAIN_BITS: dict[int, int] = {cid: bit for cid, bit in CLASS_BITS.items() if cid not in (PixelClass.ROBOT, HALL)}

_HEAD_YAW = JOINTS[JOINT_INDEX["HeadYaw"]]
_HEAD_PITCH = JOINTS[JOINT_INDEX["HeadPitch"]]


def _class_name(cid: int) -> str:
    return "hall" if cid == HALL else PixelClass(cid).name.lower()


def truth(classes: np.ndarray) -> np.ndarray:
    """A Frame's classes as sim.ground_truth.PixelClass (HALL -> BACKGROUND)."""
    c = np.asarray(classes)
    return np.where(c == HALL, np.uint8(PixelClass.BACKGROUND), c).astype(np.uint8)


def class_bits(classes: np.ndarray) -> np.ndarray:
    """(H, W) PixelClass ids (or HALL) -> (H, W) uint8 label bits (CLASS_BITS; background 0)."""
    lut = np.zeros(256, np.uint8)
    for cid, bit in CLASS_BITS.items():
        lut[cid] = bit
    return lut[np.asarray(classes, np.uint8)]


def training_mask(classes: np.ndarray, edge_px: int = EDGE_PX) -> np.ndarray:
    """(H, W) int16 class ids with the pixels unfit for training set to IGNORED: every pixel with
    another class within `edge_px` pixels (8-neighbourhood), and both pixels of a YUYV pair whose
    classes differ (they share U and V)."""
    c = np.asarray(classes)
    h, w = c.shape
    keep = np.ones((h, w), bool)
    if edge_px > 0:
        pad = np.pad(c, edge_px, mode="edge")
        for dy in range(-edge_px, edge_px + 1):
            for dx in range(-edge_px, edge_px + 1):
                if dy or dx:
                    keep &= pad[edge_px + dy:edge_px + dy + h, edge_px + dx:edge_px + dx + w] == c
    if w % 2 == 0:
        same = c[:, 0::2] == c[:, 1::2]
        keep &= np.repeat(same, 2, axis=1)
    out = c.astype(np.int16)
    out[~keep] = IGNORED
    return out


# ------------------------------------------------------------------------------------------ scenes

def random_lighting(rng: np.random.Generator) -> Lighting:
    tint = tuple(round(float(rng.uniform(lo, hi)), 3) for lo, hi in TINT_RANGE)
    if rng.random() < 0.3:
        tint = (1.0, 1.0, 1.0)  # plain white light, often
    lo, hi = np.log(INTENSITY_RANGE)  # log-uniform: as many scenes from 0.35 to 0.7 as from 0.7 to 1.4
    return Lighting(intensity=round(float(np.exp(rng.uniform(lo, hi))), 3), tint_rgb=tint)


def random_scene(seed: int, base: str = "default") -> SceneConfig:
    """A training (or, with a seed < TRAIN_SEED_MIN, a test) scene: the base scene's field and
    robot, 2-6 robots of both teams at random poses, the ball somewhere, random light."""
    rng = np.random.default_rng([seed, 0x5CE7E])
    cfg = load_scene(base)
    n_blue, n_red = int(rng.integers(1, 4)), int(rng.integers(1, 4))
    robots = []
    for team, n in (("blue", n_blue), ("red", n_red)):
        for number in range(1, n + 1):
            x, y = rng.uniform(-4.8, 4.8), rng.uniform(-3.3, 3.3)
            robots.append({"team": team, "number": number, "pose": (float(x), float(y), float(rng.uniform(-180, 180)))})
    data = cfg.model_dump()
    data["scene"].update(name=f"train-{seed}", description=f"colortable training scene {seed}", seed=int(seed))
    data["robots"] = robots
    data["ball"] = {"position_m": (float(rng.uniform(-4.5, 4.5)), float(rng.uniform(-3.0, 3.0)))}
    data["lighting"] = random_lighting(rng).model_dump()
    return SceneConfig.model_validate(data)


@dataclass
class Frame:
    """One camera frame with its ground truth."""

    scene_seed: int
    robot_id: str
    camera: str
    yuyv: np.ndarray     # (H, 2W) uint8: what the camera delivers
    classes: np.ndarray  # (H, W) uint8 PixelClass per pixel, aligned with yuyv's pixels; HALL (8) where
    #                      the render hits no geom (the hall; PixelClass.BACKGROUND in sim.ground_truth)
    lighting: Lighting = dc_field(default_factory=Lighting)


def _pose_frame(world, rng: np.random.Generator, observer: str) -> None:
    """Place the observer somewhere with a random head, others in front of it, the ball."""
    ox, oy = rng.uniform(-4.9, 4.9), rng.uniform(-3.4, 3.4)
    heading = rng.uniform(-np.pi, np.pi)
    yaw = rng.uniform(_HEAD_YAW.min_deg, _HEAD_YAW.max_deg) if rng.random() < 0.4 else rng.uniform(-60, 60)
    pitch = rng.uniform(_HEAD_PITCH.min_deg, _HEAD_PITCH.max_deg)
    world.place_robot(observer, float(ox), float(oy), float(np.rad2deg(heading)),
                      joints_deg={"HeadYaw": float(yaw), "HeadPitch": float(pitch)})
    look = heading + np.deg2rad(yaw)  # where the head points on the ground

    def ahead(r_lo: float, r_hi: float, spread_deg: float) -> tuple[float, float]:
        r = rng.uniform(r_lo, r_hi)
        a = look + np.deg2rad(rng.uniform(-spread_deg, spread_deg))
        return float(ox + r * np.cos(a)), float(oy + r * np.sin(a))

    for rid in world.robot_ids:
        if rid == observer:
            continue
        if rng.random() < 0.6:  # an occluder in view
            x, y = ahead(0.4, 3.0, 30)
        else:
            x, y = float(rng.uniform(-4.8, 4.8)), float(rng.uniform(-3.3, 3.3))
        world.place_robot(rid, x, y, float(rng.uniform(-180, 180)))
    if rng.random() < 0.75:
        bx, by = ahead(0.12, 4.0, 25)
    else:
        bx, by = float(rng.uniform(-4.5, 4.5)), float(rng.uniform(-3.0, 3.0))
    world.move_ball(bx, by)


def scene_frames(scene: SceneConfig, frames: int) -> Iterator[Frame]:
    """`frames` random views of a scene, each giving a top and a bottom Frame (2 × frames)."""
    from sim.world import World

    rng = np.random.default_rng([scene.scene.seed, 0xF4A3E])
    with World(scene) as world:
        classes = PixelClasses(world.model)
        classes.table = classes.table.copy()
        classes.table[0] = HALL  # no geom: the hall (the table is indexed by geom id + 1)
        for i in range(frames):
            observer = world.robot_ids[int(rng.integers(len(world.robot_ids)))]
            _pose_frame(world, rng, observer)
            for cam in ("top", "bottom"):
                rgb = world.render_camera(observer, cam)
                yuyv = world.camera_models[(observer, cam)].capture(rgb, frame=i)
                yield Frame(scene.scene.seed, observer, cam, yuyv, classes.render(world, observer, cam),
                            scene.lighting)


# ---------------------------------------------------------------------------------------- training

@dataclass
class Samples:
    """Labelled colour samples gathered from frames (train()'s inputs)."""

    y: list[np.ndarray] = dc_field(default_factory=list)
    u: list[np.ndarray] = dc_field(default_factory=list)
    v: list[np.ndarray] = dc_field(default_factory=list)
    c: list[np.ndarray] = dc_field(default_factory=list)
    pixels: dict[int, int] = dc_field(default_factory=dict)  # class id -> pixels kept (before the cap)
    dropped: int = 0  # edge pixels dropped

    def add(self, frame: Frame, rng: np.random.Generator) -> None:
        mask = training_mask(frame.classes)
        y, u, v, c = samples_from_yuyv(frame.yuyv, mask)
        self.dropped += int((c == IGNORED).sum())
        keep = []
        for cid in TRAIN_BITS:
            idx = np.flatnonzero(c == cid)
            if not idx.size:
                continue
            self.pixels[cid] = self.pixels.get(cid, 0) + int(idx.size)
            cap = CLASS_CAPS.get(cid, MAX_PER_CLASS)
            if idx.size > cap:
                idx = rng.choice(idx, cap, replace=False)
            keep.append(idx)
        if keep:
            sel = np.concatenate(keep)
            self.y.append(y[sel]), self.u.append(u[sel]), self.v.append(v[sel]), self.c.append(c[sel])

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        cat = (lambda parts, dt: np.concatenate(parts) if parts else np.zeros(0, dt))
        return cat(self.y, np.uint8), cat(self.u, np.uint8), cat(self.v, np.uint8), cat(self.c, np.int16)


@dataclass
class Training:
    """What `train_colortable` did: the table, the samples per class, the time it took."""

    colortable: Colortable
    samples: dict[str, int]   # label name (or "background") -> training samples used
    pixels: dict[str, int]    # PixelClass name -> interior pixels seen
    frames: int
    seconds: float
    stats: dict = dc_field(default_factory=dict)  # runtime.vision.train.ClassStats per label


def train_colortable(scenes: int = DEFAULT_SCENES, frames_per_scene: int = DEFAULT_FRAMES,
                     seed: int = TRAIN_SEED_MIN, *,
                     progress: Callable[[int, int], None] | None = None,
                     details: bool = False, **train_options) -> Colortable | Training:
    """Train a colortable on `scenes` random training scenes (seeds seed, seed+1, ...), each with
    `frames_per_scene` views (a top and a bottom frame each). `progress(done, total)` is called
    after each frame; `train_options` override TRAIN_OPTIONS (runtime.vision.train.train's
    keywords). Returns the Colortable (or, with `details`, a Training)."""
    if seed < TRAIN_SEED_MIN:
        raise ValueError(f"training seeds start at {TRAIN_SEED_MIN} (benchmarks and tests use the seeds below), got {seed}")
    if scenes < 1 or frames_per_scene < 1:
        raise ValueError(f"need at least one scene and one frame per scene, got {scenes} and {frames_per_scene}")
    t0 = time.perf_counter()
    rng = np.random.default_rng([seed, 0x5A3])
    samples = Samples()
    total, done = scenes * frames_per_scene * 2, 0
    for s in range(seed, seed + scenes):
        for frame in scene_frames(random_scene(s), frames_per_scene):
            samples.add(frame, rng)
            done += 1
            if progress:
                progress(done, total)
    y, u, v, c = samples.arrays()
    source = (f"trained from sim ground truth (sim/colortable_training.py): scenes train-{seed}..train-{seed + scenes - 1}, "
              f"{frames_per_scene} views each (top and bottom), {total} frames")
    result = train(y, u, v, c, TRAIN_BITS, seed=seed, source=source, **{**TRAIN_OPTIONS, **train_options})
    table = result.colortable
    if not details:
        return table
    return Training(table, {name: st.samples for name, st in result.stats.items()},
                    {_class_name(cid): n for cid, n in sorted(samples.pixels.items())},
                    total, time.perf_counter() - t0, result.stats)


@functools.lru_cache(maxsize=4)
def _load(path: str) -> Colortable:
    return Colortable.read(path)


def default_colortable(path: str | Path = DEFAULT_PATH) -> Colortable:
    """The shipped colortable (configs/vision/colortable.raw and its side file), read once per
    process. Treat it as read-only: the same object is handed to every caller."""
    return _load(str(path))
