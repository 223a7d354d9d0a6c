"""Every parameter and motion file the project ships loads through its schema, so no shipped file
can fall behind its schema (a preset that does not load breaks A/B and diff in the walk tuner)."""
from pathlib import Path

import pytest

from runtime.motion.keyframes import load_motion
from runtime.motion.motion import load_motion_params
from runtime.motion.walk_params import load_walk_params
from server.limits import load_dashboard_config
from sim.field import load_field
from sim.robot_config import load_robot_config
from runtime.vision.detect_ball import load_ball_params
from runtime.vision.detect_goal import load_goal_params
from sim.scene import load_scene

ROOT = Path(__file__).resolve().parent.parent
LOADERS = {"configs/walk": load_walk_params, "configs/motion": load_motion_params, "configs/field": load_field,
           "configs/robot": load_robot_config, "configs/scenes": load_scene, "keyframes": load_motion,
           "configs/server": load_dashboard_config,
           # folders whose files have different schemas: one entry per file
           "configs/vision/ball.toml": load_ball_params, "configs/vision/goal.toml": load_goal_params}


def loader(path: Path):
    """The loader of a shipped file (relative path): its own entry, else its folder's; None if neither."""
    return LOADERS.get(path.as_posix()) or LOADERS.get(path.parent.as_posix())


SHIPPED = sorted(p.relative_to(ROOT) for folder in ("configs", "keyframes") for p in (ROOT / folder).glob("**/*.toml")
                 if loader(p.relative_to(ROOT)))


def test_every_config_folder_is_covered():
    files = {p.relative_to(ROOT) for p in (ROOT / "configs").glob("**/*.toml")}
    missing = sorted(str(f) for f in files if not loader(f))
    assert not missing, f"no loader for {missing}: add it here"
    assert len(SHIPPED) >= 10


@pytest.mark.parametrize("path", SHIPPED, ids=str)
def test_a_shipped_file_loads_through_its_schema(path):
    loader(path)(ROOT / path)
