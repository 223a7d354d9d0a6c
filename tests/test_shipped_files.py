"""Every parameter and motion file the project ships loads through its schema, so no shipped file
can fall behind its schema (a preset that does not load breaks A/B and diff in the walk tuner)."""
from pathlib import Path

import pytest

from runtime.motion.keyframes import load_motion
from runtime.motion.motion import load_motion_params
from runtime.motion.walk_params import load_walk_params
from runtime.vision.detect_lines import load_lines_params
from runtime.vision.detect_spot import load_spot_params
from server.limits import load_dashboard_config
from sim.field import load_field
from sim.robot_config import load_robot_config
from sim.scene import load_scene

ROOT = Path(__file__).resolve().parent.parent
VISION_LOADERS = {"lines": load_lines_params, "spot": load_spot_params}  # configs/vision: one schema per file


def load_vision_config(path: Path):
    return VISION_LOADERS[path.stem](path)


LOADERS = {"configs/walk": load_walk_params, "configs/motion": load_motion_params, "configs/field": load_field,
           "configs/robot": load_robot_config, "configs/scenes": load_scene, "keyframes": load_motion,
           "configs/server": load_dashboard_config, "configs/vision": load_vision_config}
SHIPPED = sorted(p.relative_to(ROOT) for folder in ("configs", "keyframes") for p in (ROOT / folder).glob("**/*.toml")
                 if p.parent.relative_to(ROOT).as_posix() in LOADERS)


def test_every_config_folder_is_covered():
    folders = {p.parent.relative_to(ROOT).as_posix() for p in (ROOT / "configs").glob("**/*.toml")}
    assert folders <= set(LOADERS), f"no loader for {sorted(folders - set(LOADERS))}: add it here"
    assert len(SHIPPED) >= 10


@pytest.mark.parametrize("path", SHIPPED, ids=str)
def test_a_shipped_file_loads_through_its_schema(path):
    LOADERS[path.parent.as_posix()](ROOT / path)
