"""Every parameter and motion file the project ships loads through its schema, so no shipped file
can fall behind its schema (a preset that does not load breaks A/B and diff in the walk tuner).

LOADERS maps a folder to the loader of all its .toml files, or to a dict {file name glob: loader}
when the folder holds several kinds of file (configs/vision: the colortable's side file, the
detectors' parameters, ...); every file must match one glob."""
from fnmatch import fnmatch
from pathlib import Path

import pytest

from runtime.motion.keyframes import load_motion
from runtime.motion.motion import load_motion_params
from runtime.motion.walk_params import load_walk_params
from runtime.vision.colortable import Colortable, read_meta
from server.limits import load_dashboard_config
from sim.field import load_field
from sim.robot_config import load_robot_config
from sim.scene import load_scene

ROOT = Path(__file__).resolve().parent.parent
LOADERS = {"configs/walk": load_walk_params, "configs/motion": load_motion_params, "configs/field": load_field,
           "configs/robot": load_robot_config, "configs/scenes": load_scene, "keyframes": load_motion,
           "configs/server": load_dashboard_config,
           # per file: other helpers add ball.toml, goal.toml, lines.toml, ... with their loaders here
           "configs/vision": {"colortable.toml": read_meta}}
SHIPPED = sorted(p.relative_to(ROOT) for folder in ("configs", "keyframes") for p in (ROOT / folder).glob("**/*.toml")
                 if p.parent.relative_to(ROOT).as_posix() in LOADERS)


def loader_of(path: Path):
    """The loader of a shipped file (relative path), or None."""
    entry = LOADERS.get(path.parent.as_posix())
    if not isinstance(entry, dict):
        return entry
    return next((load for pattern, load in entry.items() if fnmatch(path.name, pattern)), None)


def test_every_config_folder_is_covered():
    folders = {p.parent.relative_to(ROOT).as_posix() for p in (ROOT / "configs").glob("**/*.toml")}
    assert folders <= set(LOADERS), f"no loader for {sorted(folders - set(LOADERS))}: add it here"
    unmatched = [str(p) for p in SHIPPED if loader_of(p) is None]
    assert not unmatched, f"no loader for {unmatched}: add its file name to the folder's dict in LOADERS"
    assert len(SHIPPED) >= 10


@pytest.mark.parametrize("path", SHIPPED, ids=str)
def test_a_shipped_file_loads_through_its_schema(path):
    loader_of(path)(ROOT / path)


def test_the_shipped_colortables_match_their_side_files():
    tables = sorted((ROOT / "configs").glob("**/*.raw"))
    assert tables, "the default colortable configs/vision/colortable.raw is shipped"
    for raw in tables:
        table = Colortable.read(raw)  # size and the side file's entry counts are checked
        assert table.meta is not None, f"{raw} has no side file"
