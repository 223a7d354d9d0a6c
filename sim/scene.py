"""Schema of configs/scenes/*.toml: which field, which robots where, and the ball."""
from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated, Literal

import numpy as np

from pydantic import Field, field_validator, model_validator

from runtime.config import ConfigError, Strict, load_config

PROJECT_ROOT = Path(__file__).resolve().parent.parent
CONFIGS = PROJECT_ROOT / "configs"
SCENES_DIR = CONFIGS / "scenes"
MAX_ROBOTS = 10
TEAMS = ("blue", "red")
_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
Perception = Literal["off", "vision", "oracle"]
PERCEPTION_HELP = ('the cognition loop: "off" (none: the robot sees nothing), "vision" (detectors on the '
                   'rendered camera images, ~17 ms of rendering per top frame) or "oracle" (percepts from '
                   'ground truth, no rendering)')
BEHAVIOUR_HELP = ("behaviour (Game, Body and Head state machines, runtime/behaviour): it plays soccer on "
                  "what its perception gives, so it needs perception \"oracle\" or \"vision\"; without it the "
                  "robot stands and the dashboard drives it")


class SceneInfo(Strict):
    name: str = Field(..., description="scene name")
    description: str = Field("", description="one line shown in the dashboard")
    field: str = Field(..., description="field file in configs/field, without .toml")
    robot: str = Field(..., description="robot file in configs/robot, without .toml")
    timestep_s: float = Field(..., ge=0.0005, le=0.01, description="physics step (divides 10 ms)",
                              json_schema_extra={"unit": "s"})
    seed: int = Field(..., ge=0, le=2**31 - 1, description="seed of every random number in the run")
    perception: Perception = Field("off", description=f"every robot's {PERCEPTION_HELP}; a robot's own "
                                   "`perception` overrides it")
    behaviour: bool = Field(False, description=f"every robot runs its {BEHAVIOUR_HELP}; a robot's own "
                            "`behaviour` overrides it")
    robots: Literal["inprocess", "process"] = Field(
        "inprocess", description='where the robots\' software runs: "inprocess" (every robot\'s loops ticked in '
        'the simulator\'s process, the deterministic default) or "process" (one OS process per robot, talking to '
        'the simulator only through its shared-memory blackboard, sim/procs)')
    slow_robot: Literal["wait", "skip"] = Field(
        "wait", description='process mode: a robot that has not answered a tick: "wait" (the simulator waits, '
        'deterministic) or "skip" (after `robot_deadline_ms` the tick goes on without it; misses are counted)')
    robot_groups: int = Field(0, ge=0, le=MAX_ROBOTS, description=(
        "process mode: how many robot processes share the robots (each runs its robots' loops one after "
        "another; fewer, busier processes mean fewer wake-ups and warmer caches); 0: as many as the simulator "
        "may use cores (at most one per robot); the number of robots or more: one process per robot, as on the NAO"),
        json_schema_extra={"unit": "processes"})
    oracle_in: Literal["robot", "simulator"] = Field("robot", description=(
        'process mode, perception "oracle": where a robot\'s percepts are computed: "robot" (in its robot '
        'process, on its own copy of the model, from the tick\'s kinematics the simulator copies to dcm.world: '
        'the simulator\'s tick does not wait for them) or "simulator" (in the simulator\'s process, delivered '
        'in dcm.host); the same percepts, bit for bit (bench procs checks the whole game: same=1)'))
    robot_deadline_ms: float = Field(10.0, ge=0.5, le=1000.0, description="process mode, slow_robot = \"skip\": "
                                     "how long the simulator waits for a robot's answer to a tick",
                                     json_schema_extra={"unit": "ms"})

    @field_validator("field", "robot")
    @classmethod
    def _plain_name(cls, v: str) -> str:
        if not _NAME.match(v):
            raise ValueError("must be a plain file name (letters, digits, _ and -), no path")
        return v

    @field_validator("timestep_s")
    @classmethod
    def _divides_tick(cls, v: float) -> float:
        n = round(0.01 / v)
        if abs(n * v - 0.01) > 1e-9:
            raise ValueError(f"{v} s does not divide the 10 ms control tick (try 0.002 or 0.005)")
        return v


class BallPlacement(Strict):
    position_m: tuple[float, float] = Field(..., description="ball x, y in field coordinates",
                                            json_schema_extra={"unit": "m"})


class RobotPlacement(Strict):
    team: Literal["blue", "red"] = Field(..., description="team colour (2013 jerseys: blue = cyan, red = magenta)")
    number: int = Field(..., ge=1, le=5, description="player number (1 = goalkeeper)")
    pose: tuple[float, float, float] = Field(..., description="x (m), y (m), heading (deg) in field coordinates")
    perception: Perception | None = Field(None, description=f"this robot's {PERCEPTION_HELP}; "
                                          "left out: the scene's")
    behaviour: bool | None = Field(None, description=f"this robot runs its {BEHAVIOUR_HELP}; left out: the scene's")

    @property
    def robot_id(self) -> str:
        return f"{self.team}{self.number}"


Tint = Annotated[float, Field(ge=0.0, le=2.0)]


class Lighting(Strict):
    """The hall's light, applied to the MuJoCo lights when the world is built (so the rendering
    itself changes): every light's diffuse and ambient colour, the headlight and the hall's walls
    (the skybox) are multiplied by intensity × tint. Left out: today's lights (1, white)."""
    intensity: float = Field(1.0, ge=0.05, le=3.0, description=(
        "multiplies every light (0.3 a dim hall, 2 a bright one; the render is linear in it "
        "until colours clip)"), json_schema_extra={"unit": ""})
    tint_rgb: tuple[Tint, Tint, Tint] = Field((1.0, 1.0, 1.0), description=(
        "R, G, B multipliers of the light's colour (e.g. [1.0, 0.85, 0.6] warm), each 0..2"))

    def scale(self) -> np.ndarray:
        return self.intensity * np.array(self.tint_rgb, float)


class TeamNumbers(Strict):
    """`[teams]`: each team's SPL team number, as the GameController packets carry it (the robots find
    their team in a packet by it). Left out: blue 25 (UPennalizers' number in 2013), red 26."""
    blue: int = Field(25, ge=1, le=254, description="SPL team number of the blue (cyan) team")
    red: int = Field(26, ge=1, le=254, description="SPL team number of the red (magenta) team")

    @model_validator(mode="after")
    def _different(self) -> "TeamNumbers":
        if self.blue == self.red:
            raise ValueError(f"blue and red need different team numbers, both are {self.blue}")
        return self

    def of(self, team: str) -> int:
        return self.blue if team == "blue" else self.red


class NetworkImpairment(Strict):
    """`[network]`: what the simulated network does to team messages (the team ports 10000 + team
    number only; GameController packets are never touched), on simulation time, with draws from an
    RNG seeded by the scene seed (sim/network.py `UdpHub.impair`): the same seed, the same drops.
    Left out: a perfect network (every message at the next tick)."""
    drop: float = Field(0.0, ge=0.0, le=1.0, description="probability that a team message is lost for one "
                        "receiver (each robot's copy is drawn on its own, as on Wi-Fi)",
                        json_schema_extra={"unit": "0..1"})
    delay_s: float = Field(0.0, ge=0.0, le=10.0, description="added to every team message's delivery (beyond "
                           "the next tick)", json_schema_extra={"unit": "s"})
    jitter_s: float = Field(0.0, ge=0.0, le=10.0, description="plus a uniform random delay in 0 .. jitter_s",
                            json_schema_extra={"unit": "s"})
    reorder: bool = Field(False, description="let the jitter reorder messages (false: a message is never "
                          "delivered before one that arrived before it)")

    @property
    def perfect(self) -> bool:
        return self.drop == 0.0 and self.delay_s == 0.0 and self.jitter_s == 0.0


class SceneConfig(Strict):
    scene: SceneInfo
    ball: BallPlacement
    teams: TeamNumbers = Field(default_factory=TeamNumbers, description="SPL team numbers ([teams], optional; "
                                                                       "default blue 25, red 26)")
    lighting: Lighting = Field(default_factory=Lighting, description="the hall's light ([lighting], optional)")
    network: NetworkImpairment = Field(default_factory=NetworkImpairment, description="drops, delay and "
                                       "reordering of team messages ([network], optional)")
    robots: list[RobotPlacement] = Field(..., min_length=1, max_length=MAX_ROBOTS,
                                         description=f"1 to {MAX_ROBOTS} robots")

    @model_validator(mode="after")
    def _unique_robots(self) -> "SceneConfig":
        seen: set[str] = set()
        for r in self.robots:
            if r.robot_id in seen:
                raise ValueError(f"robot {r.robot_id} is placed twice")
            seen.add(r.robot_id)
            if self.behaviour_of(r.robot_id) and self.perception_of(r.robot_id) == "off":
                raise ValueError(f"robot {r.robot_id} runs behaviour but its perception is \"off\": behaviour "
                                 "needs perception \"oracle\" or \"vision\" (set it in [scene] or on the robot)")
        return self

    def perception_of(self, robot_id: str) -> str:
        """"off", "vision" or "oracle": the robot's own setting, else the scene's."""
        for r in self.robots:
            if r.robot_id == robot_id:
                return r.perception or self.scene.perception
        raise KeyError(f"unknown robot {robot_id!r}")

    def behaviour_of(self, robot_id: str) -> bool:
        """Whether the robot runs behaviour: its own setting, else the scene's."""
        for r in self.robots:
            if r.robot_id == robot_id:
                return self.scene.behaviour if r.behaviour is None else r.behaviour
        raise KeyError(f"unknown robot {robot_id!r}")

    def field_path(self) -> Path:
        return CONFIGS / "field" / f"{self.scene.field}.toml"

    def robot_path(self) -> Path:
        return CONFIGS / "robot" / f"{self.scene.robot}.toml"


def scene_path(name: str) -> Path:
    """The file of a scene given by name (`default`) or by path; names cannot leave configs/scenes."""
    if _NAME.match(name):
        return SCENES_DIR / f"{name}.toml"
    p = Path(name)
    if p.suffix == ".toml" and p.exists():
        return p
    raise ConfigError(f"unknown scene {name!r}: give a name from {SCENES_DIR} "
                      f"({', '.join(list_scenes())}) or the path of a .toml file")


def list_scenes() -> list[str]:
    return sorted(p.stem for p in SCENES_DIR.glob("*.toml"))


def load_scene(name_or_path: str | Path = "default") -> SceneConfig:
    return load_config(scene_path(str(name_or_path)), SceneConfig)
